//! The mission figures: Figures 6-9 and 6-10 of the thesis (the mission index of every
//! calibration against time, per mission and covector form, from the `index_` CSVs), the
//! flight (from `flight.csv`) and each mission's error budget by block (from summary.json).

use super::{chart, index_figure_file, time_axis, Plot, Section};
use crate::chart::{data_ranges, nice_range, y_values, Axis, Chart, Legend, Scale, Series};
use crate::study_files::{block_variance, budget_blocks, StudyFiles};
use slewcal::study::{FlightPoint, Summary};

/// Figures 6-9 and 6-10: the mission index of every calibration against time, per mission and
/// covector form.
pub(super) fn index_figures(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    summary
        .missions
        .iter()
        .zip(&files.index)
        .enumerate()
        .map(|(i, (m, table))| {
            let t = table.column("time_s").expect("checked by StudyFiles::read");
            let series: Vec<Series> = table
                .header
                .iter()
                .skip(1)
                .map(|name| {
                    let v = table.column(name).expect("a header name");
                    Series::line(
                        name.clone(),
                        t.iter()
                            .zip(&v)
                            .filter(|(_, v)| v.is_finite() && **v > 0.0)
                            .map(|(t, v)| (*t, *v)),
                    )
                })
                .collect();
            let figure = slewcal::scenario::mission_kind(&m.name)
                .and_then(|k| k.thesis_index_figure())
                .map(|f| format!("Figure {f}: "))
                .unwrap_or_default();
            let title = format!(
                "{figure}mission index against time, {} mission, {} covector",
                m.name,
                m.covector.as_str()
            );
            let (x, y) = data_ranges(&series, Scale::Log);
            Plot {
                file: index_figure_file(m),
                caption: format!(
                    "Index λ_DRᵀP_iiλ_DR + λ_CRᵀP_iiλ_CR (m², log scale) of every calibration \
                     after every fix, from {}; designed slews are the ones designed for this \
                     mission ({} switches where a calibration switches).",
                    m.index_file_name(),
                    switch_kinds(summary)
                ),
                section: Section::Mission(i),
                chart: chart(
                    summary,
                    title,
                    time_axis(x),
                    Axis::log("mission index (m²)", y),
                    series,
                    Legend::LowerLeft,
                ),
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

/// The flight: altitude against ground range, burnout and apogee marked (none without
/// missions).
pub(super) fn flight_figure(files: &StudyFiles) -> Vec<Plot> {
    let Some(m) = files.summary.missions.first() else {
        return Vec::new();
    };
    let f = &files.flight;
    let km = |p: &FlightPoint| (p.ground_range_m / 1e3, p.altitude_m / 1e3);
    let burnout = f.iter().min_by(|a, b| {
        (a.time_s - m.burnout_time_s)
            .abs()
            .total_cmp(&(b.time_s - m.burnout_time_s).abs())
    });
    let apogee = f
        .iter()
        .max_by(|a, b| a.altitude_m.total_cmp(&b.altitude_m));
    let (Some(burnout), Some(apogee)) = (burnout.map(km), apogee.map(km)) else {
        return Vec::new();
    };
    let series = vec![
        Series::line("trajectory", f.iter().map(km)),
        Series::Points {
            name: "burnout".into(),
            points: vec![burnout],
        },
        Series::Points {
            name: "apogee".into(),
            points: vec![apogee],
        },
    ];
    let (x, y) = data_ranges(&series, Scale::Linear);
    let title = format!(
        "Flight: altitude against ground range, elevation {:.3}°, range {:.1} km",
        m.launch_elevation_deg,
        m.range_m / 1e3
    );
    vec![Plot {
        file: "flight.svg".into(),
        caption: format!(
            "Every node of the solved flight (flight.csv): burnout at t = {:.2} s, {:.1} m/s; \
             apogee {:.1} km; impact after {:.1} s.",
            m.burnout_time_s,
            m.burnout_speed_m_s,
            m.apogee_m / 1e3,
            m.flight_time_s
        ),
        section: Section::Flight,
        chart: chart(
            &files.summary,
            title,
            Axis::linear("ground range (km)", x),
            Axis::linear("altitude (km)", (0.0, y.1)),
            series,
            Legend::LowerMiddle,
        ),
    }]
}

/// Bars of one group fill this much of the unit slot of their category.
const GROUP_SPAN: f64 = 0.8;

/// The width of one bar when `bars` bars share a category's group.
fn bar_width(bars: usize) -> f64 {
    GROUP_SPAN / bars as f64
}

/// The x centre of bar `j` of category `k`'s group of bars `width` wide (the group is centred
/// on `k`).
fn bar_x(k: usize, j: usize, width: f64) -> f64 {
    k as f64 - GROUP_SPAN / 2.0 + width * (j as f64 + 0.5)
}

/// The log y range of bar series with two decades of headroom above the bars for the legend.
fn bars_log_range(series: &[Series]) -> (f64, f64) {
    let (lo, hi) = nice_range(y_values(series), Scale::Log);
    (lo, hi * 100.0)
}

/// The headline figure: every mission's index after each calibration, uncalibrated first (the
/// lowest bar of a group wins that mission), one group per mission and covector form.
pub(super) fn headline_figure(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    if summary.missions.is_empty() {
        return Vec::new();
    }
    // The calibrations in the order they first appear, uncalibrated first.
    let mut names: Vec<String> = Vec::new();
    for m in &summary.missions {
        for r in std::iter::once(&m.uncalibrated).chain(&m.results) {
            if !names.contains(&r.calibration) {
                names.push(r.calibration.clone());
            }
        }
    }
    let width = bar_width(names.len());
    let series: Vec<Series> = names
        .iter()
        .enumerate()
        .map(|(j, name)| Series::Bars {
            name: name.clone(),
            bars: summary
                .missions
                .iter()
                .enumerate()
                .filter_map(|(k, m)| {
                    std::iter::once(&m.uncalibrated)
                        .chain(&m.results)
                        .find(|r| &r.calibration == name)
                        .map(|r| (bar_x(k, j, width), r.miss.index_m2))
                })
                .filter(|(_, v)| *v > 0.0)
                .collect(),
            width,
        })
        .collect();
    let y = bars_log_range(&series);
    let n = summary.missions.len();
    vec![Plot {
        file: "summary_index.svg".into(),
        caption: "The mission index λ_DRᵀP_iiλ_DR + λ_CRᵀP_iiλ_CR (m², log scale) at the end of \
                  each calibration, uncalibrated first, per mission and covector form \
                  (summary.json, missions[].results[].index_m2): the lowest bar of a group \
                  wins that mission."
            .to_string(),
        section: Section::Summary,
        chart: Chart {
            x_categories: Some(
                summary
                    .missions
                    .iter()
                    .map(|m| format!("{} ({})", m.name, m.covector.as_str()))
                    .collect(),
            ),
            ..chart(
                summary,
                "Mission index after each calibration: the lowest bar wins".to_string(),
                Axis::linear("mission (covector form)", (-0.5, n as f64 - 0.5)),
                Axis::log("mission index (m²)", y),
                series,
                Legend::UpperRight,
            )
        },
    }]
}

/// A short name of an instrument block for a bar chart's axis.
fn short_block(block: &str) -> String {
    block
        .replace("gyro_", "g ")
        .replace("accel_", "a ")
        .replace("misalignment", "misal.")
        .replace("scale_factor", "scale f.")
        .replace("nonorthogonality", "nonorth.")
}

/// The error budget per block, before and after each calibration.
pub(super) fn budget_figures(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    summary
        .missions
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let blocks = budget_blocks(m);
            let results: Vec<_> = std::iter::once(&m.uncalibrated).chain(&m.results).collect();
            let width = bar_width(results.len());
            let series: Vec<Series> = results
                .iter()
                .enumerate()
                .map(|(j, r)| Series::Bars {
                    name: r.calibration.clone(),
                    bars: blocks
                        .iter()
                        .enumerate()
                        .map(|(k, b)| (bar_x(k, j, width), block_variance(r, b)))
                        .filter(|(_, v)| *v > 0.0)
                        .collect(),
                    width,
                })
                .collect();
            let y = bars_log_range(&series);
            let title = format!(
                "Error budget, {} mission, {} covector: miss variance by block",
                m.name,
                m.covector.as_str()
            );
            let stem = m
                .index_file_name()
                .trim_start_matches("index_")
                .replace(".csv", "");
            Plot {
                file: format!("budget_{stem}.svg"),
                caption: "σ²_DR + σ²_CR (m², log scale) each instrument-error block contributes, \
                          uncalibrated and after each calibration (summary.json, \
                          missions[].budget_m2); the cross-block correlation rest is not drawn; \
                          blocks contributing 0 have no bar."
                    .to_string(),
                section: Section::Mission(i),
                chart: Chart {
                    x_categories: Some(blocks.iter().map(|b| short_block(b)).collect()),
                    ..chart(
                        summary,
                        title,
                        Axis::linear("instrument-error block", (-0.5, blocks.len() as f64 - 0.5)),
                        Axis::log("miss variance σ²_DR + σ²_CR (m²)", y),
                        series,
                        Legend::UpperRight,
                    )
                },
            }
        })
        .collect()
}
