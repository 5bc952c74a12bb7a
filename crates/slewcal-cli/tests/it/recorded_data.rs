//! `slewcal simulate`, `estimate` and `montecarlo` on recorded-data files: a simulated record
//! is estimated back within 3σ, in both IMU forms; every kind of bad data exits 2 with a
//! message naming the file, the line and the column, and nothing panics.

use assert_cmd::Command;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

/// Simulate `calibration` into `dir` (with an optional scenario text) and return the dir.
fn simulate(dir: &Path, calibration: &str, scenario: Option<&str>, seed: u64) -> PathBuf {
    let mut cmd = slewcal();
    cmd.arg("simulate");
    if let Some(text) = scenario {
        let p = dir.join("input.toml");
        fs::write(&p, text).unwrap();
        cmd.arg(p);
    }
    let out = dir.join("sim");
    cmd.args([
        "--calibration",
        calibration,
        "--seed",
        &seed.to_string(),
        "--out",
    ])
    .arg(&out)
    .assert()
    .success();
    for f in ["imu.csv", "fixes.csv", "truth.json", "scenario.toml"] {
        assert!(out.join(f).exists(), "{f}");
    }
    out
}

fn estimate(sim: &Path, imu: &Path, fixes: &Path) -> assert_cmd::assert::Assert {
    slewcal()
        .arg("estimate")
        .arg(sim.join("scenario.toml"))
        .arg("--imu")
        .arg(imu)
        .arg("--fixes")
        .arg(fixes)
        .arg("--out")
        .arg(sim.join("est"))
        .assert()
}

fn check_recovery(sim: &Path) {
    let truth: Value =
        serde_json::from_str(&fs::read_to_string(sim.join("truth.json")).unwrap()).unwrap();
    let est: Value =
        serde_json::from_str(&fs::read_to_string(sim.join("est/estimate.json")).unwrap()).unwrap();
    let t = truth["instrument_errors"].as_array().unwrap();
    let e = est["states"].as_array().unwrap();
    assert_eq!(t.len(), 24);
    assert_eq!(e.len(), 24);
    assert_eq!(est["compensation"].as_object().unwrap().len(), 8);
    for (t, e) in t.iter().zip(e) {
        assert_eq!(t["name"], e["name"]);
        let z = (t["value"].as_f64().unwrap() - e["estimate"].as_f64().unwrap())
            / e["sigma"].as_f64().unwrap();
        assert!(z.abs() <= 3.0, "{}: {z:.2}σ", t["name"]);
        let ratio = e["sigma"].as_f64().unwrap() / e["covariance_sigma"].as_f64().unwrap();
        assert!((ratio - 1.0).abs() < 0.02, "{}: {ratio}", t["name"]);
    }
}

#[test]
fn estimate_recovers_a_simulated_record_rates_and_increments() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(dir.path(), "baseball_stitch", None, 11);
    let out = estimate(&sim, &sim.join("imu.csv"), &sim.join("fixes.csv")).success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(
        text.contains("gyro_scale_factor_x") && text.contains("prior 1σ"),
        "{text}"
    );
    check_recovery(&sim);

    let dir2 = tempfile::tempdir().unwrap();
    let sim2 = simulate(
        dir2.path(),
        "six_position",
        Some("[sensor]\nformat = \"increments\"\nrate_hz = 200.0\n"),
        12,
    );
    let head = fs::read_to_string(sim2.join("imu.csv")).unwrap();
    assert!(head.starts_with("time_s,dtheta_x_rad,"), "{}", &head[..80]);
    estimate(&sim2, &sim2.join("imu.csv"), &sim2.join("fixes.csv")).success();
    check_recovery(&sim2);
}

