//! Figures 6-1 to 6-8 of the thesis: log10 1σ of each instrument-error block's three states
//! against calibration time, from the `sigma_` CSVs; six-position against baseball stitch in
//! one figure per block when the study has both, every other calibration alone.

use super::{chart, time_axis, Plot, Section};
use crate::chart::{data_ranges, Axis, Legend, Scale, Series};
use crate::study_files::{calibration_label, instrument_blocks, StudyFiles};
use slewcal::study::files::sigma_file_name;

/// The thesis figure (6-1 … 6-8) of an instrument block, by its position.
fn thesis_block_figure(block: &str) -> Option<usize> {
    slewcal::model::instrument::THESIS_TERMS
        .iter()
        .position(|b| *b == block)
        .map(|k| k + 1)
}

/// Log10 1σ of a block's three states against time for the given calibrations.
fn sigma_figure(files: &StudyFiles, block: &str, states: &[String], runs: &[usize]) -> Plot {
    let summary = &files.summary;
    let mut series = Vec::new();
    let mut coincide = Vec::new();
    for &k in runs {
        let c = &summary.calibrations[k];
        let table = &files.sigma[k];
        let t = table.column("time_s").expect("checked by StudyFiles::read");
        let columns: Vec<Vec<f64>> = states
            .iter()
            .map(|s| table.column(s).expect("checked by StudyFiles::read"))
            .collect();
        // The axes of a run whose 1σ histories are the same numbers are drawn on top of each
        // other, one visible line: the legend says so.
        let same = columns.len() > 1 && columns.iter().all(|c| *c == columns[0]);
        if same {
            coincide.push(c.file_stem());
        }
        for (s, sig) in states.iter().zip(&columns) {
            let axis = s
                .strip_prefix(block)
                .map(|r| r.trim_start_matches('_'))
                .filter(|r| !r.is_empty())
                .unwrap_or(s);
            let name = if same {
                format!("{} {axis} (x, y, z coincide)", c.file_stem())
            } else {
                format!("{} {axis}", c.file_stem())
            };
            series.push(Series::line(
                name,
                t.iter().zip(sig.iter()).map(|(t, v)| (*t, v.log10())),
            ));
        }
    }
    let unit = summary.units.get(&states[0]).cloned().unwrap_or_default();
    let labels: Vec<String> = runs
        .iter()
        .map(|&k| calibration_label(&summary.calibrations[k]))
        .collect();
    let figure = thesis_block_figure(block)
        .filter(|_| {
            let (dwell, stitch) = slewcal::scenario::calibrations::THESIS_FIGURE_PAIR;
            runs.len() == 2
                && summary.calibrations[runs[0]].name == dwell
                && summary.calibrations[runs[1]].name == stitch
        })
        .map(|n| format!("Figure 6-{n}: "))
        .unwrap_or_default();
    let title = format!("{figure}{block} 1σ, {}", labels.join(" vs "));
    let stems: Vec<String> = runs
        .iter()
        .map(|&k| summary.calibrations[k].file_stem())
        .collect();
    let sources: Vec<String> = stems.iter().map(|s| sigma_file_name(s)).collect();
    let (x, y) = data_ranges(&series, Scale::Linear);
    Plot {
        file: format!("sigma_{block}_{}.svg", stems.join("_vs_")),
        caption: format!(
            "log10 of the 1σ of each axis of {block} ({unit}) after every fix, from {}.{}",
            sources.join(" and "),
            if coincide.is_empty() {
                String::new()
            } else {
                format!(
                    " The x, y and z histories of {} are the same numbers, so their three \
                     lines lie on top of each other and show as one.",
                    coincide.join(" and ")
                )
            }
        ),
        section: Section::InstrumentErrors,
        chart: chart(
            summary,
            title,
            time_axis(x),
            Axis::linear(format!("log10 1σ ({unit})"), y),
            series,
            Legend::LowerLeft,
        ),
    }
}

/// The thesis's Figures 6-1 … 6-8 (six-position against baseball stitch, per block), and the
/// same per block for every other calibration.
pub(super) fn figures(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    let find = |n: &str| summary.calibrations.iter().position(|c| c.name == n);
    let pair = match (find("six_position"), find("baseball_stitch")) {
        (Some(a), Some(b)) => Some([a, b]),
        _ => None,
    };
    let mut out = Vec::new();
    let blocks = instrument_blocks(summary);
    if let Some(pair) = pair {
        for (block, states) in &blocks {
            out.push(sigma_figure(files, block, states, &pair));
        }
    }
    for k in 0..summary.calibrations.len() {
        if pair.is_some_and(|p| p.contains(&k)) {
            continue;
        }
        for (block, states) in &blocks {
            out.push(sigma_figure(files, block, states, &[k]));
        }
    }
    out
}
