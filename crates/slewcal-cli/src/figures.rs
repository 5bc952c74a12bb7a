//! The study's figures, drawn with plotters as SVG and PNG from a study directory read back
//! ([`StudyFiles`]): the thesis's Figures 6-1 to 6-8 (log10 1σ of each instrument-error block
//! against time) and 6-9, 6-10 (mission index against time), the flight, the greedy slews'
//! rates and platform-axes paths, the error budgets and the observability spectra.
//!
//! Every SVG says how to read it back: each plotted quantity is one `<polyline>` (or one set of
//! `<rect>` bars / `<circle>` markers) carrying `class="series" data-series="NAME"`, and one
//! `<g class="axes">` element gives each axis's value range, the pixels those values map to and
//! whether the axis is `linear` or `log` (base 10). Text is plain SVG `<text>` in the generic
//! `sans-serif` family, so the SVGs render with whatever fonts the viewer has; the PNGs draw
//! the same charts on plotters' bitmap backend with the embedded DejaVu Sans subset.

use crate::study_files::StudyFiles;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::*;
use slewcal::study::{CalibrationSummary, MissionSummary, Summary};

/// One figure: its SVG file name under `figures/` (the PNG beside it has the same stem), a
/// title, the SVG text and the PNG bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub file: String,
    pub title: String,
    /// What the figure shows, for the report.
    pub caption: String,
    pub svg: String,
    pub png: Vec<u8>,
}

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Linear,
    Log,
}

/// An axis: label with unit, value range and scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub label: String,
    pub range: (f64, f64),
    pub scale: Scale,
}

/// A plotted quantity.
#[derive(Debug, Clone, PartialEq)]
pub enum Series {
    /// A line, drawn as one polyline per segment (a segment break where the data wraps).
    Line {
        name: String,
        segments: Vec<Vec<(f64, f64)>>,
    },
    /// Marked points (circles), with a legend entry.
    Points {
        name: String,
        points: Vec<(f64, f64)>,
    },
    /// Bars from the bottom of the y axis to each value, centred on x with the given width.
    Bars {
        name: String,
        bars: Vec<(f64, f64)>,
        width: f64,
    },
}

impl Series {
    pub fn name(&self) -> &str {
        match self {
            Series::Line { name, .. } | Series::Points { name, .. } | Series::Bars { name, .. } => {
                name
            }
        }
    }
}

/// Everything one chart needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    pub title: String,
    pub subtitle: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    /// Tick labels of a categorical x axis: label `k` at x = k.
    pub x_categories: Option<Vec<String>>,
    /// Where the legend goes (where the data leave room).
    pub legend: SeriesLabelPosition,
}

impl Chart {
    /// `series` against calibration time `x` (s), titled, with the scenario as subtitle.
    fn over_time(
        summary: &Summary,
        title: &str,
        x: (f64, f64),
        y: Axis,
        series: Vec<Series>,
        legend: SeriesLabelPosition,
    ) -> Chart {
        Chart {
            title: title.to_string(),
            subtitle: scenario_line(summary),
            x: Axis {
                label: "calibration time (s)".into(),
                range: x,
                scale: Scale::Linear,
            },
            y,
            series,
            x_categories: None,
            legend,
        }
    }
}

const WIDTH: u32 = 860;
const HEIGHT: u32 = 540;

/// Distinguishable line colours (the "tab10" palette).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

const BEGIN: &str = "@@series-begin ";
const END: &str = "@@series-end@@";

/// The range `[lo, hi]` of finite values, widened a little (linear) or to whole decades (log,
/// positive values only); `(0, 1)` or `(1, 10)` when there is nothing to plot.
pub fn nice_range(values: impl IntoIterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if v.is_finite() && (scale == Scale::Linear || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    match scale {
        Scale::Linear => {
            if lo > hi {
                return (0.0, 1.0);
            }
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            (lo - pad, hi + pad)
        }
        Scale::Log => {
            if lo > hi {
                return (1.0, 10.0);
            }
            let a = lo.log10().floor();
            let mut b = hi.log10().ceil();
            if b <= a {
                b = a + 1.0;
            }
            (10f64.powf(a), 10f64.powf(b))
        }
    }
}

/// Where value `v` of an axis lands in pixels, given the pixels `p0`, `p1` of the ends of its
/// range (what the `<g class="axes">` element states), before rounding.
#[cfg(test)]
pub fn to_pixel(axis: &Axis, p0: f64, p1: f64, v: f64) -> f64 {
    let (a, b) = axis.range;
    let f = match axis.scale {
        Scale::Linear => (v - a) / (b - a),
        Scale::Log => (v.log10() - a.log10()) / (b.log10() - a.log10()),
    };
    p0 + f * (p1 - p0)
}

fn tick_label(v: f64, scale: Scale) -> String {
    match scale {
        Scale::Log => {
            // Ticks come from powf: print the decade, or three significant digits.
            let e = v.log10();
            if (e - e.round()).abs() < 1e-6 {
                format!("1e{}", e.round() as i64)
            } else {
                let s = format!("{v:.2e}");
                let (m, x) = s.split_once('e').unwrap_or((&s, "0"));
                let m = m.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{x}")
            }
        }
        Scale::Linear => {
            let s = format!("{v:.4}");
            let s = s.trim_end_matches('0').trim_end_matches('.');
            if s == "-0" {
                "0".into()
            } else {
                s.to_string()
            }
        }
    }
}

/// The embedded font (DejaVu Sans, subset; `assets/LICENSE-DejaVu.txt`): plotters lays out all
/// text with it, and the PNGs draw it. SVG text names only the generic `sans-serif` family.
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the embedded font parses"));
    });
}

