//! A sweep's `report.html` (`slewcal sweep`): what ran where, the best point, the figures,
//! the index of every calibration at every point, the failed points, the base scenario.

use super::html::{esc, g, Html};
use crate::figures::{Figure, Section};

/// A sweep's `report.html`: its Sweep section — what ran where, the best point, the figures,
/// the index of every calibration at every point, and the failed points with their errors —
/// then the base scenario, from `sweep.json`'s content.
pub fn sweep_report_html(
    report: &slewcal::study::sweep::SweepReport,
    figures: &[Figure],
) -> String {
    let mut h = Html::page("slewcal sweep report");
    h.out.push_str("<section class=\"sweep\" id=\"sweep\">\n");
    h.h(2, "sweep-section", "Sweep");
    h.p(&format!(
        "slewcal {} ran `{}` at {} points of {} (written to sweep.csv and sweep.json beside \
         this report); {} failed.",
        report.slewcal_version,
        report.what.as_str(),
        report.points.len(),
        report.keys.join(" × "),
        report.failed.len()
    ));
    if let Some(b) = &report.best {
        let p = &report.points[b.point];
        let set: Vec<String> = p
            .overrides
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        h.p(&format!(
            "Best point: {} ({}), {} with index {} m² (column {}).",
            b.point,
            set.join(", "),
            b.line,
            g(b.value),
            b.column
        ));
    }
    if !report.inconsistent.is_empty() {
        h.p(&format!(
            "The Monte Carlo of points {:?} disagrees with the filter's covariance (NEES \
             outside its χ² 99 % interval).",
            report.inconsistent
        ));
    }
    for f in figures.iter().filter(|f| f.section == Section::Sweep) {
        h.figure(f);
    }
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(report.keys.iter().cloned());
    header.extend(report.index_lines.iter().map(|(l, _)| l.clone()));
    header.push("error".into());
    let cols: Vec<Option<usize>> = report
        .index_lines
        .iter()
        .map(|(_, c)| report.columns.iter().position(|x| x == c))
        .collect();
    let rows: Vec<Vec<String>> = report
        .points
        .iter()
        .map(|p| {
            let mut r = vec![p.point.to_string()];
            r.extend(p.overrides.values().map(|v| v.to_string()));
            r.extend(cols.iter().map(|c| {
                c.and_then(|c| p.values[c])
                    .map(g)
                    .unwrap_or_else(|| "—".into())
            }));
            r.push(p.error.clone().unwrap_or_default());
            r
        })
        .collect();
    h.table(
        "sweep-points",
        "The final mission index (m²) of every calibration at every point (the figure's lines)",
        &header,
        &rows,
    );
    if !report.failed.is_empty() {
        let items: Vec<String> = report
            .failed
            .iter()
            .map(|&i| {
                format!(
                    "point {i}: {}",
                    report.points[i].error.clone().unwrap_or_default()
                )
            })
            .collect();
        h.h(3, "sweep-failed", "Failed points");
        h.list(&items);
    }
    h.out.push_str("</section>\n");
    h.h(2, "scenario", "Base scenario");
    h.out.push_str(&format!(
        "<pre>{}</pre>\n",
        esc(&report.scenario.to_toml_string())
    ));
    h.finish()
}
