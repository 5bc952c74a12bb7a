//! `slewcal estimate` on a hand-held record (issue 25), `--method batch` and the filter: the
//! example scenario simulated by the truth simulator, fitted, and judged against the injected
//! errors of `truth.json`; imu_tk's `.calib` files read back with the library's reader; and the
//! records and arguments it refuses (exit 2, with the reason).

use assert_cmd::Command;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

/// A JSON file the CLI wrote.
fn read_json(path: &Path) -> Value {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/handheld.toml")
}

fn simulate(scenario: &Path, dir: &Path, seed: u64) -> PathBuf {
    let sim = dir.join("sim");
    let out = slewcal()
        .arg("simulate")
        .arg(scenario)
        .args([
            "--calibration",
            "handheld_sequence",
            "--seed",
            &seed.to_string(),
            "--out",
        ])
        .arg(&sim)
        .output()
        .unwrap();
    assert_success(&out);
    sim
}

/// `slewcal estimate SCENARIO --imu IMU [EXTRA…] --out OUT` (the filter, the default method).
fn estimate(scenario: &Path, imu: &Path, extra: &[&str], out: &Path) -> Output {
    slewcal()
        .arg("estimate")
        .arg(scenario)
        .arg("--imu")
        .arg(imu)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// [`estimate`] with `--method batch`.
fn estimate_batch(scenario: &Path, imu: &Path, extra: &[&str], out: &Path) -> Output {
    estimate(
        scenario,
        imu,
        &[extra, &["--method", "batch"]].concat(),
        out,
    )
}

/// The command exited 0 (else its stderr is the failure's message).
fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_hand_held_record_is_fitted_within_3_sigma_and_written_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(&example(), dir.path(), 1);
    let est = dir.path().join("est");
    let out = estimate_batch(&example(), &sim.join("imu.csv"), &[], &est);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("statics: 36 found"), "{stdout}");
    let report: Value = read_json(&est.join("estimate.json"));
    assert_eq!(report["method"], "batch");
    assert_eq!(report["statics"].as_array().unwrap().len(), 36);
    assert_eq!(report["consistent"], true);
    let truth: Value = read_json(&sim.join("truth.json"));
    let injected = truth["instrument_errors"].as_array().unwrap();
    let states = report["states"].as_array().unwrap();
    assert_eq!(states.len(), 21);
    for s in states {
        let name = s["name"].as_str().unwrap();
        let t = injected
            .iter()
            .find(|e| e["name"] == name)
            .unwrap_or_else(|| panic!("{name} not in truth.json"))["value"]
            .as_f64()
            .unwrap();
        let z = (s["estimate"].as_f64().unwrap() - t) / s["sigma"].as_f64().unwrap();
        assert!(z.abs() < 3.0, "{name}: {z:.2}σ from the truth");
    }
    // calibration.json carries the fit; imu_tk's files read back as imu_tk's load reads them.
    let cal: Value = read_json(&est.join("calibration.json"));
    assert_eq!(cal["calibration"], "handheld_batch");
    for name in ["imu_tk_acc.calib", "imu_tk_gyro.calib"] {
        let t =
            slewcal::handheld::imu_tk::parse_calib(&fs::read_to_string(est.join(name)).unwrap())
                .unwrap();
        for i in 0..3 {
            assert_eq!(t.misalignment[(i, i)], 1.0, "{name}");
        }
    }
    let acc = slewcal::handheld::imu_tk::parse_calib(
        &fs::read_to_string(est.join("imu_tk_acc.calib")).unwrap(),
    )
    .unwrap();
    assert_eq!(acc.misalignment[(1, 0)], 0.0);
    assert!(est.join("imu.yaml").exists());
}

