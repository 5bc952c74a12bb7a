//! IMU samples as every reader of a recorded IMU log holds them ([`ImuRecord`]: times in s,
//! six readings in the platform frame P), how they are read ([`ImuReadOptions`], and for the
//! logs of other tools [`TimeZero`] and [`CountsScale`]), what reading found
//! ([`ImuReadReport`]), and the one place that checks them as they arrive, whatever the file
//! (`SampleSink`, crate-internal): finite and plausible values ([`MAX_ABS_RATE_RAD_S`],
//! [`MAX_ABS_SPECIFIC_FORCE_M_S2`]), times that increase, exact duplicates (same stamp, same
//! six readings) dropped and counted, and at the end the gaps (an interval longer than 1.5
//! median intervals) against [`ImuReadOptions::max_gap_s`].
//!
//! The only arithmetic: raw counts become readings as `u = scale · (count − offset)`
//! ([`CountsScale`]); an integer stamp in ns becomes seconds by one correctly rounded division
//! (`ns / 1e9`, exact for |ns| < 2⁵³, so the same stamp gives the same `f64` from every file).
//! The samples are stored as plain `f64` (56 bytes per sample).

use super::csv::{short_number, GAP_MESSAGE, MAX_ABS_TIME_S};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Largest |gyro rate| per axis (rad/s); an increment may turn at most this rate times its
/// interval.
pub const MAX_ABS_RATE_RAD_S: f64 = 1e4;
/// Largest |specific force| per axis (m/s², about 100 000 g); an increment may hold at most
/// this times its interval.
pub const MAX_ABS_SPECIFIC_FORCE_M_S2: f64 = 1e6;

/// What the IMU rows hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ImuFormat {
    /// Rates sampled at the row's time: ω (rad/s), f (m/s²).
    Rates,
    /// Integrals over the interval ending at the row's time: Δθ (rad), Δv (m/s).
    Increments,
}

/// The IMU samples of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuRecord {
    pub format: ImuFormat,
    /// Sample times (s), increasing.
    pub times_s: Vec<f64>,
    /// Gyro: ω (rad/s) or Δθ (rad), per row.
    pub gyro: Vec<Vector3<f64>>,
    /// Accelerometer: f (m/s²) or Δv (m/s), per row.
    pub accel: Vec<Vector3<f64>>,
}

impl ImuRecord {
    /// Start and end time of the samples.
    pub fn span_s(&self) -> (f64, f64) {
        (
            self.times_s.first().copied().unwrap_or(0.0),
            self.times_s.last().copied().unwrap_or(0.0),
        )
    }
}

/// How an IMU file is read.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuReadOptions {
    /// The longest gap (an interval longer than 1.5 median intervals) that is accepted (s);
    /// the estimator integrates across it as across any interval (the readings are
    /// interpolated over the neighbouring samples). 0, the default: every gap is an error.
    max_gap_s: f64,
}

/// An option of a reader outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name} = {value} is out of range; allowed: {allowed}")]
pub struct OptionError {
    pub name: &'static str,
    pub value: String,
    pub allowed: String,
}

impl ImuReadOptions {
    /// The longest gap a reader may be told to bridge (s).
    pub const MAX_GAP_LIMIT_S: f64 = 1e3;

    /// Read bridging gaps up to `max_gap_s` (0 … [`Self::MAX_GAP_LIMIT_S`] s; 0: none). A
    /// value outside, or not a number, is an [`OptionError`] naming `max_gap_s`.
    pub fn bridging(max_gap_s: f64) -> Result<Self, OptionError> {
        if (0.0..=Self::MAX_GAP_LIMIT_S).contains(&max_gap_s) {
            Ok(ImuReadOptions { max_gap_s })
        } else {
            Err(OptionError {
                name: "max_gap_s",
                value: max_gap_s.to_string(),
                allowed: format!(
                    "0 ≤ max_gap_s ≤ {} s (0: no gap is bridged)",
                    Self::MAX_GAP_LIMIT_S
                ),
            })
        }
    }

    /// The longest gap accepted (s).
    pub fn max_gap_s(&self) -> f64 {
        self.max_gap_s
    }
}

