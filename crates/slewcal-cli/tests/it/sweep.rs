//! `slewcal sweep`: a bad key is named before anything runs (exit 2, nothing written); a failed
//! point is recorded with its error and the others run (exit 3); the table does not depend on
//! the thread count; `--resume` completes a cut-off table to the bytes of a whole run.

use assert_cmd::Command;
use std::fs;
use std::path::Path;

/// A small study: one 20 s calibration, one mission, one covector form.
const SMALL: &str = "[study]\ncalibrations = [\"baseball_stitch\"]\nmissions = [\"slewing\"]\n\
                     covectors = [\"fixed_time\"]\n\n[calibration]\nduration_s = 20.0\n";

fn sweep(dir: &Path, out: &str, args: &[&str], threads: &str) -> std::process::Output {
    let scenario = dir.join("small.toml");
    fs::write(&scenario, SMALL).unwrap();
    Command::cargo_bin("slewcal")
        .unwrap()
        .env("RAYON_NUM_THREADS", threads)
        .args(["--quiet", "sweep", scenario.to_str().unwrap(), "--out"])
        .arg(dir.join(out))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_bad_key_is_named_with_its_range_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    for (vary, names) in [
        ("centrifuge.arm_length_m=5,500", "0.01 ≤ arm_length_m ≤ 100"),
        ("centrifuge.no_such_key=1", "no_such_key"),
        ("centrifuge.arm_length_m=1:2:x", "centrifuge.arm_length_m"),
    ] {
        let out = sweep(dir.path(), "bad", &["--vary", vary], "2");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{vary}: {stderr}");
        assert!(stderr.contains(names), "{vary}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(
            !dir.path().join("bad/sweep.csv").exists(),
            "{vary} wrote a table"
        );
    }
}

#[test]
fn a_failed_point_is_recorded_and_the_others_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = sweep(
        dir.path(),
        "f",
        &["--vary", "mission.range_m=1000,650000"],
        "2",
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("1 of 2 sweep points failed"), "{stderr}");
    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.path().join("f/sweep.json")).unwrap())
            .unwrap();
    assert_eq!(report["failed"], serde_json::json!([0]));
    let error = report["points"][0]["error"].as_str().unwrap();
    assert!(error.contains("cannot be reached"), "{error}");
    assert!(report["points"][1]["error"].is_null());
    assert!(report["points"][1]["values"][0].as_f64().unwrap() > 0.0);
    assert_eq!(report["best"]["point"], 1);
}

#[test]
fn the_table_does_not_depend_on_the_threads_and_a_resume_completes_it() {
    let dir = tempfile::tempdir().unwrap();
    let vary = ["--vary", "centrifuge.arm_length_m=2,5,10"];
    for (out, threads) in [("one", "1"), ("two", "2")] {
        let o = sweep(dir.path(), out, &vary, threads);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |p: &str| fs::read(dir.path().join(p)).unwrap();
    let whole = read("one/sweep.csv");
    assert_eq!(whole, read("two/sweep.csv"));
    assert_eq!(read("one/sweep.json"), read("two/sweep.json"));
    // Cut the table after its first point, as an interrupted sweep leaves it.
    let text = String::from_utf8(whole.clone()).unwrap();
    let cut: String = text.lines().take(2).map(|l| format!("{l}\n")).collect();
    fs::write(dir.path().join("two/sweep.csv"), cut).unwrap();
    fs::remove_file(dir.path().join("two/sweep.json")).unwrap();
    let mut args = vary.to_vec();
    args.push("--resume");
    let o = sweep(dir.path(), "two", &args, "2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read("two/sweep.csv"), whole);
    // A resume of another sweep is refused.
    let o = sweep(
        dir.path(),
        "two",
        &["--vary", "centrifuge.fix_sigma_m=1e-3", "--resume"],
        "2",
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("another sweep"), "{stderr}");
}