type Corners = ((i32, i32), (i32, i32));

/// Draw a chart on any backend; with `markers`, series are bracketed by marker texts (SVG).
fn draw_any<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
    markers: bool,
) -> Corners {
    let (x, y) = (chart.x.range, chart.y.range);
    match (chart.x.scale, chart.y.scale) {
        (Scale::Linear, Scale::Linear) => draw(root, chart, x.0..x.1, y.0..y.1, markers),
        (Scale::Linear, Scale::Log) => draw(root, chart, x.0..x.1, (y.0..y.1).log_scale(), markers),
        (Scale::Log, Scale::Linear) => draw(root, chart, (x.0..x.1).log_scale(), y.0..y.1, markers),
        (Scale::Log, Scale::Log) => draw(
            root,
            chart,
            (x.0..x.1).log_scale(),
            (y.0..y.1).log_scale(),
            markers,
        ),
    }
}

/// Draw a chart as SVG.
pub fn render(chart: &Chart) -> String {
    register_font();
    let mut svg = String::new();
    let corners = draw_any(
        SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area(),
        chart,
        true,
    );
    let ((px0, py0), (px1, py1)) = corners;
    let scale = |s: Scale| match s {
        Scale::Linear => "linear",
        Scale::Log => "log",
    };
    let axes = format!(
        "<g class=\"axes\" data-x-scale=\"{}\" data-x-range=\"{:e} {:e}\" data-x-pixels=\"{px0} {px1}\" \
         data-y-scale=\"{}\" data-y-range=\"{:e} {:e}\" data-y-pixels=\"{py0} {py1}\"/>\n",
        scale(chart.x.scale),
        chart.x.range.0,
        chart.x.range.1,
        scale(chart.y.scale),
        chart.y.range.0,
        chart.y.range.1,
    );
    tag_series(&svg, &axes)
}

/// Draw a chart as PNG (RGB, the same layout as the SVG, text in the embedded font).
pub fn render_png(chart: &Chart) -> Vec<u8> {
    register_font();
    let mut rgb = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    draw_any(
        BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area(),
        chart,
        false,
    );
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, WIDTH, HEIGHT);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut w = enc.write_header().expect("writes into memory");
        w.write_image_data(&rgb).expect("writes into memory");
    }
    out
}

fn draw<DB, XS, YS, X, Y>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
    x: XS,
    y: YS,
    markers: bool,
) -> Corners
where
    DB: DrawingBackend,
    XS: plotters::coord::ranged1d::AsRangedCoord<CoordDescType = X, Value = f64>,
    YS: plotters::coord::ranged1d::AsRangedCoord<CoordDescType = Y, Value = f64>,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let corners;
    {
        root.fill(&WHITE).expect("draws into memory");
        let area = root
            .titled(&chart.title, ("sans-serif", 19))
            .expect("draws into memory");
        let mut ctx = ChartBuilder::on(&area)
            .caption(&chart.subtitle, ("sans-serif", 13))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(x, y)
            .expect("draws into memory");
        let xs = chart.x.scale;
        let ys = chart.y.scale;
        let cats = chart.x_categories.clone();
        let x_fmt = move |v: &f64| match &cats {
            Some(c) => {
                let k = v.round();
                if (v - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < c.len() {
                    c[k as usize].clone()
                } else {
                    String::new()
                }
            }
            None => tick_label(*v, xs),
        };
        let y_fmt = move |v: &f64| tick_label(*v, ys);
        let mut mesh = ctx.configure_mesh();
        mesh.x_desc(&chart.x.label)
            .y_desc(&chart.y.label)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .axis_desc_style(("sans-serif", 15))
            .label_style(("sans-serif", 12));
        if let Some(c) = &chart.x_categories {
            mesh.x_labels(c.len() + 1).disable_x_mesh();
        }
        mesh.draw().expect("draws into memory");
        let (x0, x1) = chart.x.range;
        let (y0, y1) = chart.y.range;
        corners = (ctx.backend_coord(&(x0, y0)), ctx.backend_coord(&(x1, y1)));
        let marker_at = (x0, y0);
        for (k, s) in chart.series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let marker = |text: String| {
                Text::new(text, marker_at, ("sans-serif", 1).into_font().color(&BLACK))
            };
            if markers {
                ctx.plotting_area()
                    .draw(&marker(format!("{BEGIN}{}@@", s.name())))
                    .expect("draws into memory");
            }
            match s {
                Series::Line { name, segments } => {
                    let mut first = true;
                    for seg in segments {
                        let drawn = ctx
                            .draw_series(LineSeries::new(
                                seg.iter().copied(),
                                color.stroke_width(2),
                            ))
                            .expect("draws into memory");
                        if first {
                            drawn.label(name.as_str()).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
                            });
                            first = false;
                        }
                    }
                }
                Series::Points { name, points } => {
                    ctx.draw_series(points.iter().map(|&p| Circle::new(p, 6, color.filled())))
                        .expect("draws into memory")
                        .label(name.as_str())
                        .legend(move |(x, y)| Circle::new((x + 11, y), 5, color.filled()));
                }
                Series::Bars { name, bars, width } => {
                    let w = *width;
                    ctx.draw_series(bars.iter().map(|&(bx, by)| {
                        Rectangle::new([(bx - w / 2.0, y0), (bx + w / 2.0, by)], color.filled())
                    }))
                    .expect("draws into memory")
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.filled())
                    });
                }
            }
            if markers {
                ctx.plotting_area()
                    .draw(&marker(END.to_string()))
                    .expect("draws into memory");
            }
        }
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .position(chart.legend.clone())
            .draw()
            .expect("draws into memory");
        root.present().expect("draws into memory");
    }
    corners
}

