//! calibration.json and `slewcal compensate`: a record simulated with known errors is
//! estimated, its calibration.json applied to the record, and the compensated readings
//! compared sample by sample with the same truth simulated without instrument errors (same
//! seed, trajectory and noise): the residual instrument error of every sample lies within 3σ
//! of the residual the calibration's covariance predicts for it.

use assert_cmd::Command;
use nalgebra::{DMatrix, Matrix3, Vector3};
use serde_json::Value;
use std::fs;
use std::path::Path;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn simulate(scenario: &Path, out: &Path, seed: u64, zero_errors: bool) {
    let mut cmd = slewcal();
    cmd.args(["--quiet", "simulate"]).arg(scenario).args([
        "--calibration",
        "baseball_stitch",
        "--seed",
        &seed.to_string(),
        "--out",
    ]);
    cmd.arg(out);
    if zero_errors {
        cmd.arg("--zero-errors");
    }
    run(&mut cmd);
}

/// Rows of an IMU CSV: time and the six columns.
fn read_imu(path: &Path) -> Vec<[f64; 7]> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            std::array::from_fn(|k| v[k])
        })
        .collect()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

/// `∂δ/∂(m, s, b, n)` of one triad at input u, written out from MODEL.md: `−[u×]`, `û`,
/// `I`, `ũ` (3 × 12).
fn sensitivity(u: &Vector3<f64>) -> DMatrix<f64> {
    let minus_skew = Matrix3::new(0.0, u.z, -u.y, -u.z, 0.0, u.x, u.y, -u.x, 0.0);
    let hat = Matrix3::from_diagonal(u);
    let tilde = Matrix3::new(0.0, u.z, u.y, u.z, 0.0, u.x, u.y, u.x, 0.0);
    let mut s = DMatrix::zeros(3, 12);
    for (k, m) in [minus_skew, hat, Matrix3::identity(), tilde]
        .iter()
        .enumerate()
    {
        s.view_mut((0, 3 * k), (3, 3)).copy_from(m);
    }
    s
}

/// Simulate with errors drawn from the prior (rates, noise on), estimate, compensate; and the
/// same truth without errors. Per sample and axis, |compensated − error-free| ≤ 3σ with σ²
/// the diagonal of `S(u) P Sᵀ(u)`, P the calibration's covariance of the estimated states,
/// `S` the model's sensitivity at the error-free input; the raw gyro readings are far outside.
#[test]
fn compensate_round_trip_leaves_errors_within_3_sigma() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenario = d.join("scenario.toml");
    fs::write(&scenario, "").unwrap();
    simulate(&scenario, &d.join("sim"), 21, false);
    simulate(&scenario, &d.join("clean"), 21, true);
    let stdout = run(slewcal()
        .arg("estimate")
        .arg(d.join("sim/scenario.toml"))
        .arg("--imu")
        .arg(d.join("sim/imu.csv"))
        .arg("--fixes")
        .arg(d.join("sim/fixes.csv"))
        .arg("--out")
        .arg(d.join("est")));
    assert!(stdout.contains("calibration.json"), "{stdout}");
    for f in ["imu.yaml", "imucal.json"] {
        assert!(d.join("est").join(f).exists(), "{f}");
    }
    let cal_path = d.join("est/calibration.json");
    let cal = read_json(&cal_path);
    assert_eq!(cal["format"], "slewcal-calibration/1");
    // The written file validates against the committed schema.
    let schema = read_json(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schemas/calibration.schema.json"),
    );
    let validator = jsonschema::JSONSchema::compile(&schema).unwrap();
    assert!(validator.is_valid(&cal));
    let mut broken = cal.clone();
    broken["gyroscope"]["bias"] = serde_json::json!("none");
    assert!(!validator.is_valid(&broken));
    let stdout = run(slewcal()
        .arg("compensate")
        .arg("--calibration")
        .arg(&cal_path)
        .arg("--imu")
        .arg(d.join("sim/imu.csv"))
        .arg("--out")
        .arg(d.join("corrected.csv")));
    assert!(stdout.contains("corrected.csv"), "{stdout}");

    // The covariance, per triad, in the order (m, s, b, n) of the thesis's layout.
    let names: Vec<&str> = cal["covariance"]["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 24);
    assert_eq!(
        (names[0], names[8], names[12]),
        ("gyro_misalignment_x", "gyro_bias_z", "accel_misalignment_x")
    );
    let p = DMatrix::from_fn(24, 24, |r, c| {
        cal["covariance"]["matrix"][r][c].as_f64().unwrap()
    });
    let (raw, clean, fixed) = (
        read_imu(&d.join("sim/imu.csv")),
        read_imu(&d.join("clean/imu.csv")),
        read_imu(&d.join("corrected.csv")),
    );
    assert_eq!(raw.len(), clean.len());
    assert_eq!(raw.len(), fixed.len());
    // The largest |residual|/σ over the samples, and the raw error's, per triad.
    let (mut worst, mut raw_worst) = ([0.0f64; 2], [0.0f64; 2]);
    for ((r, c), f) in raw.iter().zip(&clean).zip(&fixed) {
        assert_eq!(r[0], c[0]);
        assert_eq!(r[0], f[0]);
        for (t, col) in [(0usize, 1usize), (1, 4)] {
            let u = Vector3::new(c[col], c[col + 1], c[col + 2]);
            let s = sensitivity(&u);
            let pt = p.view((12 * t, 12 * t), (12, 12));
            let cov = &s * pt * s.transpose();
            for i in 0..3 {
                let sigma = cov[(i, i)].sqrt();
                let res = (f[col + i] - c[col + i]).abs();
                worst[t] = worst[t].max(res / sigma);
                raw_worst[t] = raw_worst[t].max((r[col + i] - c[col + i]).abs() / sigma);
            }
        }
    }
    eprintln!(
        "max |compensated − error-free| / σ: gyro {:.2}, accel {:.2}; raw readings: gyro {:.1}, accel {:.1}",
        worst[0], worst[1], raw_worst[0], raw_worst[1]
    );
    for t in 0..2 {
        assert!(worst[t] <= 3.0, "triad {t}: {:.2}σ", worst[t]);
        assert!(
            raw_worst[t] > worst[t],
            "triad {t}: raw {:.2}σ",
            raw_worst[t]
        );
    }
    // The stitch calibrates the gyros far below their prior (the accelerometers' prior is
    // already near what the stitch observes, measured: raw 3.0σ against 2.4σ compensated).
    assert!(raw_worst[0] > 10.0, "gyro raw {:.2}σ", raw_worst[0]);
}

