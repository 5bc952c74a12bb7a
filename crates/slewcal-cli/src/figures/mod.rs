//! The study's figure catalogue: which figures a study directory ([`StudyFiles`]) has, what
//! each one plots, its file name under `figures/`, title, caption and place in the report.
//! Drawing is the chart layer's ([`crate::chart`]); this only selects data and describes
//! charts.
//!
//! One kind of figure is one function `fn(&StudyFiles) -> Vec<Plot>` in the module of its
//! subject, registered by one line in [`KINDS`]:
//! - [`mission::headline_figure`]: the report's headline, every mission's index after each
//!   calibration;
//! - [`sigma`]: the thesis's Figures 6-1 to 6-8 (log10 1σ of each instrument-error block
//!   against time, six-position against baseball stitch) and the same for every other run;
//! - [`mission`]: Figures 6-9, 6-10 (mission index against time, per mission and covector
//!   form), the flight, and the error budget per mission;
//! - [`slew`]: each greedy slew's rates and the path of its platform axes;
//! - [`spectrum`]: the observability spectra.
//!
//! Outside the study: [`allan`], the figure `slewcal allan` draws of a record's Allan
//! deviations.
//!
//! To add a figure: write `fn my_figure(files: &StudyFiles) -> Vec<Plot>` (return no plot when
//! the study lacks its data), building its [`Chart`] with [`chart`] and naming its report
//! [`Section`], and add it to [`KINDS`] where it goes in the report's order.

pub mod allan;
mod mission;
mod sigma;
mod slew;
mod spectrum;
pub mod sweep;

use crate::chart::{Axis, Chart, Legend, Series};
use crate::study_files::{scenario_line, StudyFiles};
use slewcal::study::{MissionSummary, Summary};

/// The file name under `figures/` of a mission's index figure (Figures 6-9 and 6-10): its
/// index CSV's stem with `.svg`.
pub fn index_figure_file(m: &MissionSummary) -> String {
    m.index_file_name().replace(".csv", ".svg")
}

/// Where a figure stands in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Section {
    /// The report's opening summary.
    Summary,
    InstrumentErrors,
    Observability,
    Flight,
    /// With the mission of this index in `summary.missions`.
    Mission(usize),
    Slews,
    /// A sweep's report ([`sweep`]).
    Sweep,
}

/// A figure described, before drawing: its SVG file name under `figures/`, what it shows (for
/// the report), where the report shows it, and the chart (whose title is the figure's).
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    pub file: String,
    pub caption: String,
    pub section: Section,
    pub chart: Chart,
}

/// One figure drawn: its SVG file name under `figures/` (the PNG beside it has the same stem,
/// [`Figure::png_file`]), a title, the SVG text and the PNG bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub file: String,
    pub title: String,
    /// What the figure shows, for the report.
    pub caption: String,
    pub section: Section,
    pub svg: String,
    pub png: Vec<u8>,
}

impl Figure {
    /// The PNG's file name under `figures/`.
    pub fn png_file(&self) -> String {
        self.file.replace(".svg", ".png")
    }
}

/// Every kind of figure, in report order.
const KINDS: &[fn(&StudyFiles) -> Vec<Plot>] = &[
    mission::headline_figure,
    sigma::figures,
    mission::index_figures,
    mission::flight_figure,
    slew::figures,
    mission::budget_figures,
    spectrum::figure,
];

/// Every figure of a study, in report order, drawn as SVG and PNG: the kinds' plots are
/// described in parallel, then every figure's SVG and PNG drawn in parallel (rayon; the order
/// is kept), with a progress bar of the figures on a terminal unless `quiet`.
pub fn all_figures(files: &StudyFiles, quiet: bool) -> Vec<Figure> {
    use rayon::prelude::*;
    let plots: Vec<Plot> = KINDS
        .par_iter()
        .map(|kind| kind(files))
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect();
    draw(plots, quiet)
}

/// Every plot drawn as SVG and PNG in parallel (rayon; the order is kept), with a progress
/// bar of the figures on a terminal unless `quiet`.
pub fn draw(plots: Vec<Plot>, quiet: bool) -> Vec<Figure> {
    use rayon::prelude::*;
    let progress = crate::progress::Progress::figures(plots.len(), quiet);
    let figures = plots
        .into_par_iter()
        .map(|p| {
            let (svg, png) = rayon::join(|| p.chart.svg(), || p.chart.png());
            progress.tick();
            Figure {
                svg,
                png,
                title: p.chart.title,
                file: p.file,
                caption: p.caption,
                section: p.section,
            }
        })
        .collect();
    progress.finish();
    figures
}

/// A chart of `series` with the scenario as subtitle and numeric axes.
fn chart(
    summary: &Summary,
    title: String,
    x: Axis,
    y: Axis,
    series: Vec<Series>,
    legend: Legend,
) -> Chart {
    Chart {
        title,
        subtitle: scenario_line(summary),
        x,
        y,
        series,
        x_categories: None,
        legend,
    }
}

/// The x axis of a quantity against calibration time.
fn time_axis(range: (f64, f64)) -> Axis {
    Axis::linear("calibration time (s)", range)
}