/// Replace the begin/end marker texts by `class`/`data-series` attributes on every polyline,
/// rect and circle between them, and insert `axes` after the opening `<svg>` tag.
fn tag_series(svg: &str, axes: &str) -> String {
    let mut out = String::with_capacity(svg.len() + 4096);
    let mut current: Option<String> = None;
    let mut rest = svg;
    let open_end = rest.find(">\n").expect("an svg tag") + 2;
    out.push_str(&rest[..open_end]);
    out.push_str(axes);
    rest = &rest[open_end..];
    while !rest.is_empty() {
        let line_end = rest.find('\n').map(|i| i + 1).unwrap_or(rest.len());
        let line = &rest[..line_end];
        if line.starts_with("<text") {
            let content_end = rest.find("</text>\n").map(|i| i + 8).unwrap_or(rest.len());
            let element = &rest[..content_end];
            if let Some(i) = element.find(BEGIN) {
                let name = &element[i + BEGIN.len()..];
                let name = &name[..name.find("@@").expect("marker end")];
                current = Some(name.to_string());
                rest = &rest[content_end..];
                continue;
            }
            if element.contains(END) {
                current = None;
                rest = &rest[content_end..];
                continue;
            }
            out.push_str(element);
            rest = &rest[content_end..];
            continue;
        }
        match &current {
            Some(name) => {
                let mut tagged = false;
                for tag in ["<polyline", "<rect", "<circle"] {
                    if let Some(body) = line.strip_prefix(tag) {
                        out.push_str(tag);
                        out.push_str(&format!(" class=\"series\" data-series=\"{name}\""));
                        out.push_str(body);
                        tagged = true;
                        break;
                    }
                }
                if !tagged {
                    out.push_str(line);
                }
            }
            None => out.push_str(line),
        }
        rest = &rest[line_end..];
    }
    out
}

/// `name` (`/mission` for a designed slew) and its switch kind.
pub fn calibration_label(c: &CalibrationSummary) -> String {
    let mut s = match &c.mission {
        Some(m) => format!("{}/{m}", c.name),
        None => c.name.clone(),
    };
    if let Some(sw) = c.switches {
        s.push_str(&format!(" ({} switches)", sw.as_str()));
    }
    s
}

/// The scenario in one line, for every figure's subtitle.
pub fn scenario_line(summary: &Summary) -> String {
    let sc = &summary.scenario;
    format!(
        "scenario: {} s calibrations, fixes σ {} m, site {:.3}°, {:.3}°, platform frame `{}`",
        sc.calibration.duration_s,
        sc.centrifuge.fix_sigma_m,
        sc.site.latitude_deg,
        sc.site.longitude_deg,
        sc.model.platform_frame.as_str()
    )
}

/// The instrument-error blocks of a summary, in layout order: (block, its three states).
pub fn instrument_blocks(summary: &Summary) -> Vec<(String, Vec<String>)> {
    let Some(c) = summary.calibrations.first() else {
        return Vec::new();
    };
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for name in c.log10_improvement.keys() {
        let block = name
            .rsplit_once('_')
            .map(|(b, _)| b)
            .unwrap_or(name)
            .to_string();
        match out.last_mut() {
            Some((b, states)) if *b == block => states.push(name.clone()),
            _ => out.push((block, vec![name.clone()])),
        }
    }
    out
}

