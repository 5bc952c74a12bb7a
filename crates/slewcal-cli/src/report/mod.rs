//! `report.html`: one self-contained file (inline CSS and SVG, no script, no external font or
//! image) with the scenario, every table of the study, every figure, and an explanation of
//! each result in the thesis's terms, all computed from a study directory read back
//! ([`StudyFiles`]). The page and its tables are built by [`html`]; a sweep's report is
//! [`sweep`]'s.

use crate::figures::{index_figure_file, Figure, Section};
use crate::study_files::{
    block_variance, budget_blocks, calibration_label, instrument_blocks, scenario_line, CsvTable,
    StudyFiles, FIGURES_DIR,
};
use crate::tables::{miss_cells, shown};
use html::{g, Html};
use slewcal::study::{MissionResult, MissionSummary, Summary};

mod html;
mod sweep;

pub use sweep::sweep_report_html;

/// Mean log10 improvement of a block at or above which the report calls it observed.
pub const OBSERVED: f64 = 0.5;
/// Mean log10 improvement below which the report calls a block not observed.
pub const NOT_OBSERVED: f64 = 0.1;

/// The scenario's values as (key path, value), flattened from its JSON form.
fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<Vec<String>>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        other => out.push(vec![prefix.to_string(), other.to_string()]),
    }
}

/// Mean log10 improvement of each instrument block for calibration `k`.
fn block_improvement(summary: &Summary, k: usize) -> Vec<(String, f64)> {
    let c = &summary.calibrations[k];
    instrument_blocks(summary)
        .into_iter()
        .map(|(b, states)| {
            let mean = states
                .iter()
                .map(|s| c.log10_improvement.get(s).copied().unwrap_or(0.0))
                .sum::<f64>()
                / states.len() as f64;
            (b, mean)
        })
        .collect()
}

/// What a calibration observes, in words computed from its results.
fn observes_text(summary: &Summary, k: usize) -> String {
    let c = &summary.calibrations[k];
    let blocks = block_improvement(summary, k);
    let pick = |f: &dyn Fn(f64) -> bool| -> String {
        let v: Vec<String> = blocks
            .iter()
            .filter(|(_, m)| f(*m))
            .map(|(b, m)| format!("{b} ({m:.2})"))
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    };
    let o = &c.observability;
    format!(
        "{}: observes {} (mean log10 σ₀/σ ≥ {OBSERVED}); partly {}; does not observe {} \
         (< {NOT_OBSERVED}). The information has rank {} of {} states; {} unobservable \
         combination(s).",
        calibration_label(c),
        pick(&|m| m >= OBSERVED),
        pick(&|m| (NOT_OBSERVED..OBSERVED).contains(&m)),
        pick(&|m| m < NOT_OBSERVED),
        o.rank,
        summary.states.len(),
        o.unobservable.len()
    )
}

