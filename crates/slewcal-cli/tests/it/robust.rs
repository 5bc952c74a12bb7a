//! The binary never panics and never loses work: a closed stdout ends it quietly, a bad
//! `--out` fails before any work, files are written atomically with `summary.json` last,
//! out-of-range scenarios and data are exit 2 naming the key or the line and column, and
//! messages carry no Rust debug output, no CLI flags from the library and no binary noise.

use assert_cmd::Command;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Stdio;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

/// A short scenario (5 s, two calibrations, one mission and covector) for the commands that
/// only need to run.
const SMALL: &str = "[study]\ncalibrations = [\"six_position\", \"baseball_stitch\"]\n\
    missions = [\"slewing\"]\ncovectors = [\"fixed_time\"]\n\
    [calibration]\nduration_s = 5.0\n[improved_optimal_slew]\nreorient_at_s = 2.0\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

/// Run the binary with stdout a pipe whose reading end is already closed, so that its first
/// write fails with a broken pipe; returns (exit code, stderr).
fn run_with_closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("slewcal"))
        .args(args)
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// No fraction with 12 or more digits (binary noise such as `1.0199999999999996`).
fn assert_no_float_noise(text: &str) {
    let mut run = 0;
    let mut after_point = false;
    for c in text.chars() {
        if c == '.' {
            after_point = true;
            run = 0;
        } else if c.is_ascii_digit() && after_point {
            run += 1;
            assert!(run < 12, "binary noise in: {text}");
        } else {
            after_point = false;
        }
    }
}

/// Every printing command, its reader gone: exit 0, nothing on stderr, and the files it
/// writes are complete.
#[test]
fn a_closed_stdout_ends_every_command_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).to_str().unwrap().to_string();
    let small = write(dir.path(), "small.toml", SMALL);
    let small = small.to_str().unwrap();
    // Data for estimate and a study directory for report, written normally first.
    slewcal()
        .args([
            "simulate",
            small,
            "--calibration",
            "baseball_stitch",
            "--out",
        ])
        .arg(d("sim"))
        .assert()
        .success();
    let commands: Vec<Vec<String>> = vec![
        vec!["scenario".into()],
        vec!["scenario".into(), "--markdown".into()],
        vec!["mission".into(), small.into()],
        vec!["mission".into(), small.into(), "--json".into()],
        vec!["study".into(), small.into(), "--out".into(), d("s1")],
        vec![
            "study".into(),
            small.into(),
            "--json".into(),
            "--out".into(),
            d("s2"),
        ],
        vec!["report".into(), d("s1")],
        vec![
            "observe".into(),
            small.into(),
            "--calibration".into(),
            "baseball_stitch".into(),
        ],
        vec![
            "observe".into(),
            small.into(),
            "--calibration".into(),
            "baseball_stitch".into(),
            "--json".into(),
        ],
        vec!["orient".into(), small.into()],
        vec!["orient".into(), small.into(), "--json".into()],
        vec![
            "simulate".into(),
            small.into(),
            "--calibration".into(),
            "six_position".into(),
            "--out".into(),
            d("sim2"),
        ],
        vec![
            "estimate".into(),
            d("sim/scenario.toml"),
            "--imu".into(),
            d("sim/imu.csv"),
            "--fixes".into(),
            d("sim/fixes.csv"),
            "--out".into(),
            d("est"),
        ],
        vec![
            "montecarlo".into(),
            small.into(),
            "--calibration".into(),
            "baseball_stitch".into(),
            "--runs".into(),
            "2".into(),
            "--out".into(),
            d("mc"),
        ],
        vec![
            "montecarlo".into(),
            small.into(),
            "--calibration".into(),
            "baseball_stitch".into(),
            "--runs".into(),
            "2".into(),
            "--json".into(),
            "--out".into(),
            d("mc2"),
        ],
    ];
    for args in &commands {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, stderr) = run_with_closed_stdout(&args);
        assert!(
            code == Some(0) && stderr.is_empty(),
            "{args:?}: exit {code:?}, stderr: {stderr}"
        );
    }
    // The work was done before the printing.
    for f in ["s1/summary.json", "s2/summary.json", "s1/report.html"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    assert!(dir.path().join("est/estimate.json").exists());
    assert!(dir
        .path()
        .join("mc/montecarlo_baseball_stitch.json")
        .exists());
    assert!(dir.path().join("sim2/truth.json").exists());
}

