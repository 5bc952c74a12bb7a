//! Memory of reading a recorded IMU file: the peak of the heap (a counting global allocator)
//! while `read_imu_csv` streams a generated file of N rate rows at 1 kHz, per sample, and
//! what the record keeps. Run: `cargo bench -p slewcal --bench imu_memory [-- N]` (default
//! N = 3 600 000, one hour at 1 kHz). The rows are generated on the fly, so no file is written.

use slewcal::recorded::{read_imu_csv, ImuReadOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::io::{BufReader, Read};
use std::sync::atomic::{AtomicUsize, Ordering};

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

/// The text of an IMU rates file of `n` rows at 1 kHz, produced as it is read.
struct Rows {
    n: usize,
    k: usize,
    line: Vec<u8>,
    pos: usize,
}

impl Read for Rows {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.pos == self.line.len() {
            self.line.clear();
            self.pos = 0;
            if self.k == 0 {
                self.line
                    .extend_from_slice(slewcal::recorded::IMU_RATES_HEADER.as_bytes());
                self.line.push(b'\n');
            } else if self.k <= self.n {
                let t = (self.k - 1) as f64 * 1e-3;
                let line = format!(
                    "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
                    0.8 * t.sin(),
                    -1.6 * t.cos(),
                    1.234567e-4,
                    -67.59999812 + 1e-3 * t.sin(),
                    0.123456789,
                    -9.80412345
                );
                self.line.extend_from_slice(line.as_bytes());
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

fn main() {
    let n: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(3_600_000);
    let reader = BufReader::new(Rows {
        n,
        k: 0,
        line: Vec::new(),
        pos: 0,
    });
    let base = CURRENT.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let (rec, report) = read_imu_csv(reader, &ImuReadOptions::default()).expect("a valid file");
    let peak = PEAK.load(Ordering::Relaxed) - base;
    let kept = CURRENT.load(Ordering::Relaxed) - base;
    assert_eq!(rec.times_s.len(), n);
    println!(
        "read_imu_csv, {n} rate rows at 1 kHz ({:.0} s, median interval {} s):",
        n as f64 * 1e-3,
        slewcal::recorded::short_number(report.median_interval_s)
    );
    println!(
        "  peak heap while reading {:.1} MB = {:.1} bytes per sample (target ≤ 150)",
        peak as f64 / 1e6,
        peak as f64 / n as f64
    );
    println!(
        "  the record keeps        {:.1} MB = {:.1} bytes per sample",
        kept as f64 / 1e6,
        kept as f64 / n as f64
    );
    drop(rec);
}