/// A calibration file that cannot be used exits 2 naming the file, the line and the field (for
/// a value out of range too, with the range); a missing one exits 2 naming it.
#[test]
fn compensate_bad_input_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let imu = d.join("imu.csv");
    let mut text = String::from(
        "time_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2\n",
    );
    for k in 0..5 {
        text.push_str(&format!("{},0.1,0,0,0,0,-9.8\n", k as f64 * 0.01));
    }
    fs::write(&imu, text).unwrap();
    let cal = d.join("calibration.json");
    fs::write(
        &cal,
        "{\"format\": \"slewcal-calibration/1\", \"gyroscope\": 3}",
    )
    .unwrap();
    // `compensate` of `calibration` on the IMU file: its exit 2 and its stderr.
    let refused = |calibration: &std::path::Path| {
        let out = slewcal()
            .arg("compensate")
            .arg("--calibration")
            .arg(calibration)
            .arg("--imu")
            .arg(&imu)
            .arg("--out")
            .arg(d.join("out.csv"))
            .assert()
            .code(2);
        String::from_utf8_lossy(&out.get_output().stderr).to_string()
    };
    let err = refused(&cal);
    assert!(
        err.contains("calibration.json") && err.contains("line 1") && err.contains("gyroscope"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let err = refused(&d.join("none.json"));
    assert!(err.contains("none.json"), "{err}");

    // A whole file, one value a line, with a negative 1σ on line 28 (the accelerometer's
    // bias_sigma[1], column 7): refused after parsing, named with its line and the range.
    let triad = |input: &str, unit: &str, bias_sigma: &str| {
        format!(
            "{{\n    \"input\": \"{input}\",\n    \"unit\": \"{unit}\",\n    \
             \"matrix\": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],\n    \
             \"matrix_sigma\": [[0, 0, 0], [0, 0, 0], [0, 0, 0]],\n    \
             \"bias\": [0, 0, 0],\n    \"bias_sigma\": [\n{bias_sigma}\n    ]\n  }}"
        )
    };
    let text = format!(
        "{{\n  \"format\": \"slewcal-calibration/1\",\n  \"slewcal_version\": \"0.1.0\",\n  \
         \"calibration\": \"six_position\",\n  \
         \"frame\": {{\"platform_frame\": \"platform\", \"description\": \"P\"}},\n  \
         \"compensation\": \"u = M (ũ − b)\",\n  \"model_terms\": [],\n  \
         \"gyroscope\": {},\n  \"accelerometer\": {},\n  \"nonlinear_terms\": [],\n  \
         \"states\": [],\n  \"covariance\": {{\"states\": [], \"matrix\": []}}\n}}\n",
        triad("omega_ip_p", "rad/s", "      0,\n      0,\n      0"),
        triad("f_p", "m/s^2", "      0,\n      -0.002,\n      0"),
    );
    assert_eq!(text.lines().nth(27), Some("      -0.002,"), "{text}");
    let bad = d.join("negative_sigma.json");
    fs::write(&bad, &text).unwrap();
    let err = refused(&bad);
    assert!(
        err.contains("negative_sigma.json")
            && err.contains("line 28, column 7")
            && err.contains("accelerometer.bias_sigma[1]")
            && err.contains("allowed: ≥ 0"),
        "{err}"
    );
    // The same file with the 1σ at 0 is used (the refusal is the value's).
    fs::write(&bad, text.replace("-0.002", "0.002")).unwrap();
    slewcal()
        .arg("compensate")
        .arg("--calibration")
        .arg(&bad)
        .arg("--imu")
        .arg(&imu)
        .arg("--out")
        .arg(d.join("out.csv"))
        .assert()
        .success();
}