/// `--out` under a file: exit 2 naming `--out`, before any work (no output, no files).
#[test]
fn an_unusable_out_fails_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let small = write(dir.path(), "small.toml", SMALL);
    let afile = write(dir.path(), "afile", "");
    let bad = afile.join("x");
    slewcal()
        .args([
            "simulate",
            small.to_str().unwrap(),
            "--calibration",
            "baseball_stitch",
        ])
        .arg("--out")
        .arg(dir.path().join("sim"))
        .assert()
        .success();
    let sim = dir.path().join("sim");
    let cases: Vec<Vec<String>> = vec![
        vec!["study".into()],
        vec![
            "montecarlo".into(),
            "--calibration".into(),
            "baseball_stitch".into(),
            "--runs".into(),
            "200".into(),
        ],
        vec![
            "simulate".into(),
            "--calibration".into(),
            "baseball_stitch".into(),
        ],
        vec![
            "estimate".into(),
            sim.join("scenario.toml").display().to_string(),
            "--imu".into(),
            sim.join("imu.csv").display().to_string(),
            "--fixes".into(),
            sim.join("fixes.csv").display().to_string(),
        ],
    ];
    for args in cases {
        let out = slewcal()
            .args(&args)
            .arg("--out")
            .arg(&bad)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("invalid argument --out") && stderr.contains("afile"),
            "{args:?}: {stderr}"
        );
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    // `report DIR` whose figures/ cannot be made: exit 2 naming DIR, the report untouched.
    slewcal()
        .arg("study")
        .arg(&small)
        .arg("--out")
        .arg(dir.path().join("s"))
        .assert()
        .success();
    let s = dir.path().join("s");
    fs::remove_dir_all(s.join("figures")).unwrap();
    fs::write(s.join("figures"), "").unwrap();
    let before = fs::read(s.join("report.html")).unwrap();
    let out = slewcal().arg("report").arg(&s).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("invalid argument DIR"), "{stderr}");
    assert_eq!(fs::read(s.join("report.html")).unwrap(), before);
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn no_temporaries(dir: &Path) {
    for p in files_under(dir) {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            !name.starts_with('.') && !name.ends_with(".tmp"),
            "temporary file left: {}",
            p.display()
        );
    }
}

/// A complete study leaves no temporary file and writes summary.json after every other file;
/// a study that fails part-way leaves no summary.json (not even an old one), so the directory
/// does not look complete.
#[test]
fn files_are_written_atomically_and_summary_last() {
    let dir = tempfile::tempdir().unwrap();
    let small = write(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("s");
    slewcal()
        .arg("study")
        .arg(&small)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    no_temporaries(&out);
    let mtime = |p: &Path| fs::metadata(p).unwrap().modified().unwrap();
    let summary = mtime(&out.join("summary.json"));
    let files = files_under(&out);
    assert!(files.len() > 10, "{files:?}");
    for p in &files {
        assert!(
            mtime(p) <= summary,
            "{} is newer than summary.json",
            p.display()
        );
    }

    // Again into the same directory, with figures/ a file: the figures cannot be written
    // after the CSVs were. The old summary.json is gone, the CSVs are complete files.
    fs::remove_dir_all(out.join("figures")).unwrap();
    fs::write(out.join("figures"), "").unwrap();
    let run = slewcal()
        .arg("study")
        .arg(&small)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("figures"), "{stderr}");
    assert!(!out.join("summary.json").exists());
    let sigma = fs::read_to_string(out.join("sigma_baseball_stitch.csv")).unwrap();
    assert!(sigma.ends_with('\n') && sigma.lines().count() > 10);
    no_temporaries(&out);

    // simulate: every file complete, nothing temporary.
    slewcal()
        .args([
            "simulate",
            small.to_str().unwrap(),
            "--calibration",
            "six_position",
        ])
        .arg("--out")
        .arg(dir.path().join("sim"))
        .assert()
        .success();
    no_temporaries(&dir.path().join("sim"));
}