/// Who wins a mission: the calibration with the smallest index, against the runner-up and the
/// prior, and the block that dominates what it leaves.
fn winner_text(summary: &Summary, m: &MissionSummary) -> String {
    let mut sorted: Vec<&MissionResult> = m.results.iter().collect();
    sorted.sort_by(|a, b| a.miss.index_m2.total_cmp(&b.miss.index_m2));
    let Some(best) = sorted.first() else {
        return format!("Mission {}: no calibration was run.", m.name);
    };
    let blocks = budget_blocks(m);
    let mut s = String::new();
    if let Some((b, v)) = blocks
        .iter()
        .map(|b| (b, block_variance(&m.uncalibrated, b)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        let blind: Vec<String> = summary
            .calibrations
            .iter()
            .enumerate()
            .filter(|(_, c)| slewcal::study::judges_mission(c.mission.as_deref(), &m.name))
            .filter(|(k, _)| {
                block_improvement(summary, *k)
                    .iter()
                    .any(|(bb, i)| bb == b && *i < NOT_OBSERVED)
            })
            .map(|(_, c)| c.name.clone())
            .collect();
        s.push_str(&format!(
            "Uncalibrated, {b} dominates the miss ({} of {} m²); {}. ",
            g(v),
            g(m.uncalibrated.miss.index_m2),
            if blind.is_empty() {
                "every calibration observes it".to_string()
            } else {
                let verb = if blind.len() == 1 { "does" } else { "do" };
                format!("{} {verb} not observe it", blind.join(", "))
            }
        ));
    }
    s.push_str(&format!(
        "{} wins the {} mission with the {} covector: index {} m² (CEP {:.2} m), {:.1}× below \
         the uncalibrated {} m²",
        best.calibration,
        m.name,
        m.covector.as_str(),
        g(best.miss.index_m2),
        best.miss.cep_m,
        m.uncalibrated.miss.index_m2 / best.miss.index_m2,
        g(m.uncalibrated.miss.index_m2)
    ));
    if let Some(second) = sorted.get(1) {
        s.push_str(&format!(
            ", {:.2}× below the runner-up {} ({} m²)",
            second.miss.index_m2 / best.miss.index_m2,
            second.calibration,
            g(second.miss.index_m2)
        ));
    }
    if let Some((b, v)) = blocks
        .iter()
        .map(|b| (b, block_variance(best, b)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    {
        s.push_str(&format!(
            ". What it leaves is dominated by {b} ({} m² of σ²_DR + σ²_CR)",
            g(v)
        ));
    }
    s.push('.');
    s
}

/// Rows of the index history at t = 0, the row nearest every 5 s, and the last row.
fn index_rows(table: &CsvTable) -> Vec<Vec<String>> {
    let t = table.column("time_s").unwrap_or_default();
    let Some(&t_end) = t.last() else {
        return Vec::new();
    };
    let mut picks = vec![0usize];
    let mut target = 5.0;
    while target <= t_end + 1e-9 {
        let i = (0..t.len())
            .min_by(|&a, &b| (t[a] - target).abs().total_cmp(&(t[b] - target).abs()))
            .unwrap_or(0);
        if picks.last() != Some(&i) {
            picks.push(i);
        }
        target += 5.0;
    }
    if picks.last() != Some(&(t.len() - 1)) {
        picks.push(t.len() - 1);
    }
    picks
        .iter()
        .map(|&i| {
            let mut r = vec![format!("{:.2}", t[i])];
            r.extend(table.rows[i].iter().skip(1).map(|v| g(*v)));
            r
        })
        .collect()
}

/// The whole report: a one-screen summary (the winner of each mission, the headline figure and
/// the first mission's index figure), then the missions, the instrument errors, the
/// observability and the slews with their tables and figures, and last the reference tables
/// (calibrations, scenario) and the list of files.
pub fn report_html(files: &StudyFiles, figures: &[Figure]) -> String {
    let summary = &files.summary;
    let fig = |section: Section| -> Vec<&Figure> {
        figures.iter().filter(|f| f.section == section).collect()
    };
    // The first mission's index figure (Figure 6-9 of the default study) opens the report.
    let headline_index: Option<&Figure> = summary.missions.first().and_then(|m| {
        let file = index_figure_file(m);
        figures
            .iter()
            .find(|f| f.section == Section::Mission(0) && f.file == file)
    });
    let mut h = Html::page("slewcal study report");
    h.out
        .push_str("<section class=\"summary\" id=\"summary\">\n");
    h.p(&format!(
        "Covariance analysis of the {}-state IMU error model on a centrifuge (Becker 2005, \
         Chapter 6), written by slewcal {} from summary.json and the CSV files beside this \
         report. {}.",
        summary.states.len(),
        summary.slewcal_version,
        scenario_line(summary)
    ));
    if !summary.missions.is_empty() {
        let items: Vec<String> = summary
            .missions
            .iter()
            .filter_map(|m| {
                let best = m
                    .results
                    .iter()
                    .min_by(|a, b| a.miss.index_m2.total_cmp(&b.miss.index_m2))?;
                Some(format!(
                    "{} mission, {} covector: {} wins (index {} m², CEP {:.2} m, {:.1}× below \
                     uncalibrated)",
                    m.name,
                    m.covector.as_str(),
                    best.calibration,
                    g(best.miss.index_m2),
                    best.miss.cep_m,
                    m.uncalibrated.miss.index_m2 / best.miss.index_m2
                ))
            })
            .collect();
        h.p("Which calibration wins which mission (smallest index λ_DRᵀP_iiλ_DR + λ_CRᵀP_iiλ_CR, §6.2):");
        h.list(&items);
    }
    let opening: Vec<&Figure> = fig(Section::Summary)
        .into_iter()
        .chain(headline_index)
        .collect();
    if !opening.is_empty() {
        h.out.push_str("<div class=\"pair\">\n");
        for f in opening {
            h.figure(f);
        }
        h.out.push_str("</div>\n");
    }
    h.out.push_str(
        "<nav><ul><li><a href=\"#missions\">Missions (Figures 6-9, 6-10)</a></li>\
         <li><a href=\"#instrument-errors\">Instrument errors (Figures 6-1 to 6-8)</a></li>\
         <li><a href=\"#observability\">Observability</a></li>\
         <li><a href=\"#slews\">Greedy slews</a></li>\
         <li><a href=\"#calibrations\">Calibrations</a></li>\
         <li><a href=\"#scenario\">Scenario</a></li>\
         <li><a href=\"#files\">Files</a></li></ul></nav>\n",
    );
    h.out.push_str("</section>\n");

    // Missions.
    h.h(2, "missions", "Missions (Figures 6-9 and 6-10)");
    if let Some(m) = summary.missions.first() {
        let sc = &summary.scenario.mission;
        h.kv_table(
            "flight",
            "The solved flight",
            &["quantity".into(), "value".into()],
            &[
                vec!["azimuth (deg)".into(), format!("{}", sc.azimuth_deg)],
                vec!["thrust (g)".into(), format!("{}", sc.thrust_g)],
                vec![
                    "launch elevation (deg)".into(),
                    format!("{:.4}", m.launch_elevation_deg),
                ],
                vec![
                    "burnout time (s)".into(),
                    format!("{:.3}", m.burnout_time_s),
                ],
                vec![
                    "burnout speed (m/s)".into(),
                    format!("{:.1}", m.burnout_speed_m_s),
                ],
                vec!["apogee (m)".into(), format!("{:.0}", m.apogee_m)],
                vec!["flight time (s)".into(), format!("{:.3}", m.flight_time_s)],
                vec![
                    "impact (deg)".into(),
                    format!(
                        "{:.5}, {:.5}",
                        m.impact_latitude_deg, m.impact_longitude_deg
                    ),
                ],
                vec!["ground range (m)".into(), format!("{:.1}", m.range_m)],
            ],
        );
        for f in fig(Section::Flight) {
            h.figure(f);
        }
    }
    for (k, (m, table)) in summary.missions.iter().zip(&files.index).enumerate() {
        let id = m.index_file_name().replace(".csv", "");
        h.h(
            3,
            &id,
            &format!("Mission {}, {} covector", m.name, m.covector.as_str()),
        );
        h.p(&winner_text(summary, m));
        let mut rows = vec![miss_cells(&m.uncalibrated)];
        rows.extend(m.results.iter().map(miss_cells));
        h.table(
            &format!("miss-{id}"),
            &format!(
                "Miss after calibration, {} mission, {} covector (index = σ²_DR + σ²_CR of the instrument errors)",
                m.name,
                m.covector.as_str()
            ),
            &["calibration", "index m²", "σ DR m", "σ CR m", "corr", "CEP m"].map(String::from),
            &rows,
        );
        for f in fig(Section::Mission(k)) {
            if headline_index.is_some_and(|g| std::ptr::eq(g, f)) {
                h.p(&format!(
                    "The index figure of this mission ({FIGURES_DIR}/{}) opens the report.",
                    f.file
                ));
            } else {
                h.figure(f);
            }
        }
        let results: Vec<&MissionResult> =
            std::iter::once(&m.uncalibrated).chain(&m.results).collect();
        let mut header = vec!["block".to_string()];
        for r in &results {
            header.push(format!("DR {}", r.calibration));
            header.push(format!("CR {}", r.calibration));
        }
        let rows: Vec<Vec<String>> = m
            .uncalibrated
            .budget_m2
            .downrange
            .keys()
            .map(|b| {
                let mut row = vec![b.clone()];
                for r in &results {
                    row.push(format!("{:.3e}", r.budget_m2.downrange[b]));
                    row.push(format!("{:.3e}", r.budget_m2.crossrange[b]));
                }
                row
            })
            .collect();
        h.table(
            &format!("budget-{id}"),
            &format!(
                "Error budget, {} mission, {} covector: miss variance by block (m²)",
                m.name,
                m.covector.as_str()
            ),
            &header,
            &rows,
        );
        let mut header = vec!["t s".to_string()];
        header.extend(table.header.iter().skip(1).cloned());
        h.table(
            &format!("index-{id}"),
            &format!(
                "Mission index (m²) against calibration time, {} mission, {} covector ({}, every 5 s, and the final time)",
                m.name,
                m.covector.as_str(),
                m.index_file_name()
            ),
            &header,
            &index_rows(table),
        );
    }

    // Instrument errors.
    h.h(
        2,
        "instrument-errors",
        "Instrument errors after calibration (Figures 6-1 to 6-8)",
    );
    for k in 0..summary.calibrations.len() {
        h.p(&observes_text(summary, k));
    }
    let states: Vec<String> = summary
        .calibrations
        .first()
        .map(|c| c.log10_improvement.keys().cloned().collect())
        .unwrap_or_default();
    let mut header = vec!["state".to_string(), "unit".into(), "initial 1σ".into()];
    header.extend(summary.calibrations.iter().map(|c| c.file_stem()));
    let rows: Vec<Vec<String>> = states
        .iter()
        .map(|s| {
            let mut r = vec![
                s.clone(),
                summary.units.get(s).cloned().unwrap_or_default(),
                g(summary.calibrations[0].initial_sigma[s]),
            ];
            r.extend(summary.calibrations.iter().map(|c| g(c.final_sigma[s])));
            r
        })
        .collect();
    h.table(
        "final-sigma",
        "1σ of each instrument error after calibration",
        &header,
        &rows,
    );
    // The same in the field's units (°/h, µg, ppm, arcsec, µg/g², cm, ms).
    let rows: Vec<Vec<String>> = states
        .iter()
        .map(|s| {
            let (unit, per_si) = summary.display_unit.get(s).map_or_else(
                || (summary.units.get(s).cloned().unwrap_or_default(), 1.0),
                |d| (d.name.clone(), d.per_si),
            );
            let mut r = vec![
                s.clone(),
                unit,
                shown(summary.calibrations[0].initial_sigma[s] * per_si),
            ];
            r.extend(
                summary
                    .calibrations
                    .iter()
                    .map(|c| shown(c.final_sigma[s] * per_si)),
            );
            r
        })
        .collect();
    h.table(
        "final-sigma-display",
        "1σ of each instrument error after calibration, in the field's units",
        &header,
        &rows,
    );
    let mut header = vec!["state".to_string(), "unit".into()];
    header.extend(summary.calibrations.iter().map(|c| c.file_stem()));
    let rows: Vec<Vec<String>> = states
        .iter()
        .map(|s| {
            let mut r = vec![s.clone(), summary.units.get(s).cloned().unwrap_or_default()];
            r.extend(
                summary
                    .calibrations
                    .iter()
                    .map(|c| format!("{:.4}", c.log10_improvement[s])),
            );
            r
        })
        .collect();
    h.table(
        "log10-improvement",
        "Δ = log10(σ₀/σ), the improvement of each 1σ (the measure of Figures 6-1 to 6-8); larger is better",
        &header,
        &rows,
    );
    for f in fig(Section::InstrumentErrors) {
        h.figure(f);
    }

    // Observability.
    h.h(2, "observability", "Observability (thesis §4.1–4.2)");
    for c in &summary.calibrations {
        let o = &c.observability;
        h.h(
            3,
            &format!("observability-{}", c.file_stem()),
            &calibration_label(c),
        );
        if o.unobservable.is_empty() {
            h.p("Every direction of the state is observed by the fixes alone: the prior-free information is full rank.");
        } else {
            h.p(&format!(
                "{} combination(s) stay unobservable (normalized information ≤ {:e}): only the prior knows them.",
                o.unobservable.len(),
                slewcal::analysis::UNOBSERVABLE_INFORMATION
            ));
            h.list(
                &o.unobservable
                    .iter()
                    .map(|u| u.to_string())
                    .collect::<Vec<_>>(),
            );
        }
        if !o.weakest.is_empty() {
            h.p("Weakest observed directions (normalized information μ):");
            h.list(
                &o.weakest
                    .iter()
                    .map(|w| format!("μ = {:.3e}: {w}", w.normalized_information))
                    .collect::<Vec<_>>(),
            );
        }
        let mut rows = vec![
            vec!["rank of J".to_string(), o.rank.to_string()],
            vec![
                "information index tr(P₀⁻¹ + J) (eq. 4.21)".into(),
                g(o.information_index),
            ],
            vec![
                "log det(P₀ P_N⁻¹) (nats)".into(),
                format!("{:.3}", o.log_det_information_gain),
            ],
            vec![
                "tr(J⁻¹) (eq. 4.11)".into(),
                o.trace_p_prior_free
                    .map(g)
                    .unwrap_or_else(|| "J singular".into()),
            ],
        ];
        for (name, v) in &o.lambda_p_lambda_prior_free {
            rows.push(vec![
                format!("λᵀJ⁺λ (eq. 4.15), {name} (m²)"),
                v.map(g)
                    .unwrap_or_else(|| "λ sees an unobservable combination".into()),
            ]);
        }
        for p in &o.correlated_pairs {
            rows.push(vec![
                format!("correlation {} / {}", p.a, p.b),
                format!("{:+.3}", p.correlation),
            ]);
        }
        h.kv_table(
            &format!("observability-{}", c.file_stem()),
            &format!(
                "Prior-free and information figures, {}",
                calibration_label(c)
            ),
            &["quantity".into(), "value".into()],
            &rows,
        );
    }
    for f in fig(Section::Observability) {
        h.figure(f);
    }

    // Slews.
    h.h(2, "slews", "Greedy slews");
    if files.slews.is_empty() {
        h.p("The study designed no slew.");
    } else {
        h.p(&format!(
            "Each greedy slew chooses, at t = 0 and after every fix, the body rate on a {}-level grid \
             (|ω| ≤ {} rad/s per axis) that best reduces the {} mission covectors' variance \
             (criterion `{}`).",
            summary.scenario.optimal_slew.levels,
            summary.scenario.optimal_slew.rate_limit_rad_s,
            summary.scenario.optimal_slew.design_covector.as_str(),
            serde_json::to_value(summary.scenario.optimal_slew.criterion)
                .map(|v| v.as_str().unwrap_or_default().to_string())
                .unwrap_or_default()
        ));
    }
    for f in fig(Section::Slews) {
        h.figure(f);
    }

    // Calibrations.
    h.h(2, "calibrations", "Calibrations");
    let rows: Vec<Vec<String>> = summary
        .calibrations
        .iter()
        .map(|c| {
            vec![
                c.file_stem(),
                c.switches
                    .map(|s| s.as_str().to_string())
                    .unwrap_or_default(),
                c.mission.clone().unwrap_or_default(),
                format!("{}", c.duration_s),
                c.fixes.to_string(),
                c.steps.to_string(),
                c.observability.rank.to_string(),
                format!("{:.2}", c.observability.log_det_information_gain),
            ]
        })
        .collect();
    h.table(
        "calibrations",
        "The calibration runs",
        &[
            "calibration",
            "switches",
            "designed for",
            "duration s",
            "fixes",
            "steps",
            "rank of J",
            "log det gain (nats)",
        ]
        .map(String::from),
        &rows,
    );

    // Scenario.
    h.h(2, "scenario", "Scenario: every resolved value");
    let mut rows = Vec::new();
    flatten(
        "",
        &serde_json::to_value(&summary.scenario).expect("the scenario serializes"),
        &mut rows,
    );
    h.kv_table(
        "scenario",
        "Every resolved scenario value",
        &["key".into(), "value".into()],
        &rows,
    );

    // Files.
    h.h(2, "files", "Files");
    let mut files_list = files.data_file_names();
    files_list.extend(
        figures
            .iter()
            .map(|f| format!("{FIGURES_DIR}/{} (and {})", f.file, f.png_file())),
    );
    h.p(&format!(
        "This report holds {} tables and {} figures; the directory holds:",
        h.tables,
        figures.len()
    ));
    h.list(&files_list);
    h.finish()
}