/// The thesis figure (6-1 … 6-8) of an instrument block, by its position.
fn thesis_block_figure(block: &str) -> Option<usize> {
    [
        "gyro_misalignment",
        "gyro_scale_factor",
        "gyro_bias",
        "gyro_nonorthogonality",
        "accel_misalignment",
        "accel_scale_factor",
        "accel_bias",
        "accel_nonorthogonality",
    ]
    .iter()
    .position(|b| *b == block)
    .map(|k| k + 1)
}

/// Log10 1σ of a block's three states against time for the given calibrations.
fn sigma_figure(files: &StudyFiles, block: &str, states: &[String], runs: &[usize]) -> Plot {
    let summary = &files.summary;
    let mut series = Vec::new();
    for &k in runs {
        let c = &summary.calibrations[k];
        let table = &files.sigma[k];
        let t = table.column("time_s").expect("checked by StudyFiles::read");
        for s in states {
            let sig = table.column(s).expect("checked by StudyFiles::read");
            let axis = s.rsplit('_').next().unwrap_or(s);
            series.push(Series::Line {
                name: format!("{} {axis}", c.file_stem()),
                segments: vec![t.iter().zip(&sig).map(|(t, v)| (*t, v.log10())).collect()],
            });
        }
    }
    let unit = summary.units.get(&states[0]).cloned().unwrap_or_default();
    let labels: Vec<String> = runs
        .iter()
        .map(|&k| calibration_label(&summary.calibrations[k]))
        .collect();
    let figure = thesis_block_figure(block)
        .filter(|_| {
            runs.len() == 2
                && summary.calibrations[runs[0]].name == "six_position"
                && summary.calibrations[runs[1]].name == "baseball_stitch"
        })
        .map(|n| format!("Figure 6-{n}: "))
        .unwrap_or_default();
    let title = format!("{figure}{block} 1σ, {}", labels.join(" vs "));
    let stems: Vec<String> = runs
        .iter()
        .map(|&k| summary.calibrations[k].file_stem())
        .collect();
    let (x, y) = line_axes(&series, Scale::Linear);
    let chart = Chart::over_time(
        summary,
        &title,
        x,
        Axis {
            label: format!("log10 1σ ({unit})"),
            range: y,
            scale: Scale::Linear,
        },
        series,
        SeriesLabelPosition::LowerLeft,
    );
    Plot {
        file: format!("sigma_{block}_{}.svg", stems.join("_vs_")),
        title,
        caption: format!(
            "log10 of the 1σ of each axis of {block} ({unit}) after every fix, from sigma_{}.csv.",
            stems.join(".csv and sigma_")
        ),
        chart,
    }
}

/// Ranges of the x and y values of line series.
fn line_axes(series: &[Series], y_scale: Scale) -> ((f64, f64), (f64, f64)) {
    let points = || {
        series.iter().flat_map(|s| match s {
            Series::Line { segments, .. } => segments.iter().flatten().copied().collect(),
            Series::Points { points, .. } => points.clone(),
            Series::Bars { bars, .. } => bars.clone(),
        })
    };
    let x = points().map(|p| p.0);
    let (x0, x1) = {
        let (lo, hi) = x.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if lo < hi {
            (lo, hi)
        } else {
            nice_range([lo, hi], Scale::Linear)
        }
    };
    ((x0, x1), nice_range(points().map(|p| p.1), y_scale))
}