/// Each kind of bad data: exit 2, the file, line and column named, no panic.
#[test]
fn bad_data_exits_2_naming_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(dir.path(), "baseball_stitch", None, 5);
    let imu = fs::read_to_string(sim.join("imu.csv")).unwrap();
    let fixes = fs::read_to_string(sim.join("fixes.csv")).unwrap();
    let lines = |t: &str| t.lines().map(str::to_string).collect::<Vec<_>>();
    let join = |l: &[String]| l.join("\n") + "\n";
    let set_field = |text: &str, line: usize, col: usize, value: &str| {
        let mut l = lines(text);
        let mut f: Vec<String> = l[line - 1].split(',').map(str::to_string).collect();
        f[col - 1] = value.to_string();
        l[line - 1] = f.join(",");
        join(&l)
    };
    let imu_lines = lines(&imu);
    // (what, imu text, fixes text, bad file is the IMU's, expected fragments)
    let mut cases: Vec<(&str, String, String, bool, Vec<&str>)> = Vec::new();
    {
        // Missing column: the accelerometer's z dropped from header and rows.
        let l: Vec<String> = imu_lines
            .iter()
            .map(|r| r.rsplit_once(',').unwrap().0.to_string())
            .collect();
        cases.push((
            "missing column",
            join(&l),
            fixes.clone(),
            true,
            vec!["line 1", "column 7", "missing column `accel_z_m_s2`"],
        ));
    }
    {
        // A row with a value missing.
        let mut l = imu_lines.clone();
        l[8] = l[8].rsplit_once(',').unwrap().0.to_string();
        cases.push((
            "missing value",
            join(&l),
            fixes.clone(),
            true,
            vec!["line 9", "column 7", "missing value"],
        ));
    }
    cases.push((
        "non-numeric",
        set_field(&imu, 5, 3, "abc"),
        fixes.clone(),
        true,
        vec![
            "line 5",
            "column 3",
            "gyro_y_rad_s",
            "`abc` is not a number",
        ],
    ));
    cases.push((
        "NaN",
        set_field(&imu, 7, 6, "NaN"),
        fixes.clone(),
        true,
        vec!["line 7", "column 6", "accel_y_m_s2", "not a finite number"],
    ));
    cases.push((
        "time going backwards",
        set_field(&imu, 10, 1, "0.05"),
        fixes.clone(),
        true,
        vec!["line 10", "column 1", "does not increase"],
    ));
    {
        // A gap: ten samples lost after line 100.
        let mut l = imu_lines.clone();
        l.drain(100..110);
        cases.push((
            "gap",
            join(&l),
            fixes.clone(),
            true,
            vec!["line 101", "column 1", "gap of"],
        ));
    }
    {
        // A fix after the end of the IMU record (the last line).
        let mut l = lines(&fixes);
        let n = l.len();
        l.push("31.5,1529724.9,-4465390.7,4275239.8".into());
        cases.push((
            "fix outside the IMU span",
            imu.clone(),
            join(&l),
            false,
            vec![
                Box::leak(format!("line {}", n + 1).into_boxed_str()),
                "column 1",
                "outside the IMU's time span",
            ],
        ));
    }
    {
        // A fix at the first IMU time (to within 1e-9 s): no interval of data precedes it.
        let mut l = lines(&fixes);
        l.insert(1, "1e-10,1529724.9,-4465390.7,4275239.8".into());
        cases.push((
            "fix at the IMU's start",
            imu.clone(),
            join(&l),
            false,
            vec!["line 2", "column 1", "outside the IMU's time span"],
        ));
    }
    cases.push((
        "non-numeric fix",
        imu.clone(),
        set_field(&fixes, 3, 4, "4275239.8m"),
        false,
        vec!["line 3", "column 4", "z_m", "not a number"],
    ));
    cases.push((
        "NaN fix",
        imu.clone(),
        set_field(&fixes, 2, 2, "nan"),
        false,
        vec!["line 2", "column 2", "not a finite number"],
    ));
    for (what, imu_text, fixes_text, imu_is_bad, expected) in cases {
        let case = dir.path().join(what.replace(' ', "_"));
        fs::create_dir_all(&case).unwrap();
        let (imu_p, fixes_p) = (case.join("imu.csv"), case.join("fixes.csv"));
        fs::write(&imu_p, imu_text).unwrap();
        fs::write(&fixes_p, fixes_text).unwrap();
        let out = estimate(&sim, &imu_p, &fixes_p).code(2);
        let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
        let bad = if imu_is_bad { &imu_p } else { &fixes_p };
        assert!(
            err.contains(&bad.display().to_string()),
            "{what}: the file is not named: {err}"
        );
        for e in expected {
            assert!(err.contains(e), "{what}: `{e}` missing from: {err}");
        }
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
    // A file that does not exist.
    let out = estimate(&sim, &dir.path().join("nope.csv"), &sim.join("fixes.csv")).code(2);
    let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(err.contains("nope.csv"), "{err}");
}

