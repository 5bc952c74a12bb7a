//! `estimate` and `montecarlo` say when the data do not fit the model: the results are written
//! and flagged (`"consistent": false`), a warning on stderr names the failed test and the
//! likely causes, and the exit code is 3. Data that fit exit 0.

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

/// Simulate `calibration` of `scenario` (seed 1, with noise) into `dir/name`.
fn simulate(dir: &Path, name: &str, scenario: &Path, calibration: &str) -> PathBuf {
    let out = dir.join(name);
    slewcal()
        .arg("simulate")
        .arg(scenario)
        .args(["--calibration", calibration, "--out"])
        .arg(&out)
        .assert()
        .success();
    out
}

/// `estimate` of the data in `sim` under `scenario`; returns the exit code, the estimate.json
/// it wrote and stderr.
fn estimate(sim: &Path, scenario: &Path, extra: &[&str]) -> (i32, Value, String) {
    let out = sim.join("est");
    let o = slewcal()
        .arg("estimate")
        .arg(scenario)
        .arg("--imu")
        .arg(sim.join("imu.csv"))
        .arg("--fixes")
        .arg(sim.join("fixes.csv"))
        .args(extra)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let json = serde_json::from_str(&fs::read_to_string(out.join("estimate.json")).unwrap())
        .expect("estimate.json is written whatever the verdict");
    (
        o.status.code().unwrap(),
        json,
        String::from_utf8(o.stderr).unwrap(),
    )
}

/// Every time column of a CSV shifted by `dt` seconds.
fn shifted(src: &Path, dst: &Path, dt: f64) {
    let text = fs::read_to_string(src).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let (t, rest) = l.split_once(',').unwrap();
        out.push_str(&format!("{:?},{rest}\n", t.parse::<f64>().unwrap() + dt));
    }
    fs::write(dst, out).unwrap();
}

#[test]
fn estimate_on_matching_data_is_consistent() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "dwell.toml", "");
    let sim = simulate(dir.path(), "dwell", &sc, "six_position");
    let (code, json, _) = estimate(&sim, &sim.join("scenario.toml"), &[]);
    assert_eq!(code, 0);
    assert_eq!(json["consistent"], true);
    let c = &json["consistency"];
    assert_eq!(c["nis"]["pass"], true);
    assert_eq!(c["residual"]["pass"], true);
    assert_eq!(c["prior"]["pass"], true);
}

/// Baseball-stitch data estimated as the default scenario's six-position dwell (the issue:
/// residuals 17 m, NIS 4.9e8, exit 0).
#[test]
fn estimate_of_another_calibrations_data_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", "");
    let sim = simulate(dir.path(), "stitch", &sc, "baseball_stitch");
    let (code, json, err) = estimate(&sim, &sc, &["--calibration", "six_position"]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(json["consistent"], false);
    for test in ["nis", "residual", "prior"] {
        assert_eq!(json["consistency"][test]["pass"], false, "{test}");
    }
    assert!(
        err.starts_with("warning: the estimate does not fit the model"),
        "{err}"
    );
    assert!(
        err.contains("failed: NIS") && err.contains("failed: residual"),
        "{err}"
    );
    assert!(err.contains("the wrong calibration"), "{err}");
}

/// IMU and fix times shifted by +100 s: exit 3 naming the time offset; `--time-offset-s 100`
/// lines them up again.
#[test]
fn estimate_with_shifted_times_exits_3_and_the_offset_mends_it() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", "");
    let sim = simulate(dir.path(), "dwell", &sc, "six_position");
    let late = dir.path().join("late");
    fs::create_dir(&late).unwrap();
    for f in ["imu.csv", "fixes.csv"] {
        shifted(&sim.join(f), &late.join(f), 100.0);
    }
    let (code, json, err) = estimate(&late, &sim.join("scenario.toml"), &[]);
    assert_eq!(code, 3);
    assert_eq!(json["consistent"], false);
    assert!(
        err.contains("a time offset: the IMU record starts at t = 100 s"),
        "{err}"
    );
    let (code, json, err) = estimate(
        &late,
        &sim.join("scenario.toml"),
        &["--time-offset-s", "100"],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(json["consistent"], true);
    assert_eq!(json["time_offset_s"], 100.0);
}

/// A 5 m arm scenario on 10 m data (the issue: NIS 232, exit 0).
#[test]
fn estimate_with_the_wrong_fixture_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(dir.path(), "s.toml", "");
    let sim = simulate(dir.path(), "dwell", &sc, "six_position");
    let arm5 = write(
        dir.path(),
        "arm5.toml",
        "[centrifuge]\narm_length_m = 5.0\n",
    );
    let (code, json, err) = estimate(&sim, &arm5, &["--calibration", "six_position"]);
    assert_eq!(code, 3, "{err}");
    assert_eq!(json["consistency"]["nis"]["pass"], false);
    assert!(err.contains("the wrong scenario"), "{err}");
}

