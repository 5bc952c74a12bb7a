//! A sweep's figures, from its `sweep.json` ([`SweepReport`]): the index of the first mission
//! and covector form against the varied key, one line per calibration (against the point's
//! number when several keys vary but do not form a two-key grid), or for two keys that form a
//! grid a heat map per calibration; the best point is marked on each.

use super::{Plot, Section};
use crate::chart::{nice_range, Axis, Cell, Chart, Legend, Scale, Series};
use slewcal::study::sweep::SweepReport;

/// The numeric value of key `k` at every point (none if one is not a number).
fn key_values(report: &SweepReport, k: usize) -> Option<Vec<f64>> {
    let key = &report.keys[k];
    report
        .points
        .iter()
        .map(|p| p.overrides.get(key).and_then(|v| v.as_f64()))
        .collect()
}

/// A log axis when the values are positive and span two decades or more.
fn axis_scale(values: &[f64]) -> Scale {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(*v), b.max(*v)));
    if lo > 0.0 && hi / lo >= 100.0 {
        Scale::Log
    } else {
        Scale::Linear
    }
}

fn axis(label: &str, values: &[f64], scale: Scale) -> Axis {
    let range = match scale {
        Scale::Log => {
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(0.0, f64::max);
            (lo / 1.2, hi * 1.2)
        }
        Scale::Linear => nice_range(values.iter().copied(), Scale::Linear),
    };
    Axis {
        label: label.to_string(),
        range,
        scale,
    }
}

/// The value of `column` at every point (NaN where it has none).
fn column_values(report: &SweepReport, column: &str) -> Vec<f64> {
    let Some(c) = report.columns.iter().position(|x| x == column) else {
        return vec![f64::NAN; report.points.len()];
    };
    report
        .points
        .iter()
        .map(|p| p.values[c].unwrap_or(f64::NAN))
        .collect()
}

/// `<mission>/<form>` of the index lines' first column, in words.
fn what_index(report: &SweepReport) -> String {
    let Some((_, c)) = report.index_lines.first() else {
        return String::new();
    };
    let p: Vec<&str> = c.split('/').collect();
    format!("mission `{}`, {} covector", p[1], p[2])
}

fn subtitle(report: &SweepReport) -> String {
    let failed = if report.failed.is_empty() {
        String::new()
    } else {
        format!(", {} failed (not drawn)", report.failed.len())
    };
    format!(
        "slewcal sweep --what {}: {} points{failed}",
        report.what.as_str(),
        report.points.len()
    )
}

/// Every figure of a sweep: a heat map per line for a two-key grid, else the line figure.
pub fn sweep_plots(report: &SweepReport) -> Vec<Plot> {
    if report.index_lines.is_empty() || report.points.is_empty() {
        return Vec::new();
    }
    if report.keys.len() == 2 {
        if let (Some(x), Some(y)) = (key_values(report, 0), key_values(report, 1)) {
            let distinct = |v: &[f64]| {
                let mut d = v.to_vec();
                d.sort_by(f64::total_cmp);
                d.dedup();
                d
            };
            let (dx, dy) = (distinct(&x), distinct(&y));
            if dx.len() * dy.len() == report.points.len() && dx.len() > 1 && dy.len() > 1 {
                return report
                    .index_lines
                    .iter()
                    .enumerate()
                    .map(|(k, (line, column))| heat_map(report, k, line, column, &x, &y, &dx, &dy))
                    .collect();
            }
        }
    }
    vec![line_figure(report)]
}

/// The index against the varied key (or the point's number), one line per calibration.
fn line_figure(report: &SweepReport) -> Plot {
    let (x, label) = match (report.keys.len(), key_values(report, 0)) {
        (1, Some(x)) => (x, report.keys[0].clone()),
        _ => (
            (0..report.points.len()).map(|i| i as f64).collect(),
            format!("point ({})", report.keys.join(", ")),
        ),
    };
    let mut series: Vec<Series> = report
        .index_lines
        .iter()
        .map(|(line, column)| {
            let v = column_values(report, column);
            let mut pts: Vec<(f64, f64)> = x
                .iter()
                .zip(&v)
                .filter(|(_, v)| v.is_finite() && **v > 0.0)
                .map(|(x, v)| (*x, *v))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series::line(line.clone(), pts)
        })
        .collect();
    if let Some(b) = &report.best {
        series.push(Series::Points {
            name: format!("best: point {} ({})", b.point, b.line),
            points: vec![(x[b.point], b.value)],
        });
    }
    let ys: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points())
        .map(|p| p.1)
        .collect();
    let scale = axis_scale(&x);
    Plot {
        file: "sweep_index.svg".into(),
        caption: format!(
            "The final mission index (m²) of {} at every point of the sweep, one line per \
             calibration (a Monte Carlo: the covariance's and the sample's); the circle marks \
             the smallest.",
            what_index(report)
        ),
        section: Section::Sweep,
        chart: Chart {
            title: format!("Mission index against {label}"),
            subtitle: subtitle(report),
            x: axis(&label, &x, scale),
            y: Axis::log("mission index (m²)", nice_range(ys, Scale::Log)),
            series,
            x_categories: None,
            legend: Legend::UpperRight,
        },
    }
}

