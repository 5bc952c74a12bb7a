//! `slewcal design [SCENARIO] [--mission NAME | --joint] [--reorientations N] [--seed S]
//! [--starts N] [--out DIR] [--json]`: one optimized slew (`slewcal::study::design`), its
//! index beside its class's floor and beside every thesis maneuver's for the same missions,
//! and its rate file `slew_optimized_slew_<mission>.csv` (`joint` for a joint design).

use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::{prepare_dir, print, println, write_file};
use crate::tables::render;
use slewcal::study::design::{design_slew, DesignOutcome, DesignRequest};
use slewcal::study::files::{file_stem, reorient_file_name, slew_file_name};
use slewcal::study::CalibrationRun;
use std::path::Path;

pub fn run(
    path: Option<&Path>,
    request: &DesignRequest,
    out: &Path,
    json: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    prepare_dir("--out", out)?;
    let outcome = design_slew(&scenario, request).map_err(CliError::study)?;
    let design = &outcome.design;
    let mission = design.mission.clone().unwrap_or_default();
    let file = out.join(slew_file_name(&file_stem(&design.name, Some(&mission))));
    let rows = design.slew.as_deref().unwrap_or_default();
    write_file(&file, slewcal::sim::recorded::format_rate_csv(rows))?;
    let stem = file_stem(&design.name, Some(&mission));
    let reorient = out.join(reorient_file_name(&stem));
    if !design.reorientations.is_empty() {
        write_file(
            &reorient,
            slewcal::sim::recorded::format_reorient_csv(&design.reorientations),
        )?;
    }
    if json {
        return println(&serde_json::to_string_pretty(&json_of(&outcome)).expect("serializes"));
    }
    print(&report(&outcome, &origin, &file.display().to_string()))
}

/// The final index of `run` for mission `m` in the design covector form (its index history's
/// last entry).
fn final_index(outcome: &DesignOutcome, run: &CalibrationRun, m: &str, form: &str) -> Option<f64> {
    let k = outcome
        .missions
        .iter()
        .flat_map(|mr| {
            mr.covectors
                .iter()
                .map(move |c| (mr.name.as_str(), c.form.as_str()))
        })
        .position(|(n, f)| n == m && f == form)?;
    run.index_history.get(k).and_then(|h| h.last().copied())
}

fn label(run: &CalibrationRun) -> String {
    match &run.mission {
        Some(m) => format!("{}/{m}", run.name),
        None => run.name.clone(),
    }
}

fn designed_for(outcome: &DesignOutcome) -> Vec<String> {
    outcome
        .design
        .design
        .as_ref()
        .map(|d| d.summary.missions.clone())
        .unwrap_or_default()
}

fn report(outcome: &DesignOutcome, origin: &str, file: &str) -> String {
    let d = &outcome.design;
    let form = "fixed_time";
    let form = outcome
        .missions
        .first()
        .and_then(|m| m.covectors.first())
        .map_or(form, |c| c.form.as_str());
    let mut s = format!("slewcal design — scenario: {origin}\n");
    if let Some(r) = &d.design {
        s.push_str(&format!(
            "optimized slew for {} ({} reorientations): {} starts, {} objective-and-gradient \
             evaluations, best from `{}`\n\n",
            d.mission.as_deref().unwrap_or(""),
            r.summary.reorientations,
            r.summary.starts,
            r.summary.evaluations,
            r.summary.best_start
        ));
    }
    let missions = designed_for(outcome);
    let mut header = vec!["maneuver".to_string()];
    header.extend(missions.iter().map(|m| format!("{m} index m²")));
    let mut rows = Vec::new();
    let index_row = |name: String, run: &CalibrationRun| -> Vec<String> {
        let mut row = vec![name];
        for m in &missions {
            row.push(final_index(outcome, run, m, form).map_or("—".into(), |v| format!("{v:.1}")));
        }
        row
    };
    rows.push(index_row(label(d), d));
    if let Some(r) = &d.design {
        let mut row = vec![match r.summary.reorientations {
            0 => "floor (flown motion only)".to_string(),
            _ => "floor (ideal reorientations: x, y, z jumps together)".to_string(),
        }];
        row.extend(r.floor_index_m2.iter().map(|f| format!("{f:.1}")));
        rows.push(row);
    }
    for o in &outcome.others {
        rows.push(index_row(label(o), o));
    }
    s.push_str(&format!(
        "Mission index ({form} covector) at the end of the calibration\n\n"
    ));
    s.push_str(&render(&header, &rows));
    s.push_str(&format!("\nwrote {file}\n"));
    s
}

fn json_of(outcome: &DesignOutcome) -> serde_json::Value {
    let form = outcome
        .missions
        .first()
        .and_then(|m| m.covectors.first())
        .map_or("fixed_time", |c| c.form.as_str());
    let missions = designed_for(outcome);
    let indices = |run: &CalibrationRun| -> serde_json::Value {
        missions
            .iter()
            .map(|m| {
                (
                    m.clone(),
                    serde_json::json!(final_index(outcome, run, m, form)),
                )
            })
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    serde_json::json!({
        "calibration": outcome.design.name,
        "mission": outcome.design.mission,
        "covector": form,
        "design": outcome.design.design,
        "index_m2": indices(&outcome.design),
        "compared": outcome.others.iter().map(|o| serde_json::json!({
            "calibration": o.name,
            "mission": o.mission,
            "index_m2": indices(o),
        })).collect::<Vec<_>>(),
    })
}