/// What reading an IMU file found, besides the samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImuReadReport {
    /// The median sample interval (s).
    pub median_interval_s: f64,
    /// Gaps accepted under [`ImuReadOptions::max_gap_s`].
    pub gaps_bridged: usize,
    /// The longest of them (s), 0 without gaps.
    pub longest_gap_s: f64,
    /// Exact duplicates (the stamp and all six readings of the sample before) dropped.
    pub duplicates_dropped: usize,
    /// The file's format, by its name in [`crate::sim::imu_file::FORMATS`].
    pub file_format: &'static str,
}

/// Where t = 0 of the samples read lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeZero {
    /// Times are the file's stamps (s; integer stamps in ns divided by 1e9).
    #[default]
    Stamp,
    /// t = 0 at the first sample kept: each time is its stamp less the first's (for integer
    /// stamps in ns, subtracted as integers, so absolute Unix stamps keep their ns).
    FirstSample,
}

/// Raw counts to readings: `gyro = gyro_scale · (count − gyro_offset)` (rad/s),
/// `accel = accel_scale · (count − accel_offset)` (m/s²), each axis alike (a nominal scale;
/// the per-axis errors are what a calibration estimates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CountsScale {
    pub gyro_scale: f64,
    pub gyro_offset: f64,
    pub accel_scale: f64,
    pub accel_offset: f64,
}

impl CountsScale {
    /// The largest |scale| (per count) and |offset| (counts) accepted.
    pub const MAX_SCALE: f64 = 1e6;
    pub const MAX_OFFSET: f64 = 1e12;

    /// A scale and offset per triad: each scale finite and 0 < |scale| ≤ [`Self::MAX_SCALE`],
    /// each offset |offset| ≤ [`Self::MAX_OFFSET`]; else an [`OptionError`] naming it
    /// (`gyro_scale`, `gyro_offset`, `accel_scale`, `accel_offset`).
    pub fn new(
        gyro_scale: f64,
        gyro_offset: f64,
        accel_scale: f64,
        accel_offset: f64,
    ) -> Result<Self, OptionError> {
        for (name, v, ok, allowed) in [
            (
                "gyro_scale",
                gyro_scale,
                true,
                "0 < |gyro_scale| ≤ 1e6 (rad/s per count)",
            ),
            (
                "accel_scale",
                accel_scale,
                true,
                "0 < |accel_scale| ≤ 1e6 (m/s² per count)",
            ),
            (
                "gyro_offset",
                gyro_offset,
                false,
                "|gyro_offset| ≤ 1e12 (counts)",
            ),
            (
                "accel_offset",
                accel_offset,
                false,
                "|accel_offset| ≤ 1e12 (counts)",
            ),
        ] {
            let good = if ok {
                v.is_finite() && v != 0.0 && v.abs() <= Self::MAX_SCALE
            } else {
                v.is_finite() && v.abs() <= Self::MAX_OFFSET
            };
            if !good {
                return Err(OptionError {
                    name,
                    value: v.to_string(),
                    allowed: allowed.into(),
                });
            }
        }
        Ok(CountsScale {
            gyro_scale,
            gyro_offset,
            accel_scale,
            accel_offset,
        })
    }

    fn apply(&self, raw: &[f64; 6]) -> [f64; 6] {
        let mut v = [0.0; 6];
        for k in 0..3 {
            v[k] = self.gyro_scale * (raw[k] - self.gyro_offset);
            v[k + 3] = self.accel_scale * (raw[k + 3] - self.accel_offset);
        }
        v
    }
}

/// A sample's time stamp as its file gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stamp {
    Seconds(f64),
    Nanos(i64),
}

/// `ns / 1e9` (s), correctly rounded for |ns| < 2⁵³ (104 days), within one ulp beyond.
pub(crate) fn ns_to_s(ns: i64) -> f64 {
    if ns.unsigned_abs() < 1 << 53 {
        ns as f64 / 1e9
    } else {
        ns.div_euclid(1_000_000_000) as f64 + ns.rem_euclid(1_000_000_000) as f64 / 1e9
    }
}

