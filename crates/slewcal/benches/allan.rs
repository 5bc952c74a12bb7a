//! `slewcal allan`'s speed and memory on a record at rest of 10 h at 200 Hz (7.2e6 samples ×
//! 6 channels), side by side with allantools' `oadev` on the same τ grid:
//! * reading: `noise::read_rest_record` streaming a generated increments file (rows made as
//!   they are read, so no file is written; the time includes making the text);
//! * the analysis: `noise::allan_analysis` (the overlapping Allan deviation of the six
//!   channels on the τ grid, the EDF intervals and the terms' fits), and its Allan sums alone;
//! * allantools: `allantools.oadev(phase, rate, data_type="phase", taus=τ grid)` on each of six
//!   channels of the same length, in Python (`$SLEWCAL_PYTHON`, default `python3`, with numpy
//!   and allantools; the comparison is skipped, and says so, without them);
//! * peak heap (a counting global allocator) over reading and analysis, per sample.
//!
//! Targets (issue 24): the analysis ≤ 1 s on 2 cores, ≥ 20× allantools, ≤ 60 bytes per sample.
//! Run: `cargo bench -p slewcal --bench allan` (`-- --test`: a 3-minute record, a smoke run).

use slewcal::noise::{allan_analysis, read_rest_record};
use slewcal::progress::go_on;
use std::alloc::{GlobalAlloc, Layout, System};
use std::io::{BufReader, Read};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

struct Counting;
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(n: usize) {
    let now = CURRENT.fetch_add(n, Ordering::Relaxed) + n;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        grew(l.size());
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        // Counted as the new block and the old one together, as a copying realloc holds both.
        grew(n);
        let q = System.realloc(p, l, n);
        CURRENT.fetch_sub(l.size(), Ordering::Relaxed);
        q
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const RATE_HZ: f64 = 200.0;

/// The text of an increments file of `n` rows at rest at 200 Hz (Earth rate, gravity and
/// uniform white noise), produced as it is read.
struct Rows {
    n: usize,
    k: usize,
    state: u64,
    line: Vec<u8>,
    pos: usize,
}

impl Rows {
    fn uniform(&mut self) -> f64 {
        self.state ^= self.state << 13;
        self.state ^= self.state >> 7;
        self.state ^= self.state << 17;
        (self.state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

impl Read for Rows {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        use std::io::Write;
        if self.pos == self.line.len() {
            self.line.clear();
            self.pos = 0;
            if self.k == 0 {
                self.line
                    .extend_from_slice(slewcal::sim::recorded::IMU_INCREMENTS_HEADER.as_bytes());
                self.line.push(b'\n');
            } else if self.k <= self.n {
                let h = 1.0 / RATE_HZ;
                let t = (self.k - 1) as f64 * h;
                let mean = [0.0, 4.9e-5, 5.4e-5, 0.1, -0.2, 9.8];
                let amp = [1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2];
                write!(self.line, "{t:?}").expect("in memory");
                for (m, a) in mean.iter().zip(amp) {
                    let v = (m + a * self.uniform()) * h;
                    write!(self.line, ",{v:?}").expect("in memory");
                }
                self.line.push(b'\n');
            } else {
                return Ok(0);
            }
            self.k += 1;
        }
        let m = out.len().min(self.line.len() - self.pos);
        out[..m].copy_from_slice(&self.line[self.pos..self.pos + m]);
        self.pos += m;
        Ok(m)
    }
}

/// allantools' time (s) for `oadev` on six channels of `n` phase points at averaging factors
/// `ms`, or why it could not run.
fn allantools_s(n: usize, ms: &[usize]) -> Result<f64, String> {
    let python = std::env::var("SLEWCAL_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = format!(
        "import time, numpy as np, allantools\n\
         rate = {RATE_HZ}\n\
         taus = np.array({ms:?}) / rate\n\
         rng = np.random.default_rng(1)\n\
         total = 0.0\n\
         for c in range(6):\n\
         \x20   x = np.cumsum(rng.uniform(-0.5, 0.5, {n}))\n\
         \x20   t = time.perf_counter()\n\
         \x20   allantools.oadev(x, rate=rate, data_type='phase', taus=taus)\n\
         \x20   total += time.perf_counter() - t\n\
         print(total)\n"
    );
    let out = std::process::Command::new(&python)
        .args(["-c", &script])
        .output()
        .map_err(|e| format!("{python}: {e}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "{python} with numpy and allantools: {}",
            err.lines().last().unwrap_or("failed")
        ));
    }
    String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .map_err(|e| format!("{python}'s output: {e}"))
}

fn main() {
    let quick = std::env::args().any(|a| a == "--test");
    let n = if quick { 36_000 } else { 10 * 3600 * 200 };
    let reader = BufReader::with_capacity(
        1 << 16,
        Rows {
            n,
            k: 0,
            state: 0x2545_F491_4F6C_DD1D,
            line: Vec::new(),
            pos: 0,
        },
    );
    let base = CURRENT.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let t = Instant::now();
    let record = read_rest_record(reader, &go_on).expect("a valid record");
    let read_s = t.elapsed().as_secs_f64();
    let kept = CURRENT.load(Ordering::Relaxed) - base;
    let mut analysis_s = Vec::new();
    let mut analysis = None;
    for _ in 0..if quick { 1 } else { 3 } {
        let t = Instant::now();
        analysis = Some(allan_analysis(&record, &go_on).expect("not stopped"));
        analysis_s.push(t.elapsed().as_secs_f64());
    }
    let peak = PEAK.load(Ordering::Relaxed) - base;
    let analysis = analysis.expect("one run");
    analysis_s.sort_by(f64::total_cmp);
    let analysis_s = analysis_s[analysis_s.len() / 2];
    let ms = analysis.averaging_factors.clone();
    let t = Instant::now();
    {
        use rayon::prelude::*;
        let _: Vec<Vec<f64>> = record
            .phase
            .par_iter()
            .map(|x| slewcal::noise::adev::second_difference_sums(x, &ms, &go_on).unwrap())
            .collect();
    }
    let sums_s = t.elapsed().as_secs_f64();
    println!(
        "slewcal allan on {n} increments × 6 channels at {RATE_HZ} Hz ({:.1} h), {} τ from {} s \
         to {} s, {} threads:",
        n as f64 / RATE_HZ / 3600.0,
        ms.len(),
        analysis.tau_s[0],
        analysis.tau_s[ms.len() - 1],
        rayon::current_num_threads()
    );
    println!("  reading (streaming, text made on the fly) {read_s:8.3} s");
    println!(
        "  analysis (ADEV + intervals + fits)        {analysis_s:8.3} s   (target ≤ 1 s; median of {})",
        if quick { 1 } else { 3 }
    );
    println!("  of which the Allan sums                   {sums_s:8.3} s");
    println!(
        "  peak heap over reading and analysis {:.1} MB = {:.1} bytes per sample (target ≤ 60); the record keeps {:.1}",
        peak as f64 / 1e6,
        peak as f64 / n as f64,
        kept as f64 / n as f64
    );
    match allantools_s(n, &ms) {
        Ok(py_s) => println!(
            "  allantools.oadev, 6 channels, same τ grid {py_s:8.3} s   ratio {:.1}× the analysis, {:.1}× the sums (target ≥ 20×)",
            py_s / analysis_s,
            py_s / sums_s
        ),
        Err(why) => println!("  allantools: not run ({why})"),
    }
}