/// Zero fixes: exit 2 naming the keys that make the calibration empty.
#[test]
fn a_scenario_without_fixes_exits_2_naming_its_keys() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "slow.toml",
        "[centrifuge]\narm_rate_rad_s = 0.01\n",
    );
    let out = slewcal()
        .arg("study")
        .arg(&p)
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    for k in [
        "calibration.duration_s",
        "centrifuge.arm_rate_rad_s",
        "centrifuge.fixes_per_revolution",
    ] {
        assert!(stderr.contains(k), "{k}: {stderr}");
    }
    assert!(out.stdout.is_empty());
    assert_no_float_noise(&stderr);
}

/// Every numeric key, set to 1e300 (or 1e9 for the integer keys): exit 2, naming the key and
/// its allowed range, never a numerical failure.
#[test]
fn every_numeric_key_has_an_upper_bound() {
    let dir = tempfile::tempdir().unwrap();
    let integer = [
        "centrifuge.fixes_per_revolution",
        "mission.covector_gauss_points",
        "optimal_slew.levels",
        "optimized_slew.random_starts",
        "optimized_slew.seed",
        "optimized_slew.max_iters",
        "optimized_slew.reorientations",
        "optimized_slew.time_rounds",
        "table_design.max_turns",
        "table_design.max_sweeps",
        "table_design.random_starts",
        "table_design.seed",
        "table_design.polish_sweeps",
        "handheld.threshold_multiple_min",
        "handheld.threshold_multiple_max",
        "handheld.orientations",
        "handheld.seed",
    ];
    for (full, b) in slewcal::scenario::Scenario::default().numeric_ranges() {
        let (section, key) = full.split_once('.').unwrap();
        let value = if integer.contains(&full.as_str()) {
            "1000000000".to_string()
        } else if b.each {
            "[[1e300, 0.0, 0.0]]".to_string()
        } else {
            "1e300".to_string()
        };
        let value = if b.each && !full.ends_with("orientations_rpy_deg") {
            "[1e300, 0.0, 0.0]".to_string()
        } else {
            value
        };
        let p = write(
            dir.path(),
            "big.toml",
            &format!("[{section}]\n{key} = {value}\n"),
        );
        let out = slewcal()
            .arg("study")
            .arg(&p)
            .arg("--out")
            .arg(dir.path().join("o"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{full}: {stderr}");
        assert!(
            stderr.contains(&format!("`{full}")) && stderr.contains(&b.text(key)),
            "{full}: {stderr}"
        );
        assert_no_float_noise(&stderr);
    }
}

/// The issue's `range_m = 1.9e7`: within the reachable interval the message gave, so it is
/// solved (the scan had stepped over the branch's maximum).
#[test]
fn a_range_near_the_maximum_is_solved() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "far.toml",
        "[study]\nmissions = [\"stabilized\"]\ncovectors = [\"fixed_time\"]\n\
         [mission]\nrange_m = 1.9e7\n",
    );
    let out = slewcal()
        .arg("mission")
        .arg(&p)
        .arg("--json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let range = v[0]["range_m"].as_f64().unwrap();
    assert!((range - 1.9e7).abs() <= 0.1, "{range}");
    // Beyond the maximum: the message's interval excludes the request.
    let p = write(
        dir.path(),
        "far.toml",
        "[study]\nmissions = [\"stabilized\"]\ncovectors = [\"fixed_time\"]\n\
         [mission]\nrange_m = 1.999e7\n",
    );
    let out = slewcal().arg("mission").arg(&p).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let max: f64 = stderr
        .split(" … ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no interval in: {stderr}"));
    assert!(max < 1.999e7, "{stderr}");
}

