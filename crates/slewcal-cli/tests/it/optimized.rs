//! The calibration `optimized_slew` from the command line (issue 13): the study designs it
//! for each mission, writes `slew_optimized_slew_<mission>.csv`, reports the design and the
//! floor in summary.json; `replay` of that file reproduces its covariance; and the Monte Carlo
//! of the designed slew (nonlinear truth, the estimator) agrees with its covariance.

use assert_cmd::Command;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

/// A small design (one random start, 40 iterations) so that the test stays quick.
const SMALL: &str = "[optimized_slew]\nrandom_starts = 1\nmax_iters = 40\n";

/// `slewcal study SCENARIO --out OUT` (which must succeed) and the summary.json it writes.
fn study_summary(scenario: &Path, out: &Path) -> Value {
    slewcal()
        .arg("study")
        .arg(scenario)
        .args(["--quiet", "--out"])
        .arg(out)
        .assert()
        .success();
    serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn index_of(summary: &Value, mission: &str, calibration: &str) -> f64 {
    summary["missions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == mission && m["covector"] == "fixed_time")
        .unwrap()["results"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["calibration"] == calibration)
        .unwrap()["index_m2"]
        .as_f64()
        .unwrap()
}

/// The slewing mission's fixed-time index of `replay` of the slew file `slew` (and the
/// reorientation file `reorient`), run by `study` in `dir`.
fn replayed_index(dir: &Path, slew: &Path, reorient: Option<&Path>) -> f64 {
    let reorient_key = reorient.map_or(String::new(), |r| {
        format!("reorient_file = {:?}\n", r.to_str().unwrap())
    });
    let replay = write(
        dir,
        "replay.toml",
        &format!(
            "[study]\ncalibrations = [\"replay\"]\nmissions = [\"slewing\"]\ncovectors = \
             [\"fixed_time\"]\n[replay]\nfile = {:?}\n{reorient_key}",
            slew.to_str().unwrap()
        ),
    );
    let rsum = study_summary(&replay, &dir.join("replay"));
    index_of(&rsum, "slewing", "replay")
}

#[test]
fn optimized_slew_study_replay_and_montecarlo() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(
        dir.path(),
        "os.toml",
        &format!(
            "[study]\ncalibrations = [\"baseball_stitch\", \"optimized_slew\"]\nmissions = \
             [\"slewing\"]\ncovectors = [\"fixed_time\"]\n{SMALL}"
        ),
    );
    let out = dir.path().join("out");
    let summary = study_summary(&sc, &out);
    let design = summary["calibrations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "optimized_slew")
        .unwrap();
    assert_eq!(design["mission"], "slewing");
    let report = &design["design"];
    assert_eq!(report["reorientations"], 0);
    assert_eq!(report["starts"], 4);
    assert!(report["evaluations"].as_u64().unwrap() > 3);
    let floor = report["floor_index_m2"][0].as_f64().unwrap();
    let optimized = index_of(&summary, "slewing", "optimized_slew");
    let stitch = index_of(&summary, "slewing", "baseball_stitch");
    assert!((report["index_m2"][0].as_f64().unwrap() - optimized).abs() < 1e-9 * optimized);
    // Better than the stitch it may start from, and above the floor of its class.
    assert!(optimized < stitch, "{optimized} vs the stitch's {stitch}");
    assert!(optimized >= floor, "{optimized} below the floor {floor}");

    // The slew file replayed: the same index.
    let slew = out.join("slew_optimized_slew_slewing.csv");
    assert!(slew.exists());
    let replayed = replayed_index(dir.path(), &slew, None);
    assert!(
        (replayed - optimized).abs() < 1e-6 * optimized,
        "replayed {replayed} vs designed {optimized}"
    );

    // The Monte Carlo of the designed slew: NEES inside its interval (exit 0).
    let mc = dir.path().join("mc");
    let o = slewcal()
        .arg("montecarlo")
        .arg(&sc)
        .args(["--calibration", "optimized_slew", "--mission", "slewing"])
        .args(["--runs", "30", "--seed", "3", "--quiet", "--out"])
        .arg(&mc)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let report: Value = serde_json::from_str(
        &fs::read_to_string(mc.join("montecarlo_optimized_slew_slewing.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["nees"]["consistent"], true);
    println!(
        "optimized slew: index {optimized:.1} m² (stitch {stitch:.1}, floor {floor:.1}), \
         replayed {replayed:.1}, Monte Carlo mean NEES {:.2} in {:?}",
        report["nees"]["instrument_mean"], report["nees"]["interval_99"]
    );
}

/// `slewcal design`: the table (the design, its floor, the thesis maneuvers), the slew file,
/// the JSON; a joint design lists both missions; bad flags exit 2 naming the flag.
#[test]
#[ignore = "slow (about 20 s on 2 cores): CI runs it, `cargo test --workspace --tests -- --ignored`"]
fn design_command() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("d");
    let o = slewcal()
        .arg("design")
        .arg(&sc)
        .args([
            "--mission",
            "stabilized",
            "--starts",
            "0",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["mission"], "stabilized");
    let index = j["index_m2"]["stabilized"].as_f64().unwrap();
    let floor = j["design"]["floor_index_m2"][0].as_f64().unwrap();
    assert!(index >= floor);
    let compared: Vec<&str> = j["compared"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["calibration"].as_str().unwrap())
        .collect();
    assert_eq!(
        compared,
        [
            "six_position",
            "baseball_stitch",
            "optimal_slew",
            "improved_optimal_slew"
        ]
    );
    // Better than the greedy slew it starts from.
    let greedy = j["compared"][2]["index_m2"]["stabilized"].as_f64().unwrap();
    assert!(index < greedy, "{index} vs the greedy's {greedy}");
    assert!(out.join("slew_optimized_slew_stabilized.csv").exists());

    let o = slewcal()
        .arg("design")
        .arg(&sc)
        .args(["--joint", "--starts", "0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("optimized_slew/joint") && text.contains("stabilized index m²"));
    assert!(out.join("slew_optimized_slew_joint.csv").exists());

    for (args, flag) in [
        (vec!["--reorientations", "13"], "--reorientations"),
        (vec!["--mission", "lunar"], "--mission"),
        (vec!["--seed", "1000000000"], "--seed"),
    ] {
        let o = slewcal()
            .arg("design")
            .arg(&sc)
            .args(&args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

/// An optimized slew with one ideal reorientation: `design --reorientations 1` beats the
/// improved slew (the thesis's one-reorientation maneuver), writes its reorient_ file, which
/// `replay.reorient_file` replays (with the slew file) to the same index; the Monte Carlo of
/// the reorienting design (the estimator applies the known jump) agrees with its covariance.
#[test]
#[ignore = "slow (about 90 s on 2 cores): CI runs it, `cargo test --workspace --tests -- --ignored`"]
fn optimized_slew_with_one_reorientation() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(
        dir.path(),
        "r1.toml",
        &format!(
            "[study]\ncalibrations = [\"optimized_slew\"]\nmissions = [\"slewing\"]\n\
             covectors = [\"fixed_time\"]\n{SMALL}reorientations = 1\n"
        ),
    );
    let out = dir.path().join("d");
    let o = slewcal()
        .arg("design")
        .arg(&sc)
        .args(["--reorientations", "1", "--starts", "0", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["design"]["reorientations"], 1);
    let index = j["index_m2"]["slewing"].as_f64().unwrap();
    let improved = j["compared"][3]["index_m2"]["slewing"].as_f64().unwrap();
    assert_eq!(j["compared"][3]["calibration"], "improved_optimal_slew");
    assert!(
        index < 0.5 * improved,
        "{index} vs the improved slew's {improved}"
    );
    let reorient = out.join("reorient_optimized_slew_slewing.csv");
    assert!(reorient.exists());

    let slew = out.join("slew_optimized_slew_slewing.csv");
    let replayed = replayed_index(dir.path(), &slew, Some(&reorient));
    assert!(
        (replayed - index).abs() < 1e-6 * index,
        "replayed {replayed} vs designed {index}"
    );

    let mc = dir.path().join("mc");
    let o = slewcal()
        .arg("montecarlo")
        .arg(&sc)
        .args([
            "--calibration",
            "optimized_slew",
            "--runs",
            "30",
            "--seed",
            "5",
        ])
        .args(["--quiet", "--out"])
        .arg(&mc)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let report: Value = serde_json::from_str(
        &fs::read_to_string(mc.join("montecarlo_optimized_slew_slewing.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["nees"]["consistent"], true);
    // The predicted miss is the design's, not that of its rates without the jump.
    let m = &report["missions"][0];
    let predicted = m["predicted_sigma_downrange_m"].as_f64().unwrap().powi(2)
        + m["predicted_sigma_crossrange_m"].as_f64().unwrap().powi(2);
    assert!(predicted < 0.5 * improved, "{predicted}");
    println!(
        "one reorientation: index {index:.2} m² (improved slew {improved:.1}), replayed \
         {replayed:.2}, Monte Carlo NEES {:.2}",
        report["nees"]["instrument_mean"].as_f64().unwrap()
    );
}

/// `optimized_slew.design_for = "joint"` in a study: one run for both missions, its mission
/// `joint`, written as `slew_optimized_slew_joint.csv`, listed in every mission's results, and
/// started also from each mission's own optimized slew; with weights 1 and 4 the stabilized
/// mission's index is no worse than with weights 1 and 1.
#[test]
fn joint_design_in_a_study_is_one_run_for_every_mission() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &str| -> Value {
        let sc = write(
            dir.path(),
            &format!("{name}.toml"),
            &format!(
                "[study]\ncalibrations = [\"optimized_slew\"]\nmissions = [\"slewing\", \
                 \"stabilized\"]\ncovectors = [\"fixed_time\"]\n[calibration]\nduration_s = \
                 10.0\n[improved_optimal_slew]\nreorient_at_s = 5.0\n[optimized_slew]\n\
                 random_starts = 0\nmax_iters = 25\n{extra}"
            ),
        );
        study_summary(&sc, &dir.path().join(name))
    };
    let each = run("each", "");
    assert_eq!(each["calibrations"].as_array().unwrap().len(), 2);
    let joint = run("joint", "design_for = \"joint\"\n");
    let weighted = run(
        "weighted",
        "design_for = \"joint\"\nmission_weights = [1.0, 4.0]\n",
    );
    let runs = joint["calibrations"].as_array().unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["mission"], "joint");
    let report = &runs[0]["design"];
    assert_eq!(
        report["missions"],
        serde_json::json!(["slewing", "stabilized"])
    );
    // The greedy slew, the two single designs, the stitch and the six-position dwell.
    assert_eq!(report["starts"], 5);
    assert!(dir
        .path()
        .join("joint/slew_optimized_slew_joint.csv")
        .exists());
    let index = |s: &Value, m: &str| index_of(s, m, "optimized_slew");
    for m in ["slewing", "stabilized"] {
        assert!(index(&joint, m) > 0.0);
    }
    assert!(index(&weighted, "stabilized") <= index(&joint, "stabilized") * (1.0 + 1e-9));
    println!(
        "joint (10 s): slewing {:.1} / stabilized {:.1} m², weighted 1:4 {:.1} / {:.1}, own \
         designs {:.1} / {:.1}",
        index(&joint, "slewing"),
        index(&joint, "stabilized"),
        index(&weighted, "slewing"),
        index(&weighted, "stabilized"),
        index(&each, "slewing"),
        index(&each, "stabilized")
    );
}