/// The thesis's Figures 6-1 … 6-8 (six-position against baseball stitch, per block), and the
/// same per block for every other calibration.
fn sigma_figures(files: &StudyFiles) -> Vec<Plot> {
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

/// Figures 6-9 and 6-10: the mission index of every calibration against time, per mission and
/// covector form.
fn index_figures(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    summary
        .missions
        .iter()
        .zip(&files.index)
        .map(|(m, table)| {
            let t = table.column("time_s").expect("checked by StudyFiles::read");
            let series: Vec<Series> = table
                .header
                .iter()
                .skip(1)
                .map(|name| {
                    let v = table.column(name).expect("a header name");
                    Series::Line {
                        name: name.clone(),
                        segments: vec![t
                            .iter()
                            .zip(&v)
                            .filter(|(_, v)| v.is_finite() && **v > 0.0)
                            .map(|(t, v)| (*t, *v))
                            .collect()],
                    }
                })
                .collect();
            let figure = match m.name.as_str() {
                "slewing" => "Figure 6-9: ",
                "stabilized" => "Figure 6-10: ",
                _ => "",
            };
            let title = format!(
                "{figure}mission index against time, {} mission, {} covector",
                m.name,
                m.covector.as_str()
            );
            let (x, y) = line_axes(&series, Scale::Log);
            let file = crate::study_files::index_file(m).replace(".csv", ".svg");
            Plot {
                caption: format!(
                    "Index λ_DRᵀP_iiλ_DR + λ_CRᵀP_iiλ_CR (m², log scale) of every calibration \
                     after every fix, from {}; designed slews are the ones designed for this \
                     mission ({} switches where a calibration switches).",
                    crate::study_files::index_file(m),
                    switch_kinds(summary)
                ),
                file,
                chart: (Chart::over_time(
                    summary,
                    &title,
                    x,
                    Axis {
                        label: "mission index (m²)".into(),
                        range: y,
                        scale: Scale::Log,
                    },
                    series,
                    SeriesLabelPosition::LowerLeft,
                )),
                title,
            }
        })
        .collect()
}

/// The switch kinds the study's calibrations use, e.g. `ideal`.
fn switch_kinds(summary: &Summary) -> String {
    let mut kinds: Vec<&str> = summary
        .calibrations
        .iter()
        .filter_map(|c| c.switches.map(|s| s.as_str()))
        .collect();
    kinds.dedup();
    if kinds.is_empty() {
        "no".into()
    } else {
        kinds.join("/")
    }
}

/// The flight: altitude against ground range, burnout and apogee marked.
fn flight_figure(files: &StudyFiles) -> Option<Plot> {
    let m = files.summary.missions.first()?;
    let f = &files.flight;
    if f.is_empty() {
        return None;
    }
    let km = |p: &slewcal::study::FlightPoint| (p.ground_range_m / 1e3, p.altitude_m / 1e3);
    let burnout = f
        .iter()
        .min_by(|a, b| {
            (a.time_s - m.burnout_time_s)
                .abs()
                .total_cmp(&(b.time_s - m.burnout_time_s).abs())
        })
        .map(km)?;
    let apogee = f
        .iter()
        .max_by(|a, b| a.altitude_m.total_cmp(&b.altitude_m))
        .map(km)?;
    let series = vec![
        Series::Line {
            name: "trajectory".into(),
            segments: vec![f.iter().map(km).collect()],
        },
        Series::Points {
            name: "burnout".into(),
            points: vec![burnout],
        },
        Series::Points {
            name: "apogee".into(),
            points: vec![apogee],
        },
    ];
    let (x, y) = line_axes(&series, Scale::Linear);
    let title = format!(
        "Flight: altitude against ground range, elevation {:.3}°, range {:.1} km",
        m.launch_elevation_deg,
        m.range_m / 1e3
    );
    Some(Plot {
        file: "flight.svg".into(),
        caption: format!(
            "Every node of the solved flight (flight.csv): burnout at t = {:.2} s, {:.1} m/s; \
             apogee {:.1} km; impact after {:.1} s.",
            m.burnout_time_s,
            m.burnout_speed_m_s,
            m.apogee_m / 1e3,
            m.flight_time_s
        ),
        chart: (Chart {
            title: title.clone(),
            subtitle: scenario_line(&files.summary),
            x: Axis {
                label: "ground range (km)".into(),
                range: x,
                scale: Scale::Linear,
            },
            y: Axis {
                label: "altitude (km)".into(),
                range: (0.0, y.1),
                scale: Scale::Linear,
            },
            series,
            x_categories: None,
            legend: SeriesLabelPosition::LowerMiddle,
        }),
        title,
    })
}

/// Times at which the platform-axes path of a slew is sampled: every 0.05 s and every row.
pub fn path_times(rates: &[(f64, nalgebra::Vector3<f64>)], duration_s: f64) -> Vec<f64> {
    let n = (duration_s / 0.05).round() as usize;
    let mut t: Vec<f64> = (0..=n).map(|i| duration_s * i as f64 / n as f64).collect();
    t.extend(rates.iter().map(|r| r.0).filter(|&x| x <= duration_s));
    t.sort_by(f64::total_cmp);
    t.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    t
}

/// Azimuth (deg, from north through east, in [−180, 180)) and elevation (deg, up positive) of
/// a direction given in NED.
pub fn azimuth_elevation(v: &nalgebra::Vector3<f64>) -> (f64, f64) {
    let az = v.y.atan2(v.x).to_degrees();
    let el = (-v.z / v.norm()).clamp(-1.0, 1.0).asin().to_degrees();
    (az, el)
}

/// Angle (deg) between two (azimuth, elevation) directions.
pub fn angle_between_deg(a: (f64, f64), b: (f64, f64)) -> f64 {
    let v = |(az, el): (f64, f64)| {
        let (az, el) = (az.to_radians(), el.to_radians());
        nalgebra::Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    };
    v(a).angle(&v(b)).to_degrees()
}

/// A step of the sampled path longer than this (deg) is a jump (an ideal switch), not drawn.
pub const PATH_JUMP_DEG: f64 = 20.0;

/// Split a path of (azimuth, elevation) where the azimuth wraps or the direction jumps.
pub fn split_at_wraps(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in points {
        let cur = out.last_mut().expect("non-empty");
        if let Some(last) = cur.last() {
            if (p.0 - last.0).abs() > 180.0 || angle_between_deg(*last, *p) > PATH_JUMP_DEG {
                out.push(Vec::new());
            }
        }
        out.last_mut().expect("non-empty").push(*p);
    }
    out.retain(|s| !s.is_empty());
    out
}

/// The platform axes of a replayed slew in the site's NED frame at t = 0 (fixed in inertial
/// space), as (azimuth, elevation) per axis at each of `times`.
pub fn platform_axes_path(
    summary: &Summary,
    calibration: &CalibrationSummary,
    rates: &[(f64, nalgebra::Vector3<f64>)],
    times: &[f64],
) -> [Vec<(f64, f64)>; 3] {
    let scenario = &summary.scenario;
    let c_l_to_i = scenario.system().fixture.c_ned_to_ecef();
    let att = slewcal::study::replayed_slew_attitude(scenario, &calibration.name, rates, times);
    let mut out: [Vec<(f64, f64)>; 3] = Default::default();
    for c in &att {
        let c_p_to_l = c_l_to_i.transpose() * c;
        for (a, path) in out.iter_mut().enumerate() {
            path.push(azimuth_elevation(&c_p_to_l.column(a).into_owned()));
        }
    }
    out
}

/// Each greedy slew's rate history and the path of its platform axes.
fn slew_figures(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    let mut out = Vec::new();
    for slew in &files.slews {
        let c = &summary.calibrations[slew.calibration];
        let stem = c.file_stem();
        let label = calibration_label(c);
        let form = summary.scenario.optimal_slew.design_covector.as_str();
        let series: Vec<Series> = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(a, axis)| Series::Line {
                name: format!("omega_{axis}"),
                segments: vec![slew.rates.iter().map(|(t, w)| (*t, w[a])).collect()],
            })
            .collect();
        let (x, y) = line_axes(&series, Scale::Linear);
        let title = format!("Rate history of {label}, designed with the {form} covector");
        out.push(Plot {
            file: format!("slew_rate_{stem}.svg"),
            caption: format!(
                "Body rate ω_IP^P chosen at t = 0 and after every fix (slew_{stem}.csv); the \
                 rate ramps linearly between decisions."
            ),
            chart: (Chart::over_time(
                summary,
                &title,
                x,
                Axis {
                    label: "body rate (rad/s)".into(),
                    range: y,
                    scale: Scale::Linear,
                },
                series,
                SeriesLabelPosition::UpperRight,
            )),
            title,
        });
        let times = path_times(&slew.rates, c.duration_s);
        let paths = platform_axes_path(summary, c, &slew.rates, &times);
        let series: Vec<Series> = paths
            .iter()
            .zip(["x_P", "y_P", "z_P"])
            .map(|(p, name)| Series::Line {
                name: name.to_string(),
                segments: split_at_wraps(p),
            })
            .collect();
        let title = format!("Platform axes path of {label}, designed with the {form} covector");
        out.push(Plot {
            file: format!("slew_axes_{stem}.svg"),
            caption: format!(
                "Azimuth and elevation of the platform's x, y, z axes in the site's NED frame at \
                 t = 0 (inertially fixed), every 0.05 s, recomputed by replaying slew_{stem}.csv \
                 through the library's designed-slew profile{}.",
                if c.name == "improved_optimal_slew" {
                    " with the scenario's reorientation"
                } else {
                    ""
                }
            ),
            chart: (Chart {
                title: title.clone(),
                subtitle: scenario_line(summary),
                x: Axis {
                    label: "azimuth (deg)".into(),
                    range: (-180.0, 180.0),
                    scale: Scale::Linear,
                },
                y: Axis {
                    label: "elevation (deg)".into(),
                    range: (-90.0, 90.0),
                    scale: Scale::Linear,
                },
                series,
                x_categories: None,
                legend: SeriesLabelPosition::UpperRight,
            }),
            title,
        });
    }
    out
}

