//! `slewcal design [SCENARIO] [--mission NAME | --joint] [--reorientations N] [--seed S]
//! [--starts N] [--out DIR] [--json]`: one optimized slew (`slewcal::study::design`), its
//! index beside its class's floor and beside every thesis maneuver's for the same missions,
//! and its rate file `slew_optimized_slew_<mission>.csv` (`joint` for a joint design).
//!
//! On a rate-table scenario (`fixture.kind = "rate_table"`) it designs the table's sequence
//! instead (`slewcal::study::table_design`): every instrument state's 1σ beside the scenario's
//! own rotations', their ratio and the worst, and the designed scenario `table_design.toml`.
//!
//! `--json` prints the library's [`slewcal::study::design::DesignResult`] (or, on a rate
//! table, [`slewcal::study::table_design::TableDesignResult`]; schemas in `docs/schemas/`)
//! through a `serde_json::Value`, whose objects keep their keys in sorted order.

use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::{prepare_dir, print, println, write_file};
use crate::progress::Progress;
use crate::tables::render;
use slewcal::study::design::{design_slew, DesignOutcome, DesignRequest};
use slewcal::study::files::{file_stem, reorient_file_name, slew_file_name};
use slewcal::study::table_design::{design_table, TableDesignOutcome, TableDesignRequest};
use slewcal::study::CalibrationRun;
use std::path::Path;

/// The designed scenario a rate-table design writes.
pub const TABLE_DESIGN_TOML: &str = "table_design.toml";

/// The designed orientations a hand-held design writes.
pub const HANDHELD_DESIGN_CSV: &str = "handheld_design.csv";

pub fn run(
    path: Option<&Path>,
    request: &DesignRequest,
    out: &Path,
    json: bool,
    quiet: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    prepare_dir("--out", out)?;
    if scenario.fixture.kind == "rate_table" {
        return table(&scenario, &origin, request, out, json, quiet);
    }
    if scenario.fixture.kind == "handheld" {
        return handheld(&scenario, &origin, request, out, json);
    }
    let progress = Progress::counter("design", "evaluations", quiet);
    let outcome =
        design_slew(&scenario, request, Some(progress.ticker())).map_err(CliError::study)?;
    progress.finish();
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
        return println(&json_text(&outcome.result()));
    }
    print(&report(&outcome, &origin, &file.display().to_string()))
}

/// `result` as pretty JSON, through a `serde_json::Value` (its objects' keys sorted).
fn json_text<T: serde::Serialize>(result: &T) -> String {
    let value = serde_json::to_value(result).expect("a design result serializes");
    serde_json::to_string_pretty(&value).expect("a JSON value serializes")
}

fn label(run: &CalibrationRun) -> String {
    match &run.mission {
        Some(m) => format!("{}/{m}", run.name),
        None => run.name.clone(),
    }
}

fn report(outcome: &DesignOutcome, origin: &str, file: &str) -> String {
    let d = &outcome.design;
    let form = outcome.form();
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
        for why in &r.summary.stopped {
            s.push_str(&format!("note: start {why}\n"));
        }
        if !r.summary.stopped.is_empty() {
            s.push('\n');
        }
    }
    let missions = outcome.designed_for();
    let mut header = vec!["maneuver".to_string()];
    header.extend(missions.iter().map(|m| format!("{m} index m²")));
    let mut rows = Vec::new();
    let index_row = |name: String, run: &CalibrationRun| -> Vec<String> {
        let mut row = vec![name];
        for m in &missions {
            row.push(
                outcome
                    .final_index(run, m, form)
                    .map_or("—".into(), |v| format!("{v:.1}")),
            );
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
        "Mission index ({} covector) at the end of the calibration\n\n",
        form.as_str()
    ));
    s.push_str(&render(&header, &rows));
    s.push_str(&format!("\nwrote {file}\n"));
    s
}

/// A hand-held scenario's designed sequence ([`slewcal::study::handheld_design`]): the
/// orientations, each state's 1σ beside the planned sequence's, `handheld_design.csv`.
fn handheld(
    scenario: &slewcal::scenario::Scenario,
    origin: &str,
    request: &DesignRequest,
    out: &Path,
    json: bool,
) -> Result<(), CliError> {
    refuse_slew_flags(request)?;
    if let Some(flag) = [
        ("--seed", request.seed.is_some()),
        ("--starts", request.random_starts.is_some()),
    ]
    .iter()
    .find_map(|(f, given)| given.then_some(*f))
    {
        return Err(CliError::BadArgument {
            flag: flag.into(),
            value: "(given)".into(),
            allowed: "nothing on a hand-held scenario (the design is greedy from the planned \
                      sequence's first orientation; handheld.seed draws the planned one)"
                .into(),
        });
    }
    let design =
        slewcal::study::handheld_design::design_handheld(scenario).map_err(CliError::study)?;
    let mut csv = String::from("k,orientation,up_x,up_y,up_z\n");
    for (k, o) in design.orientations.iter().enumerate() {
        let [x, y, z] = o.up_in_body;
        csv.push_str(&format!("{k},\"{}\",{x:?},{y:?},{z:?}\n", o.orientation));
    }
    let file = out.join(HANDHELD_DESIGN_CSV);
    write_file(&file, csv)?;
    if json {
        return println(&json_text(&design));
    }
    let orientations: Vec<Vec<String>> = design
        .orientations
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let [x, y, z] = o.up_in_body;
            vec![
                k.to_string(),
                o.orientation.clone(),
                format!("[{x:+.3}, {y:+.3}, {z:+.3}]"),
            ]
        })
        .collect();
    let states: Vec<Vec<String>> = design
        .states
        .iter()
        .map(|s| {
            vec![
                s.name.clone(),
                format!("{:.3e}", s.prior_sigma),
                format!("{:.3e}", s.designed_sigma),
                format!("{:.3e}", s.planned_sigma),
                format!("{:.3}", s.designed_sigma / s.planned_sigma),
            ]
        })
        .collect();
    let header = |h: &[&str]| h.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    print(&format!(
        "slewcal design — hand-held sequence, scenario: {origin}\n\
         {} orientations, statics of {} samples, by the greedy measure of the suggestion (the three worst-observed states)\n\n{}\n\
         1σ after the designed sequence and after the planned one (handheld.seed), in the batch fit's information form\n\n{}\n\
         worst designed/planned ratio {:.3}\nwrote {}\n",
        design.orientations.len(),
        design.static_samples,
        render(&header(&["k", "put down", "up in the body"]), &orientations),
        render(&header(&["state", "prior 1σ", "designed 1σ", "planned 1σ", "designed/planned"]), &states),
        design.worst_ratio,
        file.display()
    ))
}

