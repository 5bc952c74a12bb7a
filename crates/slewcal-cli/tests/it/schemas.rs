//! Every JSON file the program writes validates against its schema in `docs/schemas/` (the
//! library generates them from the types, `slewcal::schemas`; its `regress_` test keeps the
//! committed files equal to them): summary.json of the default study and of a study with an
//! optimized slew (its `design` report), estimate.json and calibration.json of a short
//! simulate → estimate, the report of a small Monte Carlo, and what `design --json` prints
//! for a slew (a joint design on the default scenario with a one-start search) and for a rate
//! table's sequence (the 6-position example with a small search). A broken copy of each fails.

use assert_cmd::Command;
use serde_json::{json, Value};
use std::fs;
use std::path::Path;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

fn read_json(path: &Path) -> Value {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The committed schema `docs/schemas/<name>`, compiled.
fn validator(name: &str) -> jsonschema::JSONSchema {
    let schema = read_json(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../docs/schemas")
            .join(name),
    );
    jsonschema::JSONSchema::compile(&schema).unwrap()
}

/// `value` validates against `schema`; the errors say where it does not.
fn assert_valid(schema: &jsonschema::JSONSchema, value: &Value, what: &str) {
    if let Err(errors) = schema.validate(value) {
        let errors: Vec<String> = errors
            .map(|e| format!("{} at {}", e, e.instance_path))
            .collect();
        panic!("{what} does not validate:\n{}", errors.join("\n"));
    }
}

/// A copy of `value` with the value at JSON pointer `pointer` replaced by `by`.
fn broken(value: &Value, pointer: &str, by: Value) -> Value {
    let mut v = value.clone();
    *v.pointer_mut(pointer)
        .unwrap_or_else(|| panic!("{pointer} not in the file")) = by;
    v
}

/// Run `cmd`, which writes its files whether or not the result passes its consistency check:
/// exit 0, or exit 3 for an inconsistent estimate (or a Monte Carlo NEES outside its interval).
fn run_written(cmd: &mut Command) {
    let o = cmd.output().unwrap();
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn study(scenario: Option<&Path>, out: &Path) -> Value {
    let mut cmd = slewcal();
    cmd.args(["--quiet", "study"]);
    if let Some(s) = scenario {
        cmd.arg(s);
    }
    cmd.arg("--out").arg(out).assert().success();
    read_json(&out.join("summary.json"))
}

#[test]
fn summary_json_of_the_default_study_validates() {
    let dir = tempfile::tempdir().unwrap();
    let summary = study(None, &dir.path().join("out"));
    let schema = validator("summary.schema.json");
    assert_valid(&schema, &summary, "summary.json");
    assert!(!summary["missions"].as_array().unwrap().is_empty());
    for (pointer, by) in [
        ("/missions/0/range_m", json!("far")),
        ("/calibrations/0/fixes", json!(-1)),
        ("/missions/0/covector", json!("sideways")),
        ("/scenario/centrifuge", json!([])),
    ] {
        assert!(
            !schema.is_valid(&broken(&summary, pointer, by.clone())),
            "summary.json with {pointer} = {by} validates"
        );
    }
    let mut missing = summary.clone();
    missing.as_object_mut().unwrap().remove("calibrations");
    assert!(
        !schema.is_valid(&missing),
        "summary.json without calibrations"
    );
}

/// An optimized slew's summary carries its design report (flattened `DesignSummary`).
#[test]
fn summary_json_with_an_optimized_design_validates() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("os.toml");
    fs::write(
        &sc,
        "[study]\ncalibrations = [\"optimized_slew\"]\nmissions = [\"slewing\"]\n\
         covectors = [\"fixed_time\"]\n[optimized_slew]\nrandom_starts = 1\nmax_iters = 40\n",
    )
    .unwrap();
    let summary = study(Some(&sc), &dir.path().join("out"));
    let design = &summary["calibrations"][0]["design"];
    assert!(design.is_object(), "no design report: {design}");
    let schema = validator("summary.schema.json");
    assert_valid(&schema, &summary, "summary.json (optimized slew)");
    assert!(!schema.is_valid(&broken(
        &summary,
        "/calibrations/0/design/floor_index_m2",
        json!("low")
    )));
}

#[test]
fn estimate_and_calibration_json_of_an_estimate_validate() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenario = d.join("scenario.toml");
    fs::write(&scenario, "").unwrap();
    slewcal()
        .args(["--quiet", "simulate"])
        .arg(&scenario)
        .args(["--calibration", "six_position", "--seed", "7", "--out"])
        .arg(d.join("sim"))
        .assert()
        .success();
    // Exit 3 says the estimate is inconsistent; its files are written all the same.
    run_written(
        slewcal()
            .args(["--quiet", "estimate"])
            .arg(d.join("sim/scenario.toml"))
            .arg("--imu")
            .arg(d.join("sim/imu.csv"))
            .arg("--fixes")
            .arg(d.join("sim/fixes.csv"))
            .arg("--out")
            .arg(d.join("est")),
    );
    let estimate = read_json(&d.join("est/estimate.json"));
    let schema = validator("estimate.schema.json");
    assert_valid(&schema, &estimate, "estimate.json");
    for (pointer, by) in [
        ("/states/0/sigma", json!("small")),
        ("/consistent", json!("yes")),
        ("/imu_format", json!("xlsx")),
        ("/compensation/gyro_bias", json!(1.0)),
    ] {
        assert!(
            !schema.is_valid(&broken(&estimate, pointer, by.clone())),
            "estimate.json with {pointer} = {by} validates"
        );
    }
    let calibration = read_json(&d.join("est/calibration.json"));
    let schema = validator("calibration.schema.json");
    assert_valid(&schema, &calibration, "calibration.json");
    assert!(!schema.is_valid(&broken(&calibration, "/gyroscope/bias", json!("none"))));
}

