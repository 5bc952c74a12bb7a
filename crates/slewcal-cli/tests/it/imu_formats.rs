//! `estimate` and `compensate` read every IMU format alike: a simulated record converted into
//! the EuRoC CSV and into a ROS 2 bag in MCAP (the `mcap` crate's writer, the messages' CDR
//! packed here by the CDR rules; Unix stamps, read with `--time-zero first`) estimates the
//! same states as slewcal's CSV, to the last bit of estimate.json, and compensates into the
//! same file. A bad log exits 2 naming the file, the message or line, and the flag to use.

use assert_cmd::Command;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::Path;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

const SCENARIO: &str = "[calibration]\nduration_s = 20.0\n";
/// 2023-11-14 22:13:20.123456789 UTC, in ns.
const UNIX_NS: i64 = 1_700_000_000_123_456_789;

/// A ROS 2 `sensor_msgs/msg/Imu` in little-endian CDR: the encapsulation header, then each
/// field at a multiple of its size from the end of that header.
fn cdr_imu(ns: i64, v: &[f64]) -> Vec<u8> {
    let mut b = vec![0x00, 0x01, 0x00, 0x00];
    b.extend_from_slice(&(ns.div_euclid(1_000_000_000) as i32).to_le_bytes());
    b.extend_from_slice(&(ns.rem_euclid(1_000_000_000) as u32).to_le_bytes());
    b.extend_from_slice(&4u32.to_le_bytes());
    b.extend_from_slice(b"imu\0");
    let mut f = [0.0f64; 37];
    f[3] = 1.0;
    f[13..16].copy_from_slice(&v[..3]);
    f[25..28].copy_from_slice(&v[3..]);
    for x in f {
        b.extend_from_slice(&x.to_le_bytes());
    }
    b
}

/// The samples of `imu.csv` as (stamp in ns, six readings), checking that each time is its
/// ns stamp exactly (so that every format can hold it).
pub(crate) fn samples(imu_csv: &Path) -> Vec<(i64, Vec<f64>)> {
    let text = fs::read_to_string(imu_csv).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            let ns = (v[0] * 1e9).round() as i64;
            (ns, v[1..].to_vec())
        })
        .collect()
}

/// A bag of `samples` on `topics` (each gets every sample), stamped from `t0_ns`.
pub(crate) fn write_mcap(path: &Path, topics: &[&str], samples: &[(i64, Vec<f64>)], t0_ns: i64) {
    let mut w = mcap::Writer::new(BufWriter::new(fs::File::create(path).unwrap())).unwrap();
    let schema = w
        .add_schema("sensor_msgs/msg/Imu", "ros2msg", b"# sensor_msgs/msg/Imu\n")
        .unwrap();
    let channels: Vec<u16> = topics
        .iter()
        .map(|t| w.add_channel(schema, t, "cdr", &BTreeMap::new()).unwrap())
        .collect();
    for (k, (ns, v)) in samples.iter().enumerate() {
        for &channel_id in &channels {
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: k as u32,
                log_time: (t0_ns + ns + 1_000_000) as u64,
                publish_time: (t0_ns + ns) as u64,
            };
            w.write_to_known_channel(&header, &cdr_imu(t0_ns + ns, v))
                .unwrap();
        }
    }
    w.finish().unwrap();
}

fn estimate(sim: &Path, imu: &Path, extra: &[&str], out: &Path) -> (Value, String) {
    estimate_exiting(sim, imu, extra, out, &[0, 3])
}