#[test]
fn records_and_arguments_the_batch_fit_cannot_take_exit_2_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let text = fs::read_to_string(example()).unwrap();
    // Eight orientations: fewer than the nine statics the fit needs.
    let few = dir.path().join("few.toml");
    fs::write(&few, format!("{text}\n[handheld]\norientations = 8\n")).unwrap();
    let sim = simulate(&few, dir.path(), 2);
    let run = |scenario: &Path, extra: &[&str]| {
        let out = estimate_batch(
            scenario,
            &sim.join("imu.csv"),
            extra,
            &dir.path().join("est"),
        );
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run(&few, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("8 static intervals found") && err.contains("at least 9 statics"),
        "{err}"
    );
    // The batch fit is for hand-held scenarios.
    let centrifuge = dir.path().join("centrifuge.toml");
    fs::write(&centrifuge, "[study]\ncalibrations = [\"six_position\"]\n").unwrap();
    let (code, err) = run(&centrifuge, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--method") && err.contains("fixture.kind = \"handheld\""),
        "{err}"
    );
    // It takes no references.
    let (code, err) = run(&few, &["--static", "x.csv"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--static"), "{err}");
}

/// An IMU with an accelerometer K2 of 1e-3 s²/m (0.1 m/s² at 1 g), which the hand-held
/// model lacks: the residuals are far above the record's noise, so the
/// fit is written and flagged, exit 3.
#[test]
fn a_fit_the_record_s_noise_does_not_explain_is_written_and_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let text = fs::read_to_string(example()).unwrap().replace(
        "terms = [\"gyro_bias\", \"accel_bias\", \"gyro_scale_matrix\", \"accel_scale_matrix\"]",
        "terms = [\"gyro_bias\", \"accel_bias\", \"gyro_scale_matrix\", \"accel_scale_matrix\", \"accel_quadratic\"]",
    );
    let k2 = dir.path().join("k2.toml");
    fs::write(
        &k2,
        text.replace("[prior]\n", "[prior]\naccel_quadratic_s2_m = 1e-3\n"),
    )
    .unwrap();
    let sim = simulate(&k2, dir.path(), 3);
    let est = dir.path().join("est");
    let out = estimate_batch(&k2, &sim.join("imu.csv"), &[], &est);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    // K2 at 1 g looks much like scale factors to the magnitude cost; the directions it bends
    // show in the gyro cost.
    assert!(err.contains("stage: χ²/dof"), "{err}");
    let report: Value = read_json(&est.join("estimate.json"));
    assert_eq!(report["consistent"], false);
    let chi2 = |stage: &str| report[stage]["chi2_per_dof"].as_f64().unwrap();
    assert!(chi2("accel").max(chi2("gyro")) > 2.0);
    // calibration.json keeps K2 at its prior: the fit told nothing of it.
    let cal: Value = read_json(&est.join("calibration.json"));
    let k2_state = cal["states"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "accel_quadratic_x")
        .unwrap()
        .clone();
    assert_eq!(k2_state["value"], 0.0);
    assert!((k2_state["sigma"].as_f64().unwrap() - 1e-3).abs() < 1e-12);
}

/// `slewcal study` of the planned sequence runs the filter's covariance analysis (ZUPTs in the
/// statics, gyro-propagated attitude between them, the wide heading prior). The filter uses
/// every reading the batch fit uses and the full specific-force vector besides, so its 1σ is
/// at most the batch fit's on the record of the same plan, state by state — except the gyro
/// biases: the batch fit reads them directly from each static's mean rate (the IMU does not
/// turn relative to the Earth there), a zero-rate constraint the filter's ZUPTs do not make.
#[test]
fn the_study_of_the_plan_bounds_the_batch_fit_of_its_record() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(&example(), dir.path(), 1);
    let est = dir.path().join("est");
    let out = estimate_batch(&example(), &sim.join("imu.csv"), &[], &est);
    assert_success(&out);
    let study = dir.path().join("study");
    let out = slewcal()
        .arg("study")
        .arg(example())
        .arg("--out")
        .arg(&study)
        .output()
        .unwrap();
    assert_success(&out);
    let summary: Value = read_json(&study.join("summary.json"));
    let filter = &summary["calibrations"][0]["final_sigma"];
    let report: Value = read_json(&est.join("estimate.json"));
    let mut compared = 0;
    for s in report["states"].as_array().unwrap() {
        let name = s["name"].as_str().unwrap();
        let (batch, cov) = (s["sigma"].as_f64().unwrap(), filter[name].as_f64().unwrap());
        if name.starts_with("gyro_bias") {
            // Both read the bias to about the white noise over the statics.
            assert!(
                cov / batch < 1.5 && batch / cov < 1.5,
                "{name}: filter {cov:.3e}, batch {batch:.3e}"
            );
            continue;
        }
        assert!(cov <= batch, "{name}: filter {cov:.3e} > batch {batch:.3e}");
        compared += 1;
    }
    assert_eq!(compared, 18);
}