/// A sample refused: which of its fields (0 the time, 1..=6 the readings in the CSV's order,
/// gyro x, y, z then accel x, y, z; `None`: the file as a whole) and why.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SampleError {
    pub field: Option<usize>,
    pub message: String,
}

fn refused(field: Option<usize>, message: String) -> SampleError {
    SampleError { field, message }
}

/// The checks every sample passes on its way into an [`ImuRecord`], in the order of the file;
/// `at` locates a sample in its file (a line, or a message's index), and `word` names that
/// kind of place in the messages ("line", "message").
pub(crate) struct SampleSink {
    rec: ImuRecord,
    word: &'static str,
    time_zero: TimeZero,
    counts: Option<CountsScale>,
    first: Option<Stamp>,
    /// The last sample kept: where, its stamp, its readings.
    prev: Option<(usize, Stamp, [f64; 6])>,
    duplicates: usize,
    /// Where the locations of the kept samples jump (not the previous one's + 1): (sample
    /// index, its location), so that an error found after the reading names its place.
    jumps: Vec<(usize, usize)>,
}

impl SampleSink {
    pub fn new(
        format: ImuFormat,
        word: &'static str,
        time_zero: TimeZero,
        counts: Option<CountsScale>,
    ) -> Self {
        SampleSink {
            rec: ImuRecord {
                format,
                times_s: Vec::new(),
                gyro: Vec::new(),
                accel: Vec::new(),
            },
            word,
            time_zero,
            counts,
            first: None,
            prev: None,
            duplicates: 0,
            jumps: Vec::new(),
        }
    }

    /// One sample at `at` with stamp `stamp` and readings `raw` (gyro xyz, accel xyz; counts
    /// when the sink converts counts).
    pub fn push(&mut self, at: usize, stamp: Stamp, raw: [f64; 6]) -> Result<(), SampleError> {
        for (k, x) in raw.iter().enumerate() {
            if !x.is_finite() {
                return Err(refused(Some(k + 1), format!("{x} is not a finite number")));
            }
        }
        let v = match &self.counts {
            Some(c) => c.apply(&raw),
            None => raw,
        };
        let first = *self.first.get_or_insert(stamp);
        let t = match (stamp, first, self.time_zero) {
            (Stamp::Seconds(s), _, TimeZero::Stamp) => s,
            (Stamp::Seconds(s), Stamp::Seconds(s0), TimeZero::FirstSample) => s - s0,
            (Stamp::Nanos(n), _, TimeZero::Stamp) => ns_to_s(n),
            (Stamp::Nanos(n), Stamp::Nanos(n0), TimeZero::FirstSample) => {
                ns_to_s(n.saturating_sub(n0))
            }
            _ => unreachable!("one kind of stamp per file"),
        };
        // NaN is out of range too.
        if t.is_nan() || t.abs() > MAX_ABS_TIME_S {
            return Err(refused(
                Some(0),
                format!(
                    "time {} s is out of range; allowed: |time| ≤ {MAX_ABS_TIME_S:e} s",
                    short_number(t)
                ),
            ));
        }
        let word = self.word;
        let prev_t = self.rec.times_s.last().copied();
        if let (Some((pl, ps, pv)), Some(pt)) = (&self.prev, prev_t) {
            let order = match (stamp, ps) {
                (Stamp::Seconds(a), Stamp::Seconds(b)) => a.partial_cmp(b),
                (Stamp::Nanos(a), Stamp::Nanos(b)) => Some(a.cmp(b)),
                _ => None,
            };
            match order {
                Some(std::cmp::Ordering::Equal) if *pv == v => {
                    self.duplicates += 1;
                    return Ok(());
                }
                Some(std::cmp::Ordering::Equal) => {
                    return Err(refused(
                        Some(0),
                        format!(
                            "time {} s repeats the time of {word} {pl} with other readings; \
                             each sample needs a later time than the one before (an exact \
                             duplicate is dropped)",
                            short_number(t)
                        ),
                    ))
                }
                Some(std::cmp::Ordering::Less) | None => {
                    return Err(refused(
                        Some(0),
                        format!(
                            "time {} s does not increase ({word} {pl}: {} s); samples out of \
                             order are refused",
                            short_number(t),
                            short_number(pt)
                        ),
                    ))
                }
                Some(std::cmp::Ordering::Greater) => {}
            }
        }
        // An increment covers the interval since the previous sample; the first's is unused.
        let scale = match (self.rec.format, prev_t) {
            (ImuFormat::Rates, _) => Some((1.0, "per sample")),
            (ImuFormat::Increments, Some(p)) => Some((t - p, "times the interval")),
            (ImuFormat::Increments, None) => None,
        };
        if let Some((h, how)) = scale {
            for (k, x) in v.iter().enumerate() {
                let (max, unit) = if k < 3 {
                    (MAX_ABS_RATE_RAD_S, "rad/s")
                } else {
                    (MAX_ABS_SPECIFIC_FORCE_M_S2, "m/s²")
                };
                if x.abs() > max * h {
                    return Err(refused(
                        Some(k + 1),
                        format!(
                            "{} is out of range; allowed: |value| ≤ {} ({max:e} {unit} {how})",
                            short_number(*x),
                            short_number(max * h)
                        ),
                    ));
                }
            }
        }
        let n = self.rec.times_s.len();
        if self.prev.as_ref().is_none_or(|(pl, _, _)| at != pl + 1) {
            self.jumps.push((n, at));
        }
        self.rec.times_s.push(t);
        self.rec.gyro.push(Vector3::new(v[0], v[1], v[2]));
        self.rec.accel.push(Vector3::new(v[3], v[4], v[5]));
        self.prev = Some((at, stamp, v));
        Ok(())
    }