/// The cell edges of sorted distinct values: midpoints (in log10 on a log axis), the ends half
/// a spacing out.
fn edges(d: &[f64], scale: Scale) -> Vec<(f64, f64)> {
    let t = |v: f64| if scale == Scale::Log { v.log10() } else { v };
    let back = |v: f64| {
        if scale == Scale::Log {
            10f64.powf(v)
        } else {
            v
        }
    };
    let n = d.len();
    (0..n)
        .map(|i| {
            let lo = if i == 0 {
                t(d[0]) - (t(d[1]) - t(d[0])) / 2.0
            } else {
                (t(d[i - 1]) + t(d[i])) / 2.0
            };
            let hi = if i + 1 == n {
                t(d[n - 1]) + (t(d[n - 1]) - t(d[n - 2])) / 2.0
            } else {
                (t(d[i]) + t(d[i + 1])) / 2.0
            };
            (back(lo), back(hi))
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn heat_map(
    report: &SweepReport,
    k: usize,
    line: &str,
    column: &str,
    x: &[f64],
    y: &[f64],
    dx: &[f64],
    dy: &[f64],
) -> Plot {
    let v = column_values(report, column);
    let (sx, sy) = (axis_scale(dx), axis_scale(dy));
    let (ex, ey) = (edges(dx, sx), edges(dy, sy));
    let at = |d: &[f64], v: f64| d.iter().position(|w| *w == v).expect("a distinct value");
    let cells: Vec<Cell> = (0..report.points.len())
        .filter(|&i| v[i].is_finite() && v[i] > 0.0)
        .map(|i| Cell {
            x: ex[at(dx, x[i])],
            y: ey[at(dy, y[i])],
            value: v[i],
        })
        .collect();
    let (lo, hi) = cells.iter().fold((f64::INFINITY, 0.0f64), |(a, b), c| {
        (a.min(c.value), b.max(c.value))
    });
    let mut series = vec![Series::Cells {
        name: format!("index (m², log): {lo:.3e} dark … {hi:.3e} yellow"),
        cells,
        range: (lo, hi),
        scale: Scale::Log,
    }];
    // This line's smallest (first in point order on a tie).
    let best = (0..v.len())
        .filter(|&i| v[i].is_finite())
        .min_by(|&a, &b| v[a].total_cmp(&v[b]));
    if let Some(b) = best {
        series.push(Series::Points {
            name: format!("best of {line}: point {b}, {:.3e} m²", v[b]),
            points: vec![(x[b], y[b])],
        });
    }
    let overall = report
        .best
        .as_ref()
        .map(|b| format!(" (best of all: point {}, {})", b.point, b.line))
        .unwrap_or_default();
    let range = |e: &[(f64, f64)]| (e[0].0, e[e.len() - 1].1);
    let safe: String = line
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Plot {
        file: format!("sweep_heatmap_{k}_{safe}.svg"),
        caption: format!(
            "The final mission index (m²) of {} after {line} at every point of the sweep, \
             colour on a log scale; the circle marks this calibration's smallest{overall}.",
            what_index(report)
        ),
        section: Section::Sweep,
        chart: Chart {
            title: format!(
                "{line}: mission index over {} × {}",
                report.keys[0], report.keys[1]
            ),
            subtitle: subtitle(report),
            x: Axis {
                label: report.keys[0].clone(),
                range: range(&ex),
                scale: sx,
            },
            y: Axis {
                label: report.keys[1].clone(),
                range: range(&ey),
                scale: sy,
            },
            series,
            x_categories: None,
            legend: Legend::UpperRight,
        },
    }
}
