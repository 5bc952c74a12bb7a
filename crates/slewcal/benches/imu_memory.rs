//! Memory of a recorded IMU file of N samples at 1 kHz, per sample, by a counting global
//! allocator:
//! * reading it: the peak of the heap while `read_imu_csv` streams a generated file of rate
//!   rows (generated on the fly, so no file is written), and what the record keeps;
//! * reading a ROS 2 bag in MCAP of the same N samples (`sensor_msgs/msg/Imu` in CDR, written
//!   first to a temporary file by the `mcap` crate's writer, zstd chunks): the peak of the heap
//!   while `read_imu_file` streams it, and what the record keeps;
//! * estimating from it: the peak of the heap while `estimate` runs on a simulated record of
//!   the baseball stitch (rates and increments), the record itself included.
//!
//! Run: `cargo bench -p slewcal --bench imu_memory [-- N]` (default N = 3 600 000, one hour at
//! 1 kHz; the target is ≤ 150 bytes per sample).

use slewcal::sim::recorded::{read_imu_csv, ImuReadOptions};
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
                    .extend_from_slice(slewcal::sim::recorded::IMU_RATES_HEADER.as_bytes());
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
        slewcal::sim::recorded::short_number(report.median_interval_s)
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
    mcap_memory(n);
    estimate_memory(n);
}

/// A ROS 2 `sensor_msgs/msg/Imu` in little-endian CDR (encapsulation header, header with a
/// 4-byte frame_id, orientation and covariances zero, the rates and forces).
fn cdr_imu(ns: i64, v: [f64; 6]) -> Vec<u8> {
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

/// The heap's peak while `read_imu_file` reads an MCAP bag of `n` IMU messages at 1 kHz.
fn mcap_memory(n: usize) {
    use slewcal::sim::imu_file::{read_imu_file, ImuFileOptions};
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = dir.path().join("imu.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&path).expect("a file"));
        let mut w = mcap::Writer::new(file).expect("a writer");
        let schema = w
            .add_schema("sensor_msgs/msg/Imu", "ros2msg", b"")
            .expect("a schema");
        let ch = w
            .add_channel(schema, "/imu", "cdr", &Default::default())
            .expect("a channel");
        for k in 0..n {
            let ns = k as i64 * 1_000_000;
            let t = k as f64 * 1e-3;
            let v = [
                0.8 * t.sin(),
                -1.6 * t.cos(),
                1.234567e-4,
                -67.59999812 + 1e-3 * t.sin(),
                0.123456789,
                -9.80412345,
            ];
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k as u32,
                log_time: ns as u64,
                publish_time: ns as u64,
            };
            w.write_to_known_channel(&header, &cdr_imu(ns, v))
                .expect("a message");
        }
        w.finish().expect("the summary");
    }
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let base = CURRENT.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let started = std::time::Instant::now();
    let (rec, _) = read_imu_file(&path, &ImuFileOptions::default()).expect("a valid bag");
    let took = started.elapsed().as_secs_f64();
    let peak = PEAK.load(Ordering::Relaxed) - base;
    let kept = CURRENT.load(Ordering::Relaxed) - base;
    assert_eq!(rec.times_s.len(), n);
    println!(
        "read_imu_file, a ROS 2 bag in MCAP of {n} sensor_msgs/msg/Imu at 1 kHz ({:.1} MB on disk, read in {took:.2} s):",
        size as f64 / 1e6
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
}

/// The heap's peak while `estimate` runs on a simulated record of `n` samples at 1 kHz, per
/// sample, with the record.
fn estimate_memory(n: usize) {
    use slewcal::scenario::Scenario;
    use slewcal::sim::recorded::ImuFormat;
    let mut scenario = Scenario::default();
    scenario.calibration.duration_s = (n - 1) as f64 * 1e-3;
    scenario.sensor.rate_hz = 1000.0;
    let system = scenario.system().unwrap();
    let profile = scenario.profile("baseball_stitch", &system).unwrap();
    let zero = nalgebra::DVector::zeros(system.model.layout().dim());
    for format in [ImuFormat::Rates, ImuFormat::Increments] {
        let base = CURRENT.load(Ordering::Relaxed);
        PEAK.store(base, Ordering::Relaxed);
        let opts = slewcal::sim::sensor::SimOptions {
            rate_hz: 1000.0,
            format,
            noise: false,
            instrument: slewcal::sim::instrument_noise::InstrumentNoise::NONE,
        };
        let data = slewcal::sim::sensor::simulate(
            &system,
            profile.as_ref(),
            scenario.calibration.duration_s,
            &zero,
            &opts,
            &mut slewcal::sim::sensor::run_rng(1, 0),
        );
        let record = CURRENT.load(Ordering::Relaxed) - base;
        PEAK.store(CURRENT.load(Ordering::Relaxed), Ordering::Relaxed);
        let est = slewcal::sim::estimate::estimate(&system, profile.as_ref(), &data, None).unwrap();
        let peak = PEAK.load(Ordering::Relaxed) - base;
        let samples = data.imu.times_s.len();
        println!(
            "estimate, {samples} {} samples, {} fixes ({} steps): peak heap {:.1} MB = {:.1} bytes per sample with the record ({:.1} of them the record; target ≤ 150)",
            format.as_str(),
            data.fixes.len(),
            est.n_steps,
            peak as f64 / 1e6,
            peak as f64 / samples as f64,
            record as f64 / samples as f64
        );
    }
}