/// Noise-free data: the NIS is far below its interval, which is reported but passes (the
/// result is conservative, not wrong).
#[test]
fn estimate_of_noise_free_data_passes_with_the_nis_below() {
    let dir = tempfile::tempdir().unwrap();
    let sc = write(
        dir.path(),
        "flown.toml",
        "[six_position]\nswitches = \"flown\"\n",
    );
    let out = dir.path().join("z");
    slewcal()
        .arg("simulate")
        .arg(&sc)
        .args([
            "--calibration",
            "six_position",
            "--zero-errors",
            "--no-noise",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    let (code, json, err) = estimate(&out, &out.join("scenario.toml"), &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json["consistency"]["nis"]["below"], true);
    assert!(json["residual_rms_m"].as_f64().unwrap() < 1e-6);
}

/// `montecarlo` of `calibration` (50 runs, seed 1, no missions) of a scenario `text`: the exit
/// code, the report it wrote and stderr.
fn montecarlo(dir: &Path, name: &str, text: &str, calibration: &str) -> (i32, Value, String) {
    montecarlo_passes(dir, name, text, calibration, 1)
}

/// [`montecarlo`] with `passes` passes of each run's estimate.
fn montecarlo_passes(
    dir: &Path,
    name: &str,
    text: &str,
    calibration: &str,
    passes: usize,
) -> (i32, Value, String) {
    let sc = write(
        dir,
        name,
        &format!("[study]\ncalibrations = [\"{calibration}\"]\nmissions = []\n{text}"),
    );
    let out = dir.join(name.replace(".toml", ""));
    let o = slewcal()
        .arg("montecarlo")
        .arg(&sc)
        .args(["--calibration", calibration, "--runs", "50", "--seed", "1"])
        .args(["--passes", &passes.to_string()])
        .args(["--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let report: Value = serde_json::from_str(
        &fs::read_to_string(out.join(format!("montecarlo_{calibration}.json"))).unwrap(),
    )
    .unwrap();
    (
        o.status.code().unwrap(),
        report,
        String::from_utf8(o.stderr).unwrap(),
    )
}

/// Gyro priors ten times the thesis's (MODEL.md "Priors").
const GYRO_PRIORS_10X: &str = "[prior]\ngyro_misalignment_rad = 0.005\ngyro_scale_factor = 0.002\n\
     gyro_bias_rad_s = 0.0000048\ngyro_nonorthogonality_rad = 0.005\n";

/// The case above with passes (issue 12: each pass's estimate fed back into the compensation,
/// the linearization about it): its NEES comes inside the interval, and 1σ and sample RMS agree
/// state by state. Measured: mean NEES 29.7 after one pass (outside [21.6, 26.6]), 24.8 after
/// two and after three; 400 runs of seed 3, three passes: 23.98 in [23.12, 24.90].
#[test]
fn montecarlo_of_large_gyro_errors_is_consistent_with_passes() {
    let dir = tempfile::tempdir().unwrap();
    let (code, report, err) = montecarlo_passes(
        dir.path(),
        "g10.toml",
        GYRO_PRIORS_10X,
        "baseball_stitch",
        3,
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(report["nees"]["consistent"], true);
    for s in report["states"].as_array().unwrap() {
        // 50 runs: the RMS of a consistent state is within ±30 % of its 1σ (about 3 of its
        // standard errors, 1/√100).
        let ratio = s["ratio"].as_f64().unwrap();
        assert!((0.7..1.3).contains(&ratio), "{}: RMS/1σ {ratio}", s["name"]);
    }
}

/// The Monte Carlo of a case whose NEES is outside its interval (gyro priors ten times the
/// thesis's: one pass of the linearized filter is not enough) exits 3 and flags its report;
/// the thesis's priors exit 0, and so does the flown dwell, whose mean NEES was 16 233 040
/// while readings were interpolated across a turn's rate step.
#[test]
fn montecarlo_outside_its_nees_interval_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let (code, report, err) =
        montecarlo(dir.path(), "g10.toml", GYRO_PRIORS_10X, "baseball_stitch");
    assert_eq!(code, 3, "{err}");
    assert_eq!(report["nees"]["consistent"], false);
    assert!(err.contains("failed: NEES"), "{err}");
    let (code, report, err) = montecarlo(dir.path(), "thesis.toml", "", "baseball_stitch");
    assert_eq!(code, 0, "{err}");
    assert_eq!(report["nees"]["consistent"], true);
    let (code, report, err) = montecarlo(
        dir.path(),
        "flown.toml",
        "[six_position]\nswitches = \"flown\"\n",
        "six_position",
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(report["nees"]["consistent"], true);
}