/// A short name of an instrument block for a bar chart's axis.
pub fn short_block(block: &str) -> String {
    block
        .replace("gyro_", "g ")
        .replace("accel_", "a ")
        .replace("misalignment", "misal.")
        .replace("scale_factor", "scale f.")
        .replace("nonorthogonality", "nonorth.")
}

/// The variance one block adds to the index: downrange plus crossrange (m²).
pub fn block_variance(r: &slewcal::study::MissionResult, block: &str) -> f64 {
    r.budget_m2.downrange.get(block).copied().unwrap_or(0.0)
        + r.budget_m2.crossrange.get(block).copied().unwrap_or(0.0)
}

/// The instrument blocks of a mission's budget (without the `correlation` rest).
pub fn budget_blocks(m: &MissionSummary) -> Vec<String> {
    m.uncalibrated
        .budget_m2
        .downrange
        .keys()
        .filter(|b| *b != "correlation")
        .cloned()
        .collect()
}

/// The error budget per block, before and after each calibration.
fn budget_figures(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    summary
        .missions
        .iter()
        .map(|m| {
            let blocks = budget_blocks(m);
            let results: Vec<_> = std::iter::once(&m.uncalibrated).chain(&m.results).collect();
            let n = results.len() as f64;
            let width = 0.8 / n;
            let series: Vec<Series> = results
                .iter()
                .enumerate()
                .map(|(j, r)| Series::Bars {
                    name: r.calibration.clone(),
                    bars: blocks
                        .iter()
                        .enumerate()
                        .map(|(k, b)| {
                            (
                                k as f64 - 0.4 + width * (j as f64 + 0.5),
                                block_variance(r, b),
                            )
                        })
                        .filter(|(_, v)| *v > 0.0)
                        .collect(),
                    width,
                })
                .collect();
            let y = nice_range(
                series.iter().flat_map(|s| match s {
                    Series::Bars { bars, .. } => bars.iter().map(|b| b.1).collect(),
                    _ => Vec::new(),
                }),
                Scale::Log,
            );
            let title = format!(
                "Error budget, {} mission, {} covector: miss variance by block",
                m.name,
                m.covector.as_str()
            );
            let stem = crate::study_files::index_file(m)
                .trim_start_matches("index_")
                .replace(".csv", "");
            Plot {
                file: format!("budget_{stem}.svg"),
                caption: "σ²_DR + σ²_CR (m², log scale) each instrument-error block contributes, \
                          uncalibrated and after each calibration (summary.json, \
                          missions[].budget_m2); the cross-block correlation rest is not drawn; \
                          blocks contributing 0 have no bar."
                    .to_string(),
                chart: (Chart {
                    title: title.clone(),
                    subtitle: scenario_line(summary),
                    x: Axis {
                        label: "instrument-error block".into(),
                        range: (-0.5, blocks.len() as f64 - 0.5),
                        scale: Scale::Linear,
                    },
                    y: Axis {
                        label: "miss variance σ²_DR + σ²_CR (m²)".into(),
                        range: y,
                        scale: Scale::Log,
                    },
                    series,
                    x_categories: Some(blocks.iter().map(|b| short_block(b)).collect()),
                    legend: SeriesLabelPosition::UpperRight,
                }),
                title,
            }
        })
        .collect()
}