/// Messages name what the user gave, in the user's terms.
#[test]
fn messages_name_flags_keys_lines_and_columns() {
    let dir = tempfile::tempdir().unwrap();
    // A mission the scenario does not list: the flag and the listed missions, no `Some(..)`.
    let out = slewcal()
        .args([
            "observe",
            "--calibration",
            "optimal_slew",
            "--mission",
            "slewng",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("invalid argument --mission = \"slewng\"")
            && stderr.contains("slewing, stabilized")
            && !stderr.contains("Some(")
            && !stderr.contains("scenario key"),
        "{stderr}"
    );
    // The library names the argument, not the flag, and does not call it a scenario key.
    let config = slewcal::sim::montecarlo::MonteCarloConfig {
        runs: 0,
        ..Default::default()
    };
    let e = slewcal::study::montecarlo::run_montecarlo(
        &slewcal::scenario::Scenario::default(),
        "baseball_stitch",
        None,
        &config,
        &slewcal::progress::go_on,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("runs") && !e.contains("--") && !e.contains("scenario key"),
        "{e}"
    );
    let e = slewcal::study::designed_mission(&[], Some("slewng"))
        .unwrap_err()
        .to_string();
    assert!(!e.contains("--") && !e.contains("Some("), "{e}");

    // A missing replay file names replay.file and the path.
    let p = write(
        dir.path(),
        "replay.toml",
        "[study]\ncalibrations = [\"replay\"]\n[replay]\nfile = \"nowhere.csv\"\n",
    );
    let out = slewcal().arg("study").arg(&p).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("replay.file") && stderr.contains("nowhere.csv"),
        "{stderr}"
    );
    assert!(!stderr.contains("cannot read scenario file"), "{stderr}");

    // report with a garbled CSV names the file, the line and the column.
    let small = write(dir.path(), "small.toml", SMALL);
    let s = dir.path().join("s");
    slewcal()
        .arg("study")
        .arg(&small)
        .arg("--out")
        .arg(&s)
        .assert()
        .success();
    let csv = s.join("sigma_six_position.csv");
    let text = fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    fields[3] = "1.0e-3x".into();
    lines[2] = fields.join(",");
    fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let out = slewcal().arg("report").arg(&s).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("sigma_six_position.csv")
            && stderr.contains("line 3, column 4")
            && stderr.contains("`position_z`"),
        "{stderr}"
    );
}

/// Simulate a noise-free record of `calibration` (with instrument errors drawn, seed 4).
fn noise_free(dir: &Path, scenario: &str, calibration: &str) -> PathBuf {
    let p = write(dir, "input.toml", scenario);
    let sim = dir.join("sim");
    slewcal()
        .arg("simulate")
        .arg(&p)
        .args([
            "--calibration",
            calibration,
            "--seed",
            "4",
            "--no-noise",
            "--out",
        ])
        .arg(&sim)
        .assert()
        .success();
    sim
}

fn estimate_json(sim: &Path, imu: &Path, extra: &[&str], out: &Path) -> (Value, String) {
    super::imu_formats::estimate_exiting(sim, imu, extra, out, &[0])
}

