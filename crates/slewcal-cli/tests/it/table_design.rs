//! `slewcal design` on a rate table (issue 13): the designed sequence keeps its constraints
//! (at most `max_turns` turns of ±90° or 180° at the table's rate, dwells of at least
//! `min_dwell_s`, the length asked for), the local search never ends worse than it starts,
//! and the scenario file it writes is the sequence it scored: `study` of that file gives the
//! design's 1σ, and of the original scenario the reference 1σ.

use assert_cmd::Command;
use serde_json::Value;
use std::fs;
use std::path::Path;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

/// The 6-position example with a coarser step and a small search, so that the test is quick.
fn small_scenario(dir: &Path) -> std::path::PathBuf {
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/rate_table_6_position.toml"
    );
    let text = fs::read_to_string(example)
        .unwrap()
        .replace("step_s = 0.02", "step_s = 0.1");
    let text = format!(
        "[table_design]\nmax_turns = 5\nmax_sweeps = 4\nrandom_starts = 1\nsearch_step_s = 0.2\npolish_sweeps = 2\n\n{}",
        text
    );
    let p = dir.join("table.toml");
    fs::write(&p, text).unwrap();
    p
}

fn json_of(cmd: &mut Command) -> Value {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn final_sigma(study: &Value, states: &[Value]) -> Vec<f64> {
    let s = &study["calibrations"][0]["final_sigma"];
    states
        .iter()
        .map(|n| s[n.as_str().unwrap()].as_f64().unwrap())
        .collect()
}

#[test]
fn prop_table_design_keeps_its_constraints_and_writes_the_sequence_it_scored() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let out = dir.path().join("out");
    let d = json_of(
        slewcal()
            .arg("design")
            .arg(&scenario)
            .args(["--quiet", "--json", "--out"])
            .arg(&out),
    );
    // The constraints: half of the 6-position sequence's 414 s, at most 5 turns.
    assert_eq!(d["reference_total_s"].as_f64().unwrap(), 414.0);
    let total = d["design_total_s"].as_f64().unwrap();
    assert!((total - 207.0).abs() < 1e-9, "{total}");
    let seq = d["sequence"].as_array().unwrap();
    assert!(!seq.is_empty() && seq.len() <= 5, "{} turns", seq.len());
    let mut laid = 0.0;
    for t in seq {
        let angle = t["angle_deg"].as_f64().unwrap();
        assert!([90.0, -90.0, 180.0].contains(&angle), "{angle}");
        assert!(["+x", "+y", "+z"].contains(&t["axis"].as_str().unwrap()));
        assert_eq!(t["duration_s"].as_f64().unwrap(), angle.abs() / 10.0);
        assert!(t["dwell_before_s"].as_f64().unwrap() >= 10.0 - 1e-9);
        laid += t["dwell_before_s"].as_f64().unwrap() + t["duration_s"].as_f64().unwrap();
    }
    assert!(d["dwell_after_s"].as_f64().unwrap() >= 10.0 - 1e-9);
    assert!((laid + d["dwell_after_s"].as_f64().unwrap() - total).abs() < 1e-9);
    // Two starts (the scenario's rotations, one random) searched at 0.2 s and the polish of
    // the best at 0.1 s; none ends worse than it began.
    let starts = d["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 3);
    assert!(starts[2]["label"]
        .as_str()
        .unwrap()
        .starts_with("polish of"));
    for s in starts {
        // The merit (the soft maximum of the log ratios) is what the search lowers: it moves
        // only to a lower one, so this holds by construction.
        let (a, b) = (
            s["initial_merit"].as_f64().unwrap(),
            s["final_merit"].as_f64().unwrap(),
        );
        assert!(b <= a, "start {}'s merit went from {a} to {b}", s["label"]);
        // The worst ratio is not guaranteed to fall (a move that lowers the soft maximum may
        // raise the largest ratio a little); it does for these starts, and is checked so that
        // a change of the search that trades it away is seen.
        let (a, b) = (
            s["initial_worst_ratio"].as_f64().unwrap(),
            s["final_worst_ratio"].as_f64().unwrap(),
        );
        assert!(b <= a + 1e-12, "start {} went from {a} to {b}", s["label"]);
    }
    let ratios: Vec<f64> = d["ratio"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_f64().unwrap())
        .collect();
    let worst = ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(worst, d["worst_ratio"].as_f64().unwrap());
    assert_eq!(worst, starts[2]["final_worst_ratio"].as_f64().unwrap());
    // No sequence beats its information-budget floor, and the reference is above its own.
    for f in d["floors"].as_array().unwrap() {
        let floor = f["worst_ratio_floor"].as_f64().unwrap();
        assert!(worst >= floor, "{}: {worst} < {floor}", f["group"]);
    }
    for f in d["reference_floors"].as_array().unwrap() {
        assert!(
            f["worst_ratio_floor"].as_f64().unwrap() <= 1.0,
            "{}",
            f["group"]
        );
    }
    // The written scenario is what was scored, and the reference is the scenario's own run.
    let states = d["states"].as_array().unwrap();
    let written = json_of(
        slewcal()
            .arg("study")
            .arg(out.join("table_design.toml"))
            .args(["--quiet", "--json", "--out"])
            .arg(dir.path().join("s1")),
    );
    let reference = json_of(
        slewcal()
            .arg("study")
            .arg(&scenario)
            .args(["--quiet", "--json", "--out"])
            .arg(dir.path().join("s2")),
    );
    let close = |a: &[f64], b: &Value| {
        for (x, y) in a.iter().zip(b.as_array().unwrap()) {
            let y = y.as_f64().unwrap();
            assert!((x / y - 1.0).abs() < 1e-9, "{x} against {y}");
        }
    };
    close(&final_sigma(&written, states), &d["design_sigma"]);
    close(&final_sigma(&reference, states), &d["reference_sigma"]);
}

#[test]
fn table_design_refuses_the_slew_flags_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    for (flag, value) in [("--mission", "slewing"), ("--reorientations", "2")] {
        let out = slewcal()
            .arg("design")
            .arg(&scenario)
            .args(["--quiet", flag, value, "--out"])
            .arg(dir.path().join("o"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag) && err.contains("rate-table"), "{err}");
    }
    // --seed and --starts within table_design.seed's and table_design.random_starts' ranges.
    for (flag, value, range) in [
        ("--seed", "5000000000", "0 ≤ seed ≤ 1e8"),
        ("--seed", "100000001", "0 ≤ seed ≤ 1e8"),
        ("--starts", "65", "0 ≤ starts ≤ 64"),
    ] {
        let out = slewcal()
            .arg("design")
            .arg(&scenario)
            .args(["--quiet", flag, value, "--out"])
            .arg(dir.path().join("o"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("{flag} = {value}")) && err.contains(range),
            "{err}"
        );
    }
}