/// Smallest normalized eigenvalue drawn in the spectrum figure.
pub const SPECTRUM_FLOOR: f64 = 1e-12;

/// The observability spectrum of every calibration.
fn spectrum_figure(files: &StudyFiles) -> Option<Plot> {
    let summary = &files.summary;
    if summary.calibrations.is_empty() {
        return None;
    }
    let series: Vec<Series> = summary
        .calibrations
        .iter()
        .map(|c| Series::Line {
            name: c.file_stem(),
            segments: vec![c
                .observability
                .normalized_spectrum
                .iter()
                .enumerate()
                .filter(|(_, v)| **v >= SPECTRUM_FLOOR)
                .map(|(k, v)| ((k + 1) as f64, *v))
                .collect()],
        })
        .collect();
    let n = summary
        .calibrations
        .iter()
        .map(|c| c.observability.normalized_spectrum.len())
        .max()
        .unwrap_or(1);
    let y = nice_range(
        series.iter().flat_map(|s| match s {
            Series::Line { segments, .. } => segments.iter().flatten().map(|p| p.1).collect(),
            _ => Vec::new(),
        }),
        Scale::Log,
    );
    let title =
        "Observability spectrum: eigenvalues of the prior-normalized information".to_string();
    Some(Plot {
        file: "observability.svg".into(),
        caption: format!(
            "Eigenvalues μ of D J D (J the information of the fixes, D the prior 1σ), largest \
             first, per calibration (summary.json, observability.normalized_spectrum); μ below \
             {SPECTRUM_FLOOR:e} is not drawn, μ ≤ {:e} counts as unobservable.",
            slewcal::analysis::UNOBSERVABLE_INFORMATION
        ),
        chart: (Chart {
            title: title.clone(),
            subtitle: scenario_line(summary),
            x: Axis {
                label: "eigenvalue number (largest first)".into(),
                range: (0.5, n as f64 + 0.5),
                scale: Scale::Linear,
            },
            y: Axis {
                label: "normalized information μ (1)".into(),
                range: y,
                scale: Scale::Log,
            },
            series,
            x_categories: None,
            legend: SeriesLabelPosition::UpperRight,
        }),
        title,
    })
}

/// A figure before drawing.
struct Plot {
    file: String,
    title: String,
    caption: String,
    chart: Chart,
}