/// Drop samples from a noise-free record (for increments, merging each dropped increment
/// into the next row, which then covers the whole gap as the format says): refused by
/// default, naming the line and `--max-gap-s`; bridged with it, counted, and the estimate
/// stays within a small fraction of its 1σ of the full record's.
#[test]
fn max_gap_s_bridges_dropped_samples() {
    for format in ["rates", "increments"] {
        let dir = tempfile::tempdir().unwrap();
        let sim = noise_free(
            dir.path(),
            &format!("[sensor]\nformat = \"{format}\"\n"),
            "baseball_stitch",
        );
        let text = fs::read_to_string(sim.join("imu.csv")).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        // Drop 2 samples at 6 places (0.03 s gaps at 100 Hz), and 1 at 4 more.
        let mut drop: Vec<usize> = Vec::new();
        for k in 0..6 {
            let at = 250 + 450 * k;
            drop.extend([at, at + 1]);
        }
        for k in 0..4 {
            drop.push(437 + 600 * k);
        }
        let mut kept: Vec<String> = Vec::new();
        let mut carry = [0.0f64; 6];
        for (i, l) in lines.iter().enumerate() {
            if i == 0 {
                kept.push(l.to_string());
                continue;
            }
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            if drop.contains(&i) {
                for c in 0..6 {
                    carry[c] += v[c + 1];
                }
                continue;
            }
            if format == "increments" {
                let mut w = v.clone();
                for c in 0..6 {
                    w[c + 1] += carry[c];
                }
                carry = [0.0; 6];
                kept.push(
                    w.iter()
                        .map(|x| format!("{x:?}"))
                        .collect::<Vec<_>>()
                        .join(","),
                );
            } else {
                kept.push(l.to_string());
            }
        }
        let gapped = write(dir.path(), "gapped.csv", &(kept.join("\n") + "\n"));

        // Refused by default, with the hint.
        let out = slewcal()
            .arg("estimate")
            .arg(sim.join("scenario.toml"))
            .arg("--imu")
            .arg(&gapped)
            .arg("--fixes")
            .arg(sim.join("fixes.csv"))
            .arg("--out")
            .arg(dir.path().join("e0"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains("line 251, column 1") && stderr.contains("--max-gap-s"),
            "{stderr}"
        );
        assert_no_float_noise(&stderr);

        let (full, _) = estimate_json(&sim, &sim.join("imu.csv"), &[], &dir.path().join("e1"));
        let (bridged, stdout) = estimate_json(
            &sim,
            &gapped,
            &["--max-gap-s", "0.05"],
            &dir.path().join("e2"),
        );
        assert_eq!(full["gaps_bridged"], 0);
        assert_eq!(bridged["gaps_bridged"], 10, "{format}");
        assert!(stdout.contains("10 gaps bridged"), "{stdout}");
        for (f, b) in full["states"]
            .as_array()
            .unwrap()
            .iter()
            .zip(bridged["states"].as_array().unwrap())
        {
            let d = (f["estimate"].as_f64().unwrap() - b["estimate"].as_f64().unwrap()).abs();
            let sigma = f["sigma"].as_f64().unwrap();
            assert!(
                d <= 0.01 * sigma,
                "{format} {}: bridged estimate off by {:.3}σ",
                f["name"],
                d / sigma
            );
        }
        let rf = full["residual_rms_m"].as_f64().unwrap();
        let rb = bridged["residual_rms_m"].as_f64().unwrap();
        assert!(
            rb <= 2.0 * rf + 1e-6,
            "{format}: residuals {rb} against {rf}"
        );
        // A gap longer than allowed is still refused.
        let out = slewcal()
            .arg("estimate")
            .arg(sim.join("scenario.toml"))
            .arg("--imu")
            .arg(&gapped)
            .arg("--fixes")
            .arg(sim.join("fixes.csv"))
            .args(["--max-gap-s", "0.025", "--out"])
            .arg(dir.path().join("e3"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains("bridged up to 0.025 s"), "{stderr}");
        // A bad --max-gap-s value.
        let out = slewcal()
            .arg("estimate")
            .arg(sim.join("scenario.toml"))
            .arg("--imu")
            .arg(&gapped)
            .arg("--fixes")
            .arg(sim.join("fixes.csv"))
            .args(["--max-gap-s=-1", "--out"])
            .arg(dir.path().join("e4"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains("--max-gap-s"));
    }
}

/// A repeated IMU time stamp (equal times, not only decreasing ones): exit 2 naming the line
/// and the column, before the filter runs.
#[test]
fn a_repeated_imu_time_exits_2_naming_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let sim = noise_free(dir.path(), "", "six_position");
    let text = fs::read_to_string(sim.join("imu.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let t = lines[40].split_once(',').unwrap().0.to_string();
    let rest = lines[41].split_once(',').unwrap().1.to_string();
    lines[41] = format!("{t},{rest}");
    let imu = write(dir.path(), "dup.csv", &(lines.join("\n") + "\n"));
    let out = slewcal()
        .arg("estimate")
        .arg(sim.join("scenario.toml"))
        .arg("--imu")
        .arg(&imu)
        .arg("--fixes")
        .arg(sim.join("fixes.csv"))
        .arg("--out")
        .arg(dir.path().join("e"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("line 42, column 1 (`time_s`)") && stderr.contains("repeats"),
        "{stderr}"
    );
    assert_no_float_noise(&stderr);
}