/// examples/rate_table_designed.toml, the sequence `slewcal design` found for PSINS's table
/// (`[table_design] random_starts = 6, max_sweeps = 80`, seed 1; recorded 2026-12-21): its
/// worst ratio of a final 1σ to the 19-position sequence's is 1.6867 (gyro_scale_matrix_zy)
/// under WGS-84 normal gravity (re-recorded when it became the default; 1.6873 under the
/// point mass), above the accelerometer scale diagonals' information-budget floor of 1.289.
#[test]
fn regress_designed_table_example_keeps_its_worst_ratio() {
    let dir = tempfile::tempdir().unwrap();
    let example = |name: &str| format!("{}/../../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let run = |name: &str, out: &str| {
        json_of(
            slewcal()
                .arg("study")
                .arg(example(name))
                .args(["--quiet", "--json", "--out"])
                .arg(dir.path().join(out)),
        )
    };
    let designed = run("rate_table_designed.toml", "d");
    let reference = run("rate_table_19_position.toml", "r");
    assert_eq!(designed["calibrations"][0]["duration_s"], 491.0);
    let d = designed["calibrations"][0]["final_sigma"]
        .as_object()
        .unwrap();
    let r = &reference["calibrations"][0]["final_sigma"];
    let nav = ["position", "velocity", "attitude"];
    let (worst, state) = d
        .iter()
        .filter(|(k, _)| !nav.iter().any(|n| k.starts_with(n)))
        .map(|(k, v)| (v.as_f64().unwrap() / r[k].as_f64().unwrap(), k.clone()))
        .fold((0.0, String::new()), |b, x| if x.0 > b.0 { x } else { b });
    assert!((worst - 1.68675).abs() < 1e-4, "{worst} ({state})");
    assert_eq!(state, "gyro_scale_matrix_zy");
}

/// Settings no sequence can meet (least dwells longer than the sequence) are refused as the
/// scenario keys they are, exit 2, named as keys (not as a `--table_design` flag).
#[test]
fn table_design_refuses_settings_no_sequence_meets_naming_the_keys() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_scenario(dir.path());
    let text = fs::read_to_string(&scenario).unwrap().replace(
        "[table_design]\n",
        "[table_design]\nmin_dwell_s = 100\ntotal_s = 50\n",
    );
    fs::write(&scenario, text).unwrap();
    let out = slewcal()
        .arg("design")
        .arg(&scenario)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("`table_design.min_dwell_s`")
            && stderr.contains("`table_design.total_s`")
            && stderr.contains("min_dwell_s = 100")
            && !stderr.contains("--table_design"),
        "{stderr}"
    );
}