/// `slewcal estimate` of `imu` against the simulation directory `sim` (its scenario and
/// fixes) with `extra` arguments into `out`, which must exit with one of `codes`: estimate.json
/// and the printed table.
pub(crate) fn estimate_exiting(
    sim: &Path,
    imu: &Path,
    extra: &[&str],
    out: &Path,
    codes: &[i32],
) -> (Value, String) {
    let run = slewcal()
        .arg("estimate")
        .arg(sim.join("scenario.toml"))
        .arg("--imu")
        .arg(imu)
        .arg("--fixes")
        .arg(sim.join("fixes.csv"))
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.code().is_some_and(|c| codes.contains(&c)),
        "exit {:?}, expected one of {codes:?}\n{stdout}\n{}",
        run.status.code(),
        String::from_utf8_lossy(&run.stderr)
    );
    let json = fs::read_to_string(out.join("estimate.json")).unwrap();
    (serde_json::from_str(&json).unwrap(), stdout)
}

#[test]
fn every_imu_format_estimates_and_compensates_the_same_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let sim = d.join("sim");
    slewcal()
        .arg("simulate")
        .arg(d.join("s.toml"))
        .args(["--calibration", "baseball_stitch", "--seed", "3", "--out"])
        .arg(&sim)
        .assert()
        .success();
    let s = samples(&sim.join("imu.csv"));
    // simulate's times are k·dt, within an ulp of whole ns: every format gets the ns stamps'
    // seconds (ns / 1e9, as every reader makes them), slewcal's CSV too.
    let csv = d.join("imu.csv");
    let mut f = BufWriter::new(fs::File::create(&csv).unwrap());
    writeln!(
        f,
        "{}",
        fs::read_to_string(sim.join("imu.csv"))
            .unwrap()
            .lines()
            .next()
            .unwrap()
    )
    .unwrap();
    for (ns, v) in &s {
        let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        writeln!(f, "{:?},{}", *ns as f64 / 1e9, v.join(",")).unwrap();
    }
    drop(f);
    // EuRoC's layout, stamps from 0.
    let euroc = d.join("data.csv");
    let mut f = BufWriter::new(fs::File::create(&euroc).unwrap());
    writeln!(f, "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]").unwrap();
    for (ns, v) in &s {
        let v: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        writeln!(f, "{ns},{}", v.join(",")).unwrap();
    }
    drop(f);
    // A bag stamped in Unix time, with one message published twice.
    let mut dup = s.clone();
    dup.insert(100, s[99].clone());
    let bag = d.join("imu.mcap");
    write_mcap(&bag, &["/imu/data"], &dup, UNIX_NS);

    let (csv_est, _) = estimate(&sim, &csv, &[], &d.join("e_csv"));
    let (euroc_est, _) = estimate(&sim, &euroc, &[], &d.join("e_euroc"));
    let (bag_est, printed) = estimate(&sim, &bag, &["--time-zero", "first"], &d.join("e_bag"));
    for (est, format) in [
        (&csv_est, "slewcal_csv"),
        (&euroc_est, "euroc"),
        (&bag_est, "mcap_ros2"),
    ] {
        assert_eq!(est["imu_file_format"], format);
        for key in [
            "states",
            "compensation",
            "nis_mean",
            "residual_rms_m",
            "steps",
            "consistency",
        ] {
            assert_eq!(est[key], csv_est[key], "{format}: {key}");
        }
    }
    assert_eq!(csv_est["duplicates_dropped"], 0);
    assert_eq!(bag_est["duplicates_dropped"], 1);
    assert!(
        printed.contains("(mcap_ros2, 2001 samples, rates; 1 exact duplicate dropped)"),
        "{printed}"
    );

    // compensate: the same corrected file from the bag as from the CSV.
    let comp = |imu: &Path, extra: &[&str], out: &str| {
        slewcal()
            .arg("compensate")
            .arg("--calibration")
            .arg(d.join("e_csv/calibration.json"))
            .arg("--imu")
            .arg(imu)
            .args(extra)
            .arg("--out")
            .arg(d.join(out))
            .assert()
            .success();
        fs::read(d.join(out)).unwrap()
    };
    assert_eq!(
        comp(&bag, &["--time-zero", "first"], "c_bag.csv"),
        comp(&csv, &[], "c_csv.csv")
    );

    // Unix stamps without --time-zero first: the fixes lie outside the record (exit 2).
    let out = slewcal()
        .arg("estimate")
        .arg(sim.join("scenario.toml"))
        .arg("--imu")
        .arg(&bag)
        .arg("--fixes")
        .arg(sim.join("fixes.csv"))
        .arg("--out")
        .arg(d.join("e_unix"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// Bad logs: exit 2 naming the file, the message or the line, and the flag that helps.
#[test]
fn bad_imu_logs_exit_2_naming_the_place_and_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let s: Vec<(i64, Vec<f64>)> = (0..50)
        .map(|k| (k * 10_000_000, vec![0.01, 0.0, 0.0, 0.0, 0.0, 9.8]))
        .collect();
    let run = |args: &[&str]| {
        let out = slewcal().args(args).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let cal = d.join("none.json");
    let out_path = d.join("x.csv");
    let compensate = |imu: &Path, extra: &[&str]| {
        let mut args = vec![
            "compensate",
            "--calibration",
            cal.to_str().unwrap(),
            "--imu",
            imu.to_str().unwrap(),
            "--out",
            out_path.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    // Reading the IMU file comes after the calibration: a real one is needed.
    fs::write(d.join("s.toml"), SCENARIO).unwrap();
    slewcal()
        .arg("simulate")
        .arg(d.join("s.toml"))
        .args([
            "--calibration",
            "baseball_stitch",
            "--seed",
            "3",
            "--no-noise",
            "--out",
        ])
        .arg(d.join("sim"))
        .assert()
        .success();
    slewcal()
        .arg("estimate")
        .arg(d.join("sim/scenario.toml"))
        .arg("--imu")
        .arg(d.join("sim/imu.csv"))
        .arg("--fixes")
        .arg(d.join("sim/fixes.csv"))
        .arg("--out")
        .arg(d.join("e"))
        .assert()
        .code(predicates::ord::lt(4));
    fs::copy(d.join("e/calibration.json"), &cal).unwrap();

    let two = d.join("two.mcap");
    write_mcap(&two, &["/imu0", "/imu1"], &s, 0);
    let (code, err) = compensate(&two, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("two.mcap") && err.contains("`/imu0`, `/imu1`") && err.contains("(--topic)"),
        "{err}"
    );
    let (code, err) = compensate(&two, &["--topic", "/imu1"]);
    assert_eq!(code, Some(0), "{err}");

    let mut swapped = s.clone();
    swapped.swap(30, 31);
    let bag = d.join("swapped.mcap");
    write_mcap(&bag, &["/imu"], &swapped, 0);
    let (code, err) = compensate(&bag, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("swapped.mcap: message 31 of topic `/imu` (counted from 0): header.stamp: time 0.3 s does not increase"), "{err}");

    let mut gap = s.clone();
    gap.drain(20..25);
    write_mcap(&bag, &["/imu"], &gap, 0);
    let (code, err) = compensate(&bag, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("message 20 of topic `/imu`") && err.contains("--max-gap-s"),
        "{err}"
    );

    let acc = d.join("acc.txt");
    fs::write(&acc, "0 1 2 3\n0.01 1 2 3\n0.02 1 2 3\n0.03 1 2 3\n").unwrap();
    let (code, err) = compensate(&acc, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("acc.txt") && err.contains("(--imu-gyro)"),
        "{err}"
    );
    let (code, err) = compensate(&acc, &["--imu-gyro", acc.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("raw counts") && err.contains("(--counts SPEC"),
        "{err}"
    );
    let (code, err) = compensate(
        &acc,
        &[
            "--imu-gyro",
            acc.to_str().unwrap(),
            "--counts",
            "gyro_scale=1",
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("invalid argument --counts = gyro_scale=1")
            && err.contains("gyro_scale_rad_s"),
        "{err}"
    );
    let (code, err) = compensate(&acc, &["--stamp", "log"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("has no log time") && err.contains("(--stamp)"),
        "{err}"
    );
}