#[test]
fn montecarlo_report_validates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mc");
    // Exit 3: the NEES of so few runs may fall outside its interval; the report is written.
    run_written(
        slewcal()
            .args(["--quiet", "montecarlo", "--calibration", "six_position"])
            .args(["--runs", "3", "--seed", "2", "--out"])
            .arg(&out),
    );
    let report = read_json(&out.join("montecarlo_six_position.json"));
    assert_eq!(report["runs"], 3);
    assert!(!report["missions"].as_array().unwrap().is_empty());
    let schema = validator("montecarlo.schema.json");
    assert_valid(&schema, &report, "the Monte Carlo report");
    for (pointer, by) in [
        ("/runs", json!(-3)),
        ("/nees/per_run", json!(1.0)),
        ("/filter_vs_covariance_sigma", json!([1.0])),
        ("/missions/0/covector", json!(0)),
    ] {
        assert!(
            !schema.is_valid(&broken(&report, pointer, by.clone())),
            "the Monte Carlo report with {pointer} = {by} validates"
        );
    }
}

/// `slewcal --quiet design ARGS --json`'s stdout as JSON (the command must succeed).
fn design_json(args: &[&std::ffi::OsStr]) -> Value {
    let o = slewcal()
        .args(["--quiet", "design", "--json"])
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// A joint slew design (both default missions) on the default scenario, its search cut to one
/// random start of 40 iterations and no extra starts (`--starts 0`).
#[test]
fn design_json_of_a_slew_validates() {
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("small.toml");
    fs::write(&sc, "[optimized_slew]\nrandom_starts = 1\nmax_iters = 40\n").unwrap();
    let out = dir.path().join("out");
    let design = design_json(&[
        sc.as_os_str(),
        "--joint".as_ref(),
        "--starts".as_ref(),
        "0".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(design["mission"], "joint");
    let missions: Vec<&String> = design["index_m2"].as_object().unwrap().keys().collect();
    assert_eq!(missions, ["slewing", "stabilized"]);
    assert!(design["design"]["floor_index_m2"].is_array(), "{design}");
    let schema = validator("design.schema.json");
    assert_valid(&schema, &design, "design --json (slew)");
    for (pointer, by) in [
        ("/covector", json!("sideways")),
        ("/index_m2/slewing", json!("far")),
        ("/compared/0/calibration", json!(3)),
        ("/design/floor_index_m2", json!("low")),
        ("/design/reorientations", json!(-1)),
    ] {
        assert!(
            !schema.is_valid(&broken(&design, pointer, by.clone())),
            "design --json with {pointer} = {by} validates"
        );
    }
    let mut missing = design.clone();
    missing.as_object_mut().unwrap().remove("compared");
    assert!(!schema.is_valid(&missing), "design --json without compared");
}

/// A rate table's designed sequence: the 6-position example at a coarser step, its search cut
/// to one random start of 4 sweeps at most 5 turns.
#[test]
fn design_json_of_a_rate_table_validates() {
    let dir = tempfile::tempdir().unwrap();
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/rate_table_6_position.toml"
    );
    let text = fs::read_to_string(example).unwrap();
    assert!(text.contains("step_s = 0.02"), "the example's step changed");
    let sc = dir.path().join("table.toml");
    fs::write(
        &sc,
        format!(
            "[table_design]\nmax_turns = 5\nmax_sweeps = 4\nrandom_starts = 1\n\
             search_step_s = 0.2\npolish_sweeps = 2\n\n{}",
            text.replace("step_s = 0.02", "step_s = 0.1")
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let design = design_json(&[sc.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(design["fixture"], "rate_table");
    assert!(!design["sequence"].as_array().unwrap().is_empty());
    assert!(!design["floors"].as_array().unwrap().is_empty(), "{design}");
    let schema = validator("table_design.schema.json");
    assert_valid(&schema, &design, "design --json (rate table)");
    for (pointer, by) in [
        ("/fixture", json!("centrifuge")),
        ("/sequence/0/angle_deg", json!("90")),
        ("/starts/0/sweeps", json!(-1)),
        ("/floors/0/worst_ratio_floor", json!(null)),
        ("/ratio", json!({})),
    ] {
        assert!(
            !schema.is_valid(&broken(&design, pointer, by.clone())),
            "design --json (rate table) with {pointer} = {by} validates"
        );
    }
    let mut missing = design.clone();
    missing.as_object_mut().unwrap().remove("states");
    assert!(
        !schema.is_valid(&missing),
        "design --json (rate table) without states"
    );
}
