//! `slewcal allan`: the files it writes from a record at rest (allan.json validating against
//! its schema, allan.csv, noise.toml as a scenario's `[noise]`, Kalibr's imu.yaml keys, the
//! figure), `estimate --noise allan.json`, and its refusals (exit 2) of a record with a gap, a
//! NaN, a saturated channel or fewer than 100 samples, naming the line, the channel or the
//! length; the same record as an EuRoC CSV and as a ROS 2 bag (MCAP) gives the same Allan
//! deviation, and bridging gaps is refused.

use assert_cmd::Command;
use std::fs;
use std::path::Path;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

/// A pseudo-random value in [−0.5, 0.5) for sample k and channel c (splitmix64).
fn noise(k: usize, c: usize) -> f64 {
    let mut s = (k as u64 * 6 + c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    s ^= s >> 30;
    s = s.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    s ^= s >> 27;
    s = s.wrapping_mul(0x94D0_49BB_1331_11EB);
    s ^= s >> 31;
    (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

/// A rates file of `n` rows at 100 Hz at rest: Earth rate and gravity plus uniform white
/// noise; `edit(k, row)` may change row k's seven fields.
fn rest_file(path: &Path, n: usize, edit: impl Fn(usize, &mut Vec<String>)) {
    let mean = [0.0, 4.9e-5, 5.4e-5, 0.1, -0.2, 9.8];
    let amp = [1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2];
    let mut s = String::from(slewcal::sim::recorded::IMU_RATES_HEADER);
    s.push('\n');
    for k in 0..n {
        let mut row = vec![format!("{:?}", k as f64 * 0.01)];
        row.extend((0..6).map(|c| format!("{:?}", mean[c] + amp[c] * noise(k, c))));
        edit(k, &mut row);
        s.push_str(&row.join(","));
        s.push('\n');
    }
    fs::write(path, s).unwrap();
}

#[test]
fn allan_writes_its_files_and_estimate_takes_its_noise() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let imu = d.join("rest.csv");
    rest_file(&imu, 20_000, |_, _| {});
    let o = slewcal()
        .arg("allan")
        .arg(&imu)
        .arg("--out")
        .arg(d.join("allan"))
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("gyro_x") && stdout.contains("value: the weighted"),
        "{stdout}"
    );
    let out = d.join("allan");
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("allan.json")).unwrap()).unwrap();
    let schema: serde_json::Value = serde_json::from_str(
        &fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schemas/allan.schema.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let schema = jsonschema::JSONSchema::compile(&schema).unwrap();
    if let Err(errors) = schema.validate(&json) {
        let e: Vec<String> = errors
            .map(|e| format!("{e} at {}", e.instance_path))
            .collect();
        panic!("allan.json does not validate: {e:?}");
    }
    let tau = json["tau_s"].as_array().unwrap();
    // 10 points a decade from 0.01 s to a ninth of 200 s (22.2 s): m = 1 … 1995 (10^3.3).
    assert!((tau[0].as_f64().unwrap() - 0.01).abs() < 1e-12);
    assert!((tau.last().unwrap().as_f64().unwrap() - 19.95).abs() < 1e-9);
    // White uniform noise of amplitude a at 100 Hz: N = a/√12 · √τ₀ = a · 0.02887.
    let n = json["channels"][0]["terms"]["white"]["value"]
        .as_f64()
        .unwrap();
    assert!(
        (n / (1e-3 * 0.1 / 12f64.sqrt()) - 1.0).abs() < 0.05,
        "N {n}"
    );
    let csv = fs::read_to_string(out.join("allan.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("tau_s,gyro_x_adev_rad_s,gyro_x_lower_rad_s,gyro_x_upper_rad_s"));
    assert_eq!(header.split(',').count(), 19);
    assert_eq!(lines.count(), tau.len());
    let yaml = fs::read_to_string(out.join("imu.yaml")).unwrap();
    for key in [
        "gyroscope_noise_density",
        "gyroscope_random_walk",
        "accelerometer_noise_density",
        "accelerometer_random_walk",
        "update_rate",
    ] {
        let line = yaml
            .lines()
            .find(|l| l.starts_with(&format!("{key}: ")))
            .unwrap_or_else(|| panic!("imu.yaml has no {key}: {yaml}"));
        let v: f64 = line[key.len() + 2..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(v.is_finite() && v >= 0.0, "{line}");
    }
    let svg = fs::read_to_string(out.join("allan.svg")).unwrap();
    assert!(svg.contains("data-series=\"gyro_x (rad/s)\""));
    assert!(out.join("allan.png").exists());
    // noise.toml is a scenario's [noise]: a study of it reads.
    let noise = fs::read_to_string(out.join("noise.toml")).unwrap();
    let scenario: slewcal::scenario::Scenario = slewcal::scenario::Scenario::from_toml_str(&noise)
        .unwrap_or_else(|e| panic!("noise.toml: {e}\n{noise}"));
    assert_eq!(
        scenario.noise.arw_rad_sqrt_s,
        n.max(scenario.noise.arw_rad_sqrt_s)
    );
    // estimate --noise allan.json on a short simulated calibration.
    fs::write(d.join("none.toml"), "").unwrap();
    slewcal()
        .args(["--quiet", "simulate"])
        .arg(d.join("none.toml"))
        .args(["--calibration", "six_position", "--seed", "7", "--out"])
        .arg(d.join("sim"))
        .assert()
        .success();
    let o = slewcal()
        .arg("estimate")
        .arg(d.join("sim/scenario.toml"))
        .arg("--imu")
        .arg(d.join("sim/imu.csv"))
        .arg("--fixes")
        .arg(d.join("sim/fixes.csv"))
        .arg("--noise")
        .arg(out.join("allan.json"))
        .arg("--out")
        .arg(d.join("est"))
        .output()
        .unwrap();
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("[noise] from"), "{stdout}");
    // A file that is not an allan.json: exit 2 naming --noise.
    let o = slewcal()
        .arg("estimate")
        .arg(d.join("sim/scenario.toml"))
        .arg("--imu")
        .arg(d.join("sim/imu.csv"))
        .arg("--fixes")
        .arg(d.join("sim/fixes.csv"))
        .arg("--noise")
        .arg(out.join("allan.csv"))
        .arg("--out")
        .arg(d.join("est2"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--noise"));
}

/// Each bad record: exit 2, and the message names what is wrong and where.
#[test]
fn allan_refuses_a_gap_a_nan_a_saturated_channel_and_a_short_record() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    type Edit = Box<dyn Fn(usize, &mut Vec<String>)>;
    let cases: Vec<(&str, usize, Edit, &[&str])> = vec![
        (
            "gap",
            1000,
            Box::new(|k, r: &mut Vec<String>| {
                if k >= 500 {
                    r[0] = format!("{:?}", k as f64 * 0.01 + 0.5);
                }
            }),
            &["line 502", "time_s", "gap of 0.51 s"],
        ),
        (
            "nan",
            1000,
            Box::new(|k, r: &mut Vec<String>| {
                if k == 300 {
                    r[3] = "NaN".into();
                }
            }),
            &["line 302", "gyro_z_rad_s"],
        ),
        (
            "saturated",
            1000,
            Box::new(|k, r: &mut Vec<String>| {
                if (200..450).contains(&k) {
                    r[5] = "19.6".into();
                }
            }),
            &[
                "line 202",
                "accel_y_m_s2",
                "accel_y is saturated",
                "250 samples",
            ],
        ),
        (
            "short",
            99,
            Box::new(|_, _: &mut Vec<String>| {}),
            &["99 samples", "at least 100"],
        ),
    ];
    for (name, n, edit, needles) in cases {
        let imu = d.join(format!("{name}.csv"));
        rest_file(&imu, n, edit);
        let o = slewcal()
            .arg("allan")
            .arg(&imu)
            .arg("--out")
            .arg(d.join(name))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        for needle in needles {
            assert!(stderr.contains(needle), "{name}: no `{needle}` in {stderr}");
        }
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

/// The Allan deviation of the file `imu` (`slewcal allan` with `extra` arguments), or the
/// exit code and stderr.
fn allan_of(imu: &Path, extra: &[&str], out: &Path) -> Result<serde_json::Value, (i32, String)> {
    let o = slewcal()
        .arg("--quiet")
        .arg("allan")
        .arg("--imu")
        .arg(imu)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{stderr}");
    if o.status.code() != Some(0) {
        return Err((o.status.code().unwrap_or(-1), stderr));
    }
    Ok(serde_json::from_str(&fs::read_to_string(out.join("allan.json")).unwrap()).unwrap())
}

#[test]
fn allan_reads_an_euroc_csv_and_a_ros2_bag_as_the_same_record() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = d.join("rest.csv");
    rest_file(&csv, 3000, |_, _| {});
    let rows = super::imu_formats::samples(&csv);
    let euroc = d.join("data.csv");
    let mut text = String::from(
        "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],\
         a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n",
    );
    for (ns, v) in &rows {
        let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        text.push_str(&format!("{ns},{}\n", v.join(",")));
    }
    fs::write(&euroc, text).unwrap();
    let bag = d.join("rest.mcap");
    super::imu_formats::write_mcap(&bag, &["/imu0"], &rows, 1_700_000_000_000_000_000);
    let want = allan_of(&csv, &[], &d.join("a_csv")).unwrap();
    for (file, extra, format) in [
        (&euroc, &[][..], "euroc"),
        (&bag, &[][..], "mcap_ros2"),
        (
            &bag,
            &[
                "--format",
                "mcap_ros2",
                "--topic",
                "/imu0",
                "--stamp",
                "log",
            ][..],
            "mcap_ros2",
        ),
    ] {
        let got = allan_of(file, extra, &d.join(format!("a_{format}_{}", extra.len()))).unwrap();
        assert_eq!(got["samples"], want["samples"], "{format}");
        for (g, w) in got["channels"]
            .as_array()
            .unwrap()
            .iter()
            .zip(want["channels"].as_array().unwrap())
        {
            for (a, b) in g["adev"]
                .as_array()
                .unwrap()
                .iter()
                .zip(w["adev"].as_array().unwrap())
            {
                let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
                // The times differ in their last bits (ns stamps), the readings not at all.
                assert!(
                    (a / b - 1.0).abs() < 1e-9,
                    "{format} {}: {a} vs {b}",
                    g["channel"]
                );
            }
        }
    }
    // Bridging gaps is refused (the Allan deviation needs evenly spaced samples), and a gap
    // in a bag names its message.
    let (code, stderr) = allan_of(&bag, &["--max-gap-s", "1"], &d.join("a_gap")).unwrap_err();
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("--max-gap-s") && stderr.contains("allowed: 0"),
        "{stderr}"
    );
    let mut gappy = rows.clone();
    for r in gappy.iter_mut().skip(1500) {
        r.0 += 500_000_000;
    }
    let bag_gap = d.join("gap.mcap");
    super::imu_formats::write_mcap(&bag_gap, &["/imu0"], &gappy, 1_700_000_000_000_000_000);
    let (code, stderr) = allan_of(&bag_gap, &[], &d.join("a_gap2")).unwrap_err();
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("1500") && stderr.contains("gap of"),
        "{stderr}"
    );
    assert!(!stderr.contains("--max-gap-s SECONDS accepts"), "{stderr}");
}