/// The same record in raw counts, as imu_tk's two ASCII files (`time x y z`), read through
/// nominal scales that are 2 % (gyro) and 3 % (accelerometer) off and offsets 40 and 25
/// counts off, so the fit starts from count-level errors (a 0.04 rad/s gyro bias). Both
/// methods find the injected errors seen through the nominal conversion, each within 3σ: the
/// batch fit under the example's scenario, the filter (the default) under its prior widened to
/// hold count-level errors (0.05 rad/s and 0.05 m/s² biases, 5 % scale factors), where its
/// passes converge and the fit is consistent (exit 0).
#[test]
fn a_hand_held_record_in_raw_counts_is_fitted_through_its_nominal_scales() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(&example(), dir.path(), 4);
    let (gyro_scale, accel_scale) = (1e-3 * 1.02, 1e-3 * 0.97);
    let (gyro_offset, accel_offset) = (32768.0 + 40.0, 32768.0 - 25.0);
    let (mut acc, mut gyr) = (String::new(), String::new());
    for line in fs::read_to_string(sim.join("imu.csv"))
        .unwrap()
        .lines()
        .skip(1)
    {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let count = |x: f64, scale: f64, offset: f64| (offset + x / scale).round();
        gyr.push_str(&format!(
            "{} {} {} {}\n",
            v[0],
            count(v[1], gyro_scale, gyro_offset),
            count(v[2], gyro_scale, gyro_offset),
            count(v[3], gyro_scale, gyro_offset)
        ));
        acc.push_str(&format!(
            "{} {} {} {}\n",
            v[0],
            count(v[4], accel_scale, accel_offset),
            count(v[5], accel_scale, accel_offset),
            count(v[6], accel_scale, accel_offset)
        ));
    }
    fs::write(dir.path().join("acc.txt"), acc).unwrap();
    fs::write(dir.path().join("gyro.txt"), gyr).unwrap();
    let gyro = dir.path().join("gyro.txt");
    let counts = "gyro_scale_rad_s=0.001,gyro_offset_counts=32768,accel_scale_m_s2=0.001,accel_offset_counts=32768";
    let extra = ["--imu-gyro", gyro.to_str().unwrap(), "--counts", counts];
    let truth: Value = read_json(&sim.join("truth.json"));
    let injected = |name: &str| {
        truth["instrument_errors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name)
            .unwrap()["value"]
            .as_f64()
            .unwrap()
    };
    let text = fs::read_to_string(example()).unwrap();
    let wide = [
        ("gyro_bias_rad_s = 0.0087266", "gyro_bias_rad_s = 0.05"),
        ("accel_bias_m_s2 = 0.0098067", "accel_bias_m_s2 = 0.05"),
        (
            "gyro_scale_matrix = [0.01, 0.017453, 0.017453, 0.017453, 0.01, 0.017453, 0.017453, \
             0.017453, 0.01]",
            "gyro_scale_matrix = [0.05, 0.017453, 0.017453, 0.017453, 0.05, 0.017453, 0.017453, \
             0.017453, 0.05]",
        ),
        (
            "accel_scale_matrix = [0.01, 0.017453, 0.017453, 0.01, 0.017453, 0.01]",
            "accel_scale_matrix = [0.05, 0.017453, 0.017453, 0.05, 0.017453, 0.05]",
        ),
    ]
    .iter()
    .fold(text, |t, (from, to)| {
        assert!(t.contains(from), "the example no longer holds `{from}`");
        t.replace(from, to)
    });
    let wide_scenario = dir.path().join("wide.toml");
    fs::write(&wide_scenario, wide).unwrap();
    let acc = dir.path().join("acc.txt");
    let (b_dir, f_dir) = (dir.path().join("batch"), dir.path().join("filter"));
    let out = estimate_batch(&example(), &acc, &extra, &b_dir);
    assert_success(&out);
    let out = estimate(&wide_scenario, &acc, &extra, &f_dir);
    assert_success(&out);
    let filter: Value = read_json(&f_dir.join("estimate.json"));
    assert_eq!(filter["handheld"]["converged"], true);
    assert_eq!(filter["consistent"], true);
    for report in [read_json(&b_dir.join("estimate.json")), filter] {
        assert_eq!(report["imu_file_format"], "imu_tk");
        for s in report["states"].as_array().unwrap() {
            let name = s["name"].as_str().unwrap();
            // Read = scale_nominal (count − offset_nominal) = ũ / c + scale_nominal Δoffset,
            // with c the true scale over the nominal one: I + δK' = (I + δK)/c,
            // b' = b/c + s Δo.
            let (c, bias_shift) = if name.starts_with("gyro") {
                (1.02, 40e-3)
            } else {
                (0.97, -25e-3)
            };
            let diagonal = ["xx", "yy", "zz"].iter().any(|d| name.ends_with(d));
            let expected = if name.contains("bias") {
                injected(name) / c + bias_shift
            } else if diagonal {
                (1.0 + injected(name)) / c - 1.0
            } else {
                injected(name) / c
            };
            let z = (s["estimate"].as_f64().unwrap() - expected) / s["sigma"].as_f64().unwrap();
            assert!(
                z.abs() < 3.0,
                "{name}: {z:.2}σ from the truth seen through the counts"
            );
        }
    }
}