    /// The record and its report, after the checks of the whole: at least 4 samples, and the
    /// gaps against `options`; an error's place is `(location, error)`, the location of the
    /// sample after a gap, or `end` (the place after the last sample) for too few samples.
    pub fn finish(
        self,
        options: &ImuReadOptions,
        file_format: &'static str,
        end: usize,
    ) -> Result<(ImuRecord, ImuReadReport), (usize, SampleError)> {
        let SampleSink {
            mut rec,
            word,
            duplicates,
            jumps,
            ..
        } = self;
        let n = rec.times_s.len();
        if n < 4 {
            return Err((
                end,
                refused(None, format!("{n} samples; at least 4 are needed")),
            ));
        }
        rec.times_s.shrink_to_fit();
        rec.gyro.shrink_to_fit();
        rec.accel.shrink_to_fit();
        let at = |k: usize| {
            let j = jumps.partition_point(|(i, _)| *i <= k) - 1;
            jumps[j].1 + (k - jumps[j].0)
        };
        let mut report = check_gaps(&rec.times_s, options, word, at)?;
        report.duplicates_dropped = duplicates;
        report.file_format = file_format;
        Ok((rec, report))
    }
}

/// The median interval of increasing `times` and its gaps: every interval longer than 1.5
/// median intervals; one longer than `options.max_gap_s` is an error at `at(k)`, the place
/// of the sample after it.
fn check_gaps(
    times: &[f64],
    options: &ImuReadOptions,
    word: &str,
    at: impl Fn(usize) -> usize,
) -> Result<ImuReadReport, (usize, SampleError)> {
    let mut dt: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = dt.len() / 2;
    let median = *dt.select_nth_unstable_by(mid, f64::total_cmp).1;
    drop(dt);
    let mut report = ImuReadReport {
        median_interval_s: median,
        gaps_bridged: 0,
        longest_gap_s: 0.0,
        duplicates_dropped: 0,
        file_format: "",
    };
    for (k, w) in times.windows(2).enumerate() {
        let h = w[1] - w[0];
        if h <= 1.5 * median {
            continue;
        }
        if h > options.max_gap_s {
            let bridged = if options.max_gap_s > 0.0 {
                format!(
                    "gaps are bridged up to {} s",
                    short_number(options.max_gap_s)
                )
            } else {
                "gaps are not bridged".into()
            };
            return Err((
                at(k + 1),
                refused(
                    Some(0),
                    format!(
                        "{GAP_MESSAGE}{} s after t = {} s ({word} {}); the sample interval is {} s \
                         (a gap is an interval longer than 1.5 of them), and {bridged}",
                        short_number(h),
                        short_number(w[0]),
                        at(k),
                        short_number(median)
                    ),
                ),
            ));
        }
        report.gaps_bridged += 1;
        report.longest_gap_s = report.longest_gap_s.max(h);
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sink() -> SampleSink {
        SampleSink::new(ImuFormat::Rates, "message", TimeZero::Stamp, None)
    }

    /// An exact duplicate is dropped and counted; the same stamp with other readings, or an
    /// earlier stamp, is refused naming the place of the sample before.
    #[test]
    fn duplicates_are_dropped_and_disorder_is_refused() {
        let mut s = sink();
        let v = [0.1, 0.0, 0.0, 0.0, 0.0, -9.8];
        for (k, ns) in [0, 10_000_000, 10_000_000, 20_000_000, 30_000_000]
            .into_iter()
            .enumerate()
        {
            s.push(k, Stamp::Nanos(ns), v).unwrap();
        }
        let e = s
            .push(5, Stamp::Nanos(30_000_000), [0.2, 0.0, 0.0, 0.0, 0.0, -9.8])
            .unwrap_err();
        assert!(e.message.contains("repeats the time of message 4"), "{e:?}");
        let e = s.push(5, Stamp::Nanos(25_000_000), v).unwrap_err();
        assert_eq!(e.field, Some(0));
        assert!(e.message.contains("(message 4: 0.03 s)"), "{e:?}");
        s.push(6, Stamp::Nanos(40_000_000), v).unwrap();
        let (rec, report) = s.finish(&ImuReadOptions::default(), "test", 7).unwrap();
        assert_eq!(rec.times_s, [0.0, 0.01, 0.02, 0.03, 0.04]);
        assert_eq!(report.duplicates_dropped, 1);
        // Message 6 follows message 4 (5 was refused): a gap check would name 6.
    }

    /// Integer stamps: the same ns give the same f64 as the decimal seconds they stand for;
    /// absolute Unix stamps counted from the first sample keep every ns.
    #[test]
    fn nanoseconds_become_seconds_exactly() {
        for k in [0_i64, 1, 7, 12345, 3_600_000] {
            assert_eq!(ns_to_s(k * 1_000_000), k as f64 / 1000.0);
        }
        assert_eq!(ns_to_s(-1_500_000_000), -1.5);
        let unix = 1_700_000_000_123_456_789_i64;
        assert!((ns_to_s(unix) - 1_700_000_000.123_456_7).abs() < 3e-7);
        let mut s = SampleSink::new(ImuFormat::Rates, "message", TimeZero::FirstSample, None);
        for k in 0..4 {
            s.push(k, Stamp::Nanos(unix + k as i64 * 1_000_001), [0.0; 6])
                .unwrap();
        }
        let (rec, _) = s.finish(&ImuReadOptions::default(), "test", 4).unwrap();
        assert_eq!(rec.times_s, [0.0, 0.001000001, 0.002000002, 0.003000003]);
    }

    /// Counts: u = scale (count − offset), then the plausibility bounds on u.
    #[test]
    fn counts_are_scaled_before_the_bounds() {
        let c = CountsScale::new(1e-3, 100.0, 0.01, -5.0).unwrap();
        let mut s = SampleSink::new(ImuFormat::Rates, "line", TimeZero::Stamp, Some(c));
        s.push(
            1,
            Stamp::Seconds(0.0),
            [100.0, 101.0, 99.0, -5.0, 0.0, 1000.0],
        )
        .unwrap();
        assert_eq!(s.rec.gyro[0], Vector3::new(0.0, 1e-3, -1e-3));
        assert_eq!(s.rec.accel[0], Vector3::new(0.0, 0.05, 10.05));
        let e = s
            .push(2, Stamp::Seconds(0.01), [2e7, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap_err();
        assert_eq!(e.field, Some(1));
        assert!(e.message.contains("allowed: |value| ≤ 10000"), "{e:?}");
        for bad in [
            CountsScale::new(0.0, 0.0, 1.0, 0.0),
            CountsScale::new(1.0, f64::NAN, 1.0, 0.0),
            CountsScale::new(1.0, 0.0, 1e7, 0.0),
        ] {
            assert!(bad.is_err());
        }
    }
}