/// The flags of a slew design that a table design has no use for.
fn refuse_slew_flags(request: &DesignRequest) -> Result<(), CliError> {
    let given = [
        ("--mission", request.mission.clone()),
        ("--joint", request.joint.then(|| "true".to_string())),
        (
            "--reorientations",
            (request.reorientations != 0).then(|| request.reorientations.to_string()),
        ),
    ];
    match given.into_iter().find_map(|(f, v)| v.map(|v| (f, v))) {
        Some((flag, value)) => Err(CliError::BadArgument {
            flag: flag.into(),
            value,
            allowed: "nothing on a rate-table or hand-held scenario (fixture.kind = \
                      \"rate_table\" designs the table's sequence: --seed and --starts only; \
                      \"handheld\" the orientations: no flag)"
                .into(),
        }),
        None => Ok(()),
    }
}

fn table(
    scenario: &slewcal::scenario::Scenario,
    origin: &str,
    request: &DesignRequest,
    out: &Path,
    json: bool,
    quiet: bool,
) -> Result<(), CliError> {
    refuse_slew_flags(request)?;
    let table_request = TableDesignRequest {
        seed: request.seed,
        random_starts: request.random_starts,
    };
    let progress = Progress::counter("table design", "covariance runs", quiet);
    let outcome =
        design_table(scenario, &table_request, &|| progress.tick_on()).map_err(CliError::study)?;
    progress.finish();
    let file = out.join(TABLE_DESIGN_TOML);
    write_file(&file, table_scenario_text(&outcome, origin))?;
    if json {
        return println(&json_text(&outcome.result()));
    }
    print(&table_report(&outcome, origin, &file.display().to_string()))
}

/// The designed scenario with a header that says where it came from and what it gives.
fn table_scenario_text(o: &TableDesignOutcome, origin: &str) -> String {
    let (worst_i, worst) = o.worst();
    format!(
        "# A rate-table sequence designed by `slewcal design` (slewcal {}) from {origin}:\n\
         # {} turns in {:.1} s (the reference rotations: {:.1} s). Worst ratio of a state's final\n\
         # 1σ to the reference's: {worst:.3} ({}).\n\n{}",
        env!("CARGO_PKG_VERSION"),
        o.design.laid.turns.len(),
        o.design_total_s(),
        o.reference_total_s,
        o.states[worst_i],
        o.scenario.to_toml_string()
    )
}

fn sequence_text(o: &TableDesignOutcome) -> String {
    o.design
        .laid
        .turns
        .iter()
        .map(|t| {
            format!(
                "{:.1} s, {}{:+.0}°",
                t.dwell_before_s,
                t.turn.axis_name(),
                t.turn.angle_deg()
            )
        })
        .chain(std::iter::once(format!(
            "{:.1} s",
            o.design.laid.dwell_after_s
        )))
        .collect::<Vec<_>>()
        .join(" · ")
}

fn table_report(o: &TableDesignOutcome, origin: &str, file: &str) -> String {
    let d = &o.design;
    let mut s = format!("slewcal design — rate table — scenario: {origin}\n");
    s.push_str(&format!(
        "{} starts, {} covariance runs, best from `{}`\n",
        d.starts.len(),
        d.evaluations(),
        d.starts[d.best_start].label
    ));
    s.push_str(&format!(
        "designed: {} turns in {:.1} s (reference: {} rotations in {:.1} s)\n  {}\n\n",
        d.laid.turns.len(),
        o.design_total_s(),
        o.reference_rotations,
        o.reference_total_s,
        sequence_text(o)
    ));
    let header: Vec<String> = ["state", "unit", "reference 1σ", "design 1σ", "ratio"]
        .map(String::from)
        .to_vec();
    let ratios = o.ratios();
    let rows: Vec<Vec<String>> = (0..o.states.len())
        .map(|i| {
            vec![
                o.states[i].clone(),
                o.units[i].clone(),
                format!("{:.4e}", o.reference_sigma[i]),
                format!("{:.4e}", o.design_sigma[i]),
                format!("{:.3}", ratios[i]),
            ]
        })
        .collect();
    s.push_str(&render(&header, &rows));
    let (wi, w) = o.worst();
    s.push_str(&format!(
        "\nworst ratio {w:.3} ({}); {} of {} states at or below 1\n",
        o.states[wi],
        ratios.iter().filter(|r| **r <= 1.0).count(),
        ratios.len()
    ));
    if let Some((group, floor)) = o.floor() {
        s.push_str(&format!(
            "floor: no sequence of {:.1} s reaches a worst ratio below {floor:.3} ({group}: its \
             information budget)\n",
            o.design_total_s()
        ));
    }
    s.push_str(&format!("wrote {file}\n"));
    s
}