/// A designed slew's Monte Carlo is written per mission, like its sigma file.
#[test]
fn montecarlo_of_a_designed_slew_names_its_mission() {
    let dir = tempfile::tempdir().unwrap();
    for mission in ["slewing", "stabilized"] {
        slewcal()
            .args([
                "--quiet",
                "montecarlo",
                "--calibration",
                "optimal_slew",
                "--mission",
                mission,
                "--runs",
                "2",
                "--seed",
                "3",
                "--out",
            ])
            .arg(dir.path())
            .assert()
            .success();
    }
    for mission in ["slewing", "stabilized"] {
        let v: Value = serde_json::from_str(
            &fs::read_to_string(
                dir.path()
                    .join(format!("montecarlo_optimal_slew_{mission}.json")),
            )
            .unwrap(),
        )
        .unwrap();
        assert_eq!(v["mission"], mission);
        assert_eq!(v["runs"], 2);
    }
    assert!(!dir.path().join("montecarlo_optimal_slew.json").exists());
}

/// `montecarlo` writes its JSON with the documented keys.
#[test]
fn montecarlo_writes_its_json() {
    let dir = tempfile::tempdir().unwrap();
    slewcal()
        .args([
            "montecarlo",
            "--calibration",
            "baseball_stitch",
            "--runs",
            "3",
            "--seed",
            "7",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .success();
    let v: Value = serde_json::from_str(
        &fs::read_to_string(dir.path().join("montecarlo_baseball_stitch.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(v["runs"], 3);
    assert_eq!(v["seed"], 7);
    assert!(v["nees"]["instrument_mean"].as_f64().unwrap() > 0.0);
    assert_eq!(v["nees"]["interval_99"].as_array().unwrap().len(), 2);
    let s = &v["states"][0];
    assert!(s["predicted_sigma"].as_f64().unwrap() > 0.0 && s["sample_rms"].as_f64().is_some());
    assert_eq!(v["missions"].as_array().unwrap().len(), 4);
    slewcal()
        .args([
            "montecarlo",
            "--calibration",
            "spin",
            "--runs",
            "2",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .code(2);
    // No runs: the library refuses (no NaN report), naming the flag.
    slewcal()
        .args([
            "montecarlo",
            "--calibration",
            "baseball_stitch",
            "--runs",
            "0",
            "--out",
        ])
        .arg(dir.path())
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--runs"));
}

/// The rate-table example as increments, simulated with PSINS's injected errors into
/// `dir/sim` with `seed`; returns that directory.
fn simulate_rate_table(dir: &Path, seed: u64) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let sim = dir.join("sim");
    let text = fs::read_to_string(root.join("examples/rate_table_19_position.toml"))
        .unwrap()
        .replace(
            "rate_hz = 100.0",
            "rate_hz = 100.0\nformat = \"increments\"",
        );
    let scenario = dir.join("rt.toml");
    fs::write(&scenario, text).unwrap();
    let run = slewcal()
        .args(["--quiet", "simulate"])
        .arg(&scenario)
        .args([
            "--calibration",
            "table_sequence",
            "--seed",
            &seed.to_string(),
        ])
        .arg("--errors")
        .arg(root.join("examples/psins_19_position_errors.toml"))
        .arg("--out")
        .arg(&sim)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    sim
}

/// `slewcal estimate` of a simulated rate-table record `sim` with the IMU file `imu` into
/// `out`, with the static intervals or the detector; checks that every estimated state lies
/// within 3σ of `truth.json` and returns `estimate.json`.
fn estimate_recovers(sim: &Path, imu: &Path, out: &Path, with_static: bool) -> Value {
    let mut cmd = slewcal();
    cmd.args(["--quiet", "estimate"])
        .arg(sim.join("scenario.toml"))
        .arg("--imu")
        .arg(imu)
        .arg("--out")
        .arg(out);
    if with_static {
        cmd.arg("--static").arg(sim.join("static.csv"));
    }
    let run = cmd.output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let read =
        |p: PathBuf| -> Value { serde_json::from_str(&fs::read_to_string(p).unwrap()).unwrap() };
    let est = read(out.join("estimate.json"));
    let truth = read(sim.join("truth.json"));
    for (s, t) in est["states"]
        .as_array()
        .unwrap()
        .iter()
        .zip(truth["instrument_errors"].as_array().unwrap())
    {
        assert_eq!(s["name"], t["name"]);
        let r = (s["estimate"].as_f64().unwrap() - t["value"].as_f64().unwrap())
            / s["sigma"].as_f64().unwrap();
        assert!(r.abs() < 3.0, "{} off by {r:.2}σ", s["name"]);
    }
    est
}

/// The rate table from the command line (issue 12): `simulate --errors` with PSINS's injected
/// errors writes imu.csv and static.csv (no fixes.csv); `estimate` reads the increments with
/// the static intervals, or finds them with its detector, and recovers every injected value
/// within 3σ; `--static` on a centrifuge is refused (exit 2).
#[test]
fn rate_table_simulate_and_estimate_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate_rate_table(dir.path(), 4);
    assert!(sim.join("static.csv").exists() && !sim.join("fixes.csv").exists());
    let truth: Value =
        serde_json::from_str(&fs::read_to_string(sim.join("truth.json")).unwrap()).unwrap();
    // PSINS's eb = 0.1 °/h is what its calibration removes: b_g = −eb in slewcal's terms.
    let gyro_bias_x = truth["instrument_errors"][0]["value"].as_f64().unwrap();
    assert!((gyro_bias_x + 0.1f64.to_radians() / 3600.0).abs() < 1e-15);
    for (label, with_static) in [("static", true), ("detector", false)] {
        let est = estimate_recovers(
            &sim,
            &sim.join("imu.csv"),
            &dir.path().join(label),
            with_static,
        );
        assert_eq!(
            est["static_source"].as_str().unwrap() == "detector",
            !with_static
        );
        assert!(
            est["zupts"].as_u64().unwrap() > 3800,
            "{label}: {}",
            est["zupts"]
        );
    }
    // A centrifuge has no zero-velocity updates.
    let cdir = tempfile::tempdir().unwrap();
    let centrifuge = simulate(cdir.path(), "six_position", None, 1);
    let run = slewcal()
        .args(["--quiet", "estimate", "--imu"])
        .arg(centrifuge.join("imu.csv"))
        .arg("--fixes")
        .arg(centrifuge.join("fixes.csv"))
        .arg("--static")
        .arg(sim.join("static.csv"))
        .arg("--out")
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("--static"));
}

/// A file slewcal did not write: 100 Hz increments in the documented header, the time at the
/// end of each increment interval and the first row at the end of the first interval (no
/// t = 0 row), numbers in another notation; `estimate` with the static intervals recovers
/// PSINS's injected errors within 3σ as from slewcal's own file.
#[test]
fn estimate_reads_a_foreign_increments_file() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate_rate_table(dir.path(), 8);
    // Rewrite the record as another tool would: no t = 0 row, 13 significant digits.
    let ours = fs::read_to_string(sim.join("imu.csv")).unwrap();
    let mut lines = ours.lines();
    let header = lines.next().unwrap();
    assert_eq!(
        header,
        "time_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_m_s,dv_y_m_s,dv_z_m_s"
    );
    let mut foreign = String::from(header);
    foreign.push('\n');
    for line in lines.skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let row: Vec<String> = v.iter().map(|x| format!("{x:.12e}")).collect();
        foreign.push_str(&row.join(","));
        foreign.push('\n');
    }
    let imu = dir.path().join("foreign.csv");
    fs::write(&imu, foreign).unwrap();
    estimate_recovers(&sim, &imu, &dir.path().join("est"), true);
}

/// An injected-errors file that names no state of the model, or gives a non-number, exits 2
/// naming the key.
#[test]
fn bad_injected_errors_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (text, key) in [
        ("gyro_bias_q = 1.0\n", "gyro_bias_q"),
        ("position_x = 1.0\n", "position_x"),
        ("gyro_bias_x = \"big\"\n", "gyro_bias_x"),
        ("gyro_bias_x = \n", "TOML"),
    ] {
        let errors = dir.path().join("errors.toml");
        fs::write(&errors, text).unwrap();
        let run = slewcal()
            .args([
                "--quiet",
                "simulate",
                "--calibration",
                "six_position",
                "--errors",
            ])
            .arg(&errors)
            .arg("--out")
            .arg(dir.path().join("sim"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{text}: {stderr}");
        assert!(stderr.contains(key), "{text}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}