/// `slewcal estimate` (the filter, the default method) on the example's record: every state
/// within 3σ of truth.json, every static the ZUPTs were taken in listed, the passes converged,
/// the gyrocompass's heading within twice the combined 1σ of the batch fit's, and the
/// orientation to add named.
#[test]
fn the_filter_fits_a_hand_held_record_within_3_sigma_and_lists_its_statics() {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(&example(), dir.path(), 1);
    let imu = sim.join("imu.csv");
    let (f_dir, b_dir) = (dir.path().join("filter"), dir.path().join("batch"));
    let out = estimate(&example(), &imu, &[], &f_dir);
    assert_success(&out);
    assert!(estimate_batch(&example(), &imu, &[], &b_dir)
        .status
        .success());
    let (f, b) = (
        read_json(&f_dir.join("estimate.json")),
        read_json(&b_dir.join("estimate.json")),
    );
    let truth: Value = read_json(&sim.join("truth.json"));
    for e in truth["instrument_errors"].as_array().unwrap() {
        let s = f["states"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == e["name"])
            .unwrap();
        let z = (s["estimate"].as_f64().unwrap() - e["value"].as_f64().unwrap())
            / s["sigma"].as_f64().unwrap();
        assert!(z.abs() < 3.0, "{}: {z:.2}σ", e["name"]);
    }
    let h = &f["handheld"];
    assert_eq!(h["statics"].as_array().unwrap().len(), 36);
    // The same statics as the batch fit's (one detector for both).
    let batch_statics: Vec<Value> = b["statics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| serde_json::json!({"start_s": s["start_s"], "end_s": s["end_s"]}))
        .collect();
    assert_eq!(h["statics"], Value::Array(batch_statics));
    assert_eq!(h["converged"], true);
    // The worst observed, by the fraction of their prior left, worst first.
    let worst = h["worst_observed"].as_array().unwrap();
    assert_eq!(worst.len(), 3);
    let fraction = |w: &Value| w["fraction_of_prior"].as_f64().unwrap();
    assert!(
        fraction(&worst[0]) >= fraction(&worst[1]) && fraction(&worst[1]) >= fraction(&worst[2])
    );
    for s in f["states"].as_array().unwrap() {
        let left = s["sigma"].as_f64().unwrap() / s["prior_sigma"].as_f64().unwrap();
        assert!(left <= fraction(&worst[2]) || worst.iter().any(|w| w["name"] == s["name"]));
    }
    assert!(String::from_utf8_lossy(&out.stdout).contains(&format!(
        "worst observed: {}",
        worst[0]["name"].as_str().unwrap()
    )));
    // The orientation to add, judged on the filter's own covariance: the same worst, the
    // suggestion printed, and among its three best the batch fit's own suggestion (a
    // different estimator's information form of imu_tk's costs; the same corner on this
    // record, measured).
    let s = &h["suggestion"];
    let names = |v: &Value| -> Vec<Value> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|w| w["name"].clone())
            .collect()
    };
    assert_eq!(names(&s["worst"]), names(&h["worst_observed"]));
    let suggested = s["suggested"]["orientation"].as_str().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains(&format!(
        "add an orientation: {suggested} (their 1σ would become"
    )));
    let best3: Vec<&Value> = s["candidates"].as_array().unwrap()[..3]
        .iter()
        .map(|c| &c["orientation"])
        .collect();
    let batch_suggested = &b["suggestion"]["suggested"]["orientation"];
    assert!(
        best3.contains(&batch_suggested),
        "{best3:?} vs {batch_suggested}"
    );
    let (hf, sf) = (
        h["initial_heading_rad"].as_f64().unwrap(),
        h["initial_heading_sigma_rad"].as_f64().unwrap(),
    );
    let (hb, sb) = (
        b["initial_heading_rad"].as_f64().unwrap(),
        b["initial_heading_sigma_rad"].as_f64().unwrap(),
    );
    assert!(
        (hf - hb).abs() < 2.0 * sf.hypot(sb),
        "{hf} ± {sf} vs {hb} ± {sb}"
    );
}