/// Every figure of a study, in report order, drawn as SVG and PNG.
pub fn all_figures(files: &StudyFiles) -> Vec<Figure> {
    let mut plots = sigma_figures(files);
    plots.extend(index_figures(files));
    plots.extend(flight_figure(files));
    plots.extend(slew_figures(files));
    plots.extend(budget_figures(files));
    plots.extend(spectrum_figure(files));
    plots
        .into_iter()
        .map(|p| Figure {
            svg: render(&p.chart),
            png: render_png(&p.chart),
            file: p.file,
            title: p.title,
            caption: p.caption,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_range_is_whole_decades_and_linear_range_is_padded() {
        assert_eq!(
            nice_range([3e2, 4e5, 0.0, f64::NAN], Scale::Log),
            (1e2, 1e6)
        );
        assert_eq!(nice_range([10.0], Scale::Log), (10.0, 100.0));
        let (a, b) = nice_range([0.0, 10.0], Scale::Linear);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        assert_eq!(nice_range([], Scale::Linear), (0.0, 1.0));
    }

    #[test]
    fn log_ticks_print_decades_and_short_mantissas() {
        assert_eq!(tick_label(9.99999999996e9, Scale::Log), "1e10");
        assert_eq!(tick_label(1e-8, Scale::Log), "1e-8");
        assert_eq!(tick_label(0.9999999999, Scale::Log), "1e0");
        assert_eq!(tick_label(2.0000001e3, Scale::Log), "2e3");
        assert_eq!(tick_label(2.5e-3, Scale::Log), "2.5e-3");
        assert_eq!(tick_label(-0.00001, Scale::Linear), "0");
        assert_eq!(tick_label(2.5, Scale::Linear), "2.5");
    }

    #[test]
    fn pixel_mapping_is_linear_in_value_or_in_log10() {
        let lin = Axis {
            label: String::new(),
            range: (0.0, 10.0),
            scale: Scale::Linear,
        };
        assert_eq!(to_pixel(&lin, 100.0, 600.0, 5.0), 350.0);
        let log = Axis {
            label: String::new(),
            range: (1.0, 1e4),
            scale: Scale::Log,
        };
        assert!((to_pixel(&log, 500.0, 100.0, 100.0) - 300.0).abs() < 1e-9);
    }

    /// The axes element states where the range corners land, and the series points sit at the
    /// mapped pixels (within rounding).
    #[test]
    fn rendered_points_follow_the_stated_axis_mapping() {
        let chart = Chart {
            title: "t".into(),
            subtitle: "s".into(),
            x: Axis {
                label: "x".into(),
                range: (0.0, 4.0),
                scale: Scale::Linear,
            },
            y: Axis {
                label: "y".into(),
                range: (1.0, 1e4),
                scale: Scale::Log,
            },
            series: vec![Series::Line {
                name: "a".into(),
                segments: vec![vec![(0.0, 1.0), (1.0, 10.0), (3.0, 5e3)]],
            }],
            x_categories: None,
            legend: SeriesLabelPosition::UpperRight,
        };
        let svg = render(&chart);
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let axes = doc
            .descendants()
            .find(|n| n.attribute("class") == Some("axes"))
            .unwrap();
        let px: Vec<f64> = axes
            .attribute("data-x-pixels")
            .unwrap()
            .split(' ')
            .map(|v| v.parse().unwrap())
            .collect();
        let py: Vec<f64> = axes
            .attribute("data-y-pixels")
            .unwrap()
            .split(' ')
            .map(|v| v.parse().unwrap())
            .collect();
        let line = doc
            .descendants()
            .find(|n| n.attribute("data-series") == Some("a"))
            .unwrap();
        let pts: Vec<(f64, f64)> = line
            .attribute("points")
            .unwrap()
            .split_whitespace()
            .map(|p| {
                let (a, b) = p.split_once(',').unwrap();
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        assert_eq!(pts.len(), 3);
        for ((x, y), (qx, qy)) in [(0.0, 1.0), (1.0, 10.0), (3.0, 5e3)].iter().zip(&pts) {
            assert!((to_pixel(&chart.x, px[0], px[1], *x) - qx).abs() <= 1.0);
            assert!((to_pixel(&chart.y, py[0], py[1], *y) - qy).abs() <= 1.0);
        }
        assert!(!svg.contains("@@series"));
    }

    #[test]
    fn wraps_split_the_path_and_directions_map_to_azimuth_elevation() {
        let s = split_at_wraps(&[(170.0, 0.0), (179.0, 1.0), (-179.0, 2.0), (-170.0, 3.0)]);
        assert_eq!(s.len(), 2);
        assert_eq!(s[1][0], (-179.0, 2.0));
        let s = split_at_wraps(&[(0.0, 0.0), (1.0, 0.0), (90.0, 0.0), (91.0, 0.0)]);
        assert_eq!(s.len(), 2);
        let (az, el) = azimuth_elevation(&nalgebra::Vector3::new(0.0, 1.0, 0.0));
        assert!((az - 90.0).abs() < 1e-12 && el.abs() < 1e-12);
        let (_, el) = azimuth_elevation(&nalgebra::Vector3::new(0.0, 0.0, 1.0));
        assert!((el + 90.0).abs() < 1e-12);
    }
}
