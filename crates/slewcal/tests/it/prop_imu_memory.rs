//! Reading a recorded IMU file streams it: the heap's peak while `read_imu_csv` reads N rows
//! (generated as they are read; no file) stays within 150 bytes per sample, the budget that
//! lets a one-hour 1 kHz recording (3.6e6 rows) fit in 540 MB. The test binary's counting
//! allocator ([`crate::alloc_count`]) measures it on this test's thread; a copying `realloc`
//! is counted as holding both blocks. `cargo bench -p slewcal
//! --bench imu_memory` reports the figure for 3.6e6 rows.

use crate::alloc_count::Counting;
use slewcal::sim::recorded::{read_imu_csv, ImuReadOptions};
use std::io::{BufReader, Read};

/// An IMU increments file of `n` rows at 1 kHz, produced as it is read.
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
                    .extend_from_slice(slewcal::sim::recorded::IMU_INCREMENTS_HEADER.as_bytes());
                self.line.push(b'\n');
            } else if self.k <= self.n {
                let t = (self.k - 1) as f64 * 1e-3;
                let line = format!(
                    "{t:?},{:?},-0.0016,1.2e-7,-0.0676,{:?},-0.0098\n",
                    8e-4 * t.sin(),
                    1e-4 * t.cos()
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

/// The allocator counts this test's thread alone ([`crate::alloc_count`]).
#[test]
fn prop_imu_reading_holds_at_most_150_bytes_per_sample() {
    // Just past a power of two, where growing vectors hold the most slack.
    let n = (1 << 17) + 1;
    let reader = BufReader::new(Rows {
        n,
        k: 0,
        line: Vec::new(),
        pos: 0,
    });
    let counting = Counting::start();
    let (rec, _) = read_imu_csv(reader, &ImuReadOptions::default()).unwrap();
    let peak = counting.peak_bytes() as f64 / n as f64;
    let kept = counting.current_bytes() as f64 / n as f64;
    drop(counting);
    assert_eq!(rec.times_s.len(), n);
    assert!(peak <= 150.0, "peak {peak:.1} bytes per sample");
    // The record itself: a time and six readings, 56 bytes.
    assert!(kept <= 57.0, "kept {kept:.1} bytes per sample");
}

/// A ROS 2 bag in MCAP streams as the CSV does: the heap's peak while `read_imu_file` reads
/// N messages (written by the `mcap` crate's writer, zstd chunks) stays within the same 150
/// bytes per sample; what it holds besides the record is one chunk and the reader's buffers.
/// `cargo bench -p slewcal --bench imu_memory` reports the figure for a 1 h, 1 kHz bag.
#[test]
fn prop_mcap_reading_holds_at_most_150_bytes_per_sample() {
    use crate::xval_imu_formats::{samples, write_mcap};
    use slewcal::sim::imu_file::{read_imu_file, ImuFileOptions};
    let n = (1 << 17) + 1;
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("imu.mcap");
    // 1 kHz stamps: samples() is 100 Hz, so stretch its stamps by 1/10.
    let s: Vec<_> = samples(n, 0)
        .into_iter()
        .map(|(ns, v)| (ns / 10, v))
        .collect();
    write_mcap(&bag, "/imu", &s, 0, None);
    drop(s);
    let counting = Counting::start();
    let (rec, report) = read_imu_file(&bag, &ImuFileOptions::default()).unwrap();
    let peak = counting.peak_bytes() as f64 / n as f64;
    let kept = counting.current_bytes() as f64 / n as f64;
    drop(counting);
    assert_eq!(rec.times_s.len(), n);
    assert_eq!(report.file_format, "mcap_ros2");
    assert!(peak <= 150.0, "peak {peak:.1} bytes per sample");
    assert!(kept <= 57.0, "kept {kept:.1} bytes per sample");
}
