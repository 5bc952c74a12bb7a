//! Times of the report, measured in this run (no thresholds): the default study with its
//! report (`slewcal study --out DIR`, end to end), and the figures and report alone
//! (`slewcal report DIR` on that study: read the files back, draw every SVG and PNG, write
//! them and report.html). Each is run `RUNS` times; the best and the median are printed.
//!
//! `cargo bench -p slewcal-cli --bench report` (Cargo builds the release binary with it).

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

const RUNS: usize = 7;

/// The CLI binary Cargo built for this bench.
fn slewcal() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_slewcal"))
}

fn time(mut f: impl FnMut()) -> (Duration, Duration) {
    let mut t: Vec<Duration> = (0..RUNS)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed()
        })
        .collect();
    t.sort();
    (t[0], t[RUNS / 2])
}

fn run(args: &[&std::ffi::OsStr]) {
    let o = Command::new(slewcal())
        .args(args)
        .output()
        .expect("run slewcal");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn main() {
    let bin = slewcal();
    assert!(bin.is_file(), "{} missing", bin.display());
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("out");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("slewcal report timings, {cores} cores, best and median of {RUNS} runs");
    let (best, median) = time(|| {
        run(&[
            "--quiet".as_ref(),
            "study".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
    });
    let figures = std::fs::read_dir(out.join("figures"))
        .map(|d| d.count())
        .unwrap_or(0);
    println!(
        "default study with report:         best {:>7.3} s, median {:>7.3} s",
        best.as_secs_f64(),
        median.as_secs_f64()
    );
    let (best, median) = time(|| run(&["--quiet".as_ref(), "report".as_ref(), out.as_os_str()]));
    println!(
        "figures ({figures} files) and report alone: best {:>7.3} s, median {:>7.3} s",
        best.as_secs_f64(),
        median.as_secs_f64()
    );
}