/// `slewcal design` on the hand-held example: as many orientations as planned, the designed
/// sequence's 1σ against the planned random sequence's (the greedy design against a random
/// one, in the same information form), handheld_design.csv written; a flag of the slew
/// designer is refused.
#[test]
fn a_hand_held_design_is_no_worse_than_the_planned_random_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let out = slewcal()
        .arg("design")
        .arg(example())
        .arg("--json")
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_success(&out);
    let design: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(design["orientations"].as_array().unwrap().len(), 36);
    // Greedy steps do not dominate on every state at once: within 5 % on the worst, and better
    // by more than 10 % on the states' geometric mean.
    assert!(
        design["worst_ratio"].as_f64().unwrap() <= 1.05,
        "{}",
        design["worst_ratio"]
    );
    let states = design["states"].as_array().unwrap();
    let mean_log: f64 = states
        .iter()
        .map(|s| {
            (s["designed_sigma"].as_f64().unwrap() / s["planned_sigma"].as_f64().unwrap()).ln()
        })
        .sum::<f64>()
        / states.len() as f64;
    assert!(
        mean_log.exp() < 0.9,
        "geometric mean ratio {}",
        mean_log.exp()
    );
    let csv = fs::read_to_string(dir.path().join("handheld_design.csv")).unwrap();
    assert_eq!(csv.lines().count(), 37);
    let out = slewcal()
        .arg("design")
        .arg(example())
        .args(["--reorientations", "1", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("hand-held"));
}
