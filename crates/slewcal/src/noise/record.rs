//! A record at rest as the Allan analysis keeps it: the phase of each of the six channels (the
//! cumulative sum of the readings, [`super::adev`]), built sample by sample while the record is
//! read, and the checks that refuse a record the analysis cannot use. No equations beyond the
//! cumulative sum.
//!
//! * **Memory.** Only the six phases are kept, as f64 in fixed chunks ([`Chunked`]): 48 bytes
//!   per sample and at most one chunk more per channel; times are not kept.
//! * **Offset.** Each channel's first used value c is subtracted before summing (the phase
//!   loses the straight line `c · k`, which the Allan variance does not see): the sums stay
//!   small and exact.
//! * **Checks**, each a [`DataError`] naming the line and the column:
//!   - a gap: an interval longer than 1.5 times the nominal interval, the median of the first
//!     [`NOMINAL_INTERVALS`] intervals (the Allan variance needs evenly spaced samples);
//!   - a value that is not a finite number (the CSV reader's check);
//!   - a saturated channel: one that takes at least three different values and holds its
//!     largest or its smallest for [`SATURATION_RUN`] or more samples in a row (a reading
//!     clipped at full scale); the line where that run starts;
//!   - fewer than [`MIN_SAMPLES`] samples: the length.
//!
//! [`read_rest_file`] reads a record at rest in any format [`crate::sim::imu_file`] reads:
//! slewcal's CSV streams through [`read_rest_record`] (only the phases are kept); any other
//! format (a bag, EuRoC's CSV, imu_tk's files, or a slewcal CSV of raw counts) is read whole by
//! [`crate::sim::imu_file::read_imu_file`] (56 bytes per sample), then its phases are built and
//! the samples dropped, so that its peak is about 104 bytes per sample.

use super::adev::Chunked;
use crate::progress::{ControlFlow, CANCELLED};
use crate::sim::imu_file::{detect_format, read_imu_file, ImuFileError, ImuFileOptions};
use crate::sim::recorded::{
    short_number, stream_imu_csv, DataError, ImuFormat, TimeZero, SLEWCAL_CSV,
};
use std::io::BufRead;
use std::path::Path;

/// The fewest samples the analysis takes.
pub const MIN_SAMPLES: usize = 100;
/// Samples at a channel's extreme value in a row that make it saturated.
pub const SATURATION_RUN: usize = 100;
/// Intervals whose median is the nominal sample interval of the gap check.
pub const NOMINAL_INTERVALS: usize = 101;
/// Samples read per progress unit of [`read_rest_record`].
pub const READ_UNIT_SAMPLES: usize = 1 << 16;

/// The channels, in the order of the IMU file's columns.
pub const CHANNELS: [&str; 6] = [
    "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z",
];

/// A record's six phases and what the analysis needs of its times.
#[derive(Debug, Clone, PartialEq)]
pub struct RestRecord {
    pub format: ImuFormat,
    /// Samples (rows) read.
    pub samples: usize,
    /// The mean sample interval τ₀ (s): (last time − first time) / (samples − 1).
    pub tau0_s: f64,
    /// The phase of each channel with its first used value removed (module doc), in units of
    /// the reading (rates: the rate's unit times samples, multiply by τ₀; increments: the
    /// increment's unit).
    pub phase: [Chunked; 6],
}

impl RestRecord {
    /// Phase points N of each channel.
    pub fn phase_points(&self) -> usize {
        self.phase[0].len()
    }

    /// The factor that turns the stored phase into the rate's unit times seconds: τ₀ for
    /// rates, 1 for increments.
    pub fn phase_scale(&self) -> f64 {
        match self.format {
            ImuFormat::Rates => self.tau0_s,
            ImuFormat::Increments => 1.0,
        }
    }

    /// The record's length (s).
    pub fn duration_s(&self) -> f64 {
        self.tau0_s * (self.samples - 1) as f64
    }
}

/// The extreme value of a channel and the longest run it has held.
#[derive(Debug, Clone, Copy)]
struct Extreme {
    value: f64,
    /// Longest run at `value` and the line where it starts.
    best: (usize, usize),
}

/// What the saturation check follows of one channel.
#[derive(Debug, Clone, Copy)]
struct Saturation {
    /// The value of the current run, its length and the line where it starts.
    run: (f64, usize, usize),
    max: Extreme,
    min: Extreme,
    /// Up to three distinct values seen.
    distinct: [f64; 3],
    n_distinct: usize,
}

impl Saturation {
    fn new(v: f64, line: usize) -> Self {
        let e = Extreme {
            value: v,
            best: (1, line),
        };
        Saturation {
            run: (v, 1, line),
            max: e,
            min: e,
            distinct: [v, 0.0, 0.0],
            n_distinct: 1,
        }
    }

    fn push(&mut self, v: f64, line: usize) {
        if v == self.run.0 {
            self.run.1 += 1;
        } else {
            self.run = (v, 1, line);
            if self.n_distinct < 3 && !self.distinct[..self.n_distinct].contains(&v) {
                self.distinct[self.n_distinct] = v;
                self.n_distinct += 1;
            }
        }
        let (value, len, start) = self.run;
        let (above, below) = (v > self.max.value, v < self.min.value);
        for (e, beyond) in [(&mut self.max, above), (&mut self.min, below)] {
            if beyond {
                *e = Extreme {
                    value: v,
                    best: (len, start),
                };
            } else if value == e.value && len > e.best.0 {
                e.best = (len, start);
            }
        }
    }

    /// The saturated extreme: its value, run length and starting line.
    fn saturated(&self) -> Option<(f64, usize, usize)> {
        if self.n_distinct < 3 {
            return None;
        }
        [self.max, self.min]
            .into_iter()
            .find(|e| e.best.0 >= SATURATION_RUN)
            .map(|e| (e.value, e.best.0, e.best.1))
    }
}

/// Builds a [`RestRecord`] sample by sample, checking as it goes (module doc).
#[derive(Debug, Clone)]
pub struct RestRecordBuilder {
    format: ImuFormat,
    samples: usize,
    t_first: f64,
    t_prev: f64,
    line_prev: usize,
    /// The first intervals with the line of the sample after each, until the nominal interval
    /// is known.
    first: Vec<(f64, usize)>,
    nominal_s: Option<f64>,
    offset: [f64; 6],
    sum: [f64; 6],
    phase: [Chunked; 6],
    saturation: Vec<Saturation>,
    /// The column names, for the errors.
    columns: [&'static str; 7],
}

impl RestRecordBuilder {
    /// A builder of a record in `format`, whose columns are named as in its header.
    pub fn new(format: ImuFormat) -> Self {
        let mut columns = [""; 7];
        for (c, name) in columns.iter_mut().zip(format.header().split(',')) {
            *c = name;
        }
        RestRecordBuilder {
            format,
            samples: 0,
            t_first: 0.0,
            t_prev: 0.0,
            line_prev: 0,
            first: Vec::with_capacity(NOMINAL_INTERVALS),
            nominal_s: None,
            offset: [0.0; 6],
            sum: [0.0; 6],
            phase: Default::default(),
            saturation: Vec::with_capacity(6),
            columns,
        }
    }

    /// Samples taken so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    fn gap_error(&self, h: f64, nominal: f64, line: usize) -> DataError {
        DataError {
            line,
            column: 1,
            column_name: Some(self.columns[0].into()),
            message: format!(
                "gap of {} s before this sample; the sample interval is {} s (the median of the \
                 first intervals; a gap is an interval longer than 1.5 of them), and the Allan \
                 deviation needs evenly spaced samples",
                short_number(h),
                short_number(nominal)
            ),
        }
    }

    /// Take the sample of `line` (the file's line, or the row's): time (s, increasing, as the
    /// reader checks) and the six readings.
    pub fn push(&mut self, line: usize, t_s: f64, v: &[f64; 6]) -> Result<(), DataError> {
        for (c, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(DataError {
                    line,
                    column: c + 2,
                    column_name: Some(self.columns[c + 1].into()),
                    message: format!("`{x}` is not a finite number"),
                });
            }
        }
        if self.samples == 0 {
            self.t_first = t_s;
            for (c, x) in v.iter().enumerate() {
                self.saturation.push(Saturation::new(*x, line));
                if self.format == ImuFormat::Rates {
                    self.offset[c] = *x;
                }
            }
        } else {
            let h = t_s - self.t_prev;
            match self.nominal_s {
                Some(nominal) if h > 1.5 * nominal => return Err(self.gap_error(h, nominal, line)),
                Some(_) => {}
                None => {
                    self.first.push((h, line));
                    if self.first.len() == NOMINAL_INTERVALS {
                        self.fix_nominal()?;
                    }
                }
            }
            for (s, x) in self.saturation.iter_mut().zip(v) {
                s.push(*x, line);
            }
            if self.format == ImuFormat::Increments && self.samples == 1 {
                self.offset = *v;
            }
        }
        // The phase: rates add every sample (x_0 = 0 first); increments every one but the
        // first row's (whose interval is unknown), from x_0 = 0 at the first row.
        let adds = self.format == ImuFormat::Rates || self.samples > 0;
        if self.samples == 0 {
            for p in &mut self.phase {
                p.push(0.0);
            }
        }
        if adds {
            for (c, phase) in self.phase.iter_mut().enumerate() {
                self.sum[c] += v[c] - self.offset[c];
                phase.push(self.sum[c]);
            }
        }
        self.samples += 1;
        self.t_prev = t_s;
        self.line_prev = line;
        Ok(())
    }

    /// The nominal interval from the intervals so far, and their gap check.
    fn fix_nominal(&mut self) -> Result<(), DataError> {
        let mut dt: Vec<f64> = self.first.iter().map(|(h, _)| *h).collect();
        let mid = dt.len() / 2;
        let nominal = *dt.select_nth_unstable_by(mid, f64::total_cmp).1;
        if let Some((h, line)) = self.first.iter().find(|(h, _)| *h > 1.5 * nominal) {
            return Err(self.gap_error(*h, nominal, *line));
        }
        self.nominal_s = Some(nominal);
        self.first = Vec::new();
        Ok(())
    }

    /// The record, or why the analysis cannot use it.
    pub fn finish(mut self) -> Result<RestRecord, DataError> {
        if self.samples < MIN_SAMPLES {
            return Err(DataError {
                line: self.line_prev + 1,
                column: 1,
                column_name: None,
                message: format!(
                    "the record has {} samples; the Allan deviation needs at least {MIN_SAMPLES}",
                    self.samples
                ),
            });
        }
        if self.nominal_s.is_none() {
            self.fix_nominal()?;
        }
        for (c, s) in self.saturation.iter().enumerate() {
            if let Some((value, run, line)) = s.saturated() {
                return Err(DataError {
                    line,
                    column: c + 2,
                    column_name: Some(self.columns[c + 1].into()),
                    message: format!(
                        "channel {} is saturated: it holds its {} value {} for {run} samples in \
                         a row from here (a reading clipped at full scale; at most {} in a \
                         row are taken)",
                        CHANNELS[c],
                        if value == s.max.value {
                            "largest"
                        } else {
                            "smallest"
                        },
                        short_number(value),
                        SATURATION_RUN - 1
                    ),
                });
            }
        }
        Ok(RestRecord {
            format: self.format,
            samples: self.samples,
            tau0_s: (self.t_prev - self.t_first) / (self.samples - 1) as f64,
            phase: self.phase,
        })
    }
}

/// Read a record at rest for the Allan analysis from an IMU CSV (rates or increments,
/// [`crate::sim::recorded::read_imu_csv`]'s forms and checks), streaming: only the phases are
/// kept. `on_unit` is told after every [`READ_UNIT_SAMPLES`] samples (the total is not known
/// while reading); a `Break` stops the reading with an error saying so.
pub fn read_rest_record(
    reader: impl BufRead,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<RestRecord, DataError> {
    let mut builder: Option<RestRecordBuilder> = None;
    stream_imu_csv(reader, |format, line, v| {
        let b = builder.get_or_insert_with(|| RestRecordBuilder::new(format));
        b.push(line, v[0], &[v[1], v[2], v[3], v[4], v[5], v[6]])?;
        if b.samples().is_multiple_of(READ_UNIT_SAMPLES) && on_unit().is_break() {
            return Err(DataError {
                line,
                column: 1,
                column_name: None,
                message: CANCELLED.into(),
            });
        }
        Ok(())
    })?;
    match builder {
        Some(b) => b.finish(),
        None => RestRecordBuilder::new(ImuFormat::Rates).finish(),
    }
}

/// Read a record at rest for the Allan analysis from `path`, in the format `options.format`
/// names or the one its content shows (module doc: slewcal's CSV streams, any other format is
/// read whole first). `on_unit` is told after every [`READ_UNIT_SAMPLES`] samples of a
/// streamed file. The analysis needs evenly spaced samples, so no gap is bridged: options
/// that bridge gaps are refused (`max_gap_s`). A record the analysis cannot use names the line
/// and column (a text file) or the sample, counted from 0 (a file read whole).
pub fn read_rest_file(
    path: &Path,
    options: &ImuFileOptions,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<RestRecord, ImuFileError> {
    if options.read.max_gap_s() > 0.0 {
        return Err(ImuFileError::Option {
            path: path.to_path_buf(),
            option: "max_gap_s",
            message: format!(
                "gaps bridged up to {} s; the Allan deviation needs evenly spaced samples, so \
                 none is bridged (allowed: 0)",
                short_number(options.read.max_gap_s())
            ),
        });
    }
    // The format detected once, and named to the reader below.
    let format = match &options.format {
        Some(name) => name.clone(),
        None => detect_format(path)?.name().to_string(),
    };
    let streams = options.counts.is_none() && options.gyro_file.is_none() && format == SLEWCAL_CSV;
    if streams {
        let file = std::fs::File::open(path).map_err(|source| ImuFileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        return read_rest_record(std::io::BufReader::with_capacity(1 << 20, file), on_unit)
            .map_err(|source| ImuFileError::Data {
                path: path.to_path_buf(),
                source,
            });
    }
    // Only the intervals matter: times from the first sample, its stamp subtracted in the
    // stamps' own units (a bag's Unix ns), keep them exact.
    let options = ImuFileOptions {
        format: Some(format),
        time_zero: TimeZero::FirstSample,
        ..options.clone()
    };
    let (record, _) = read_imu_file(path, &options)?;
    let sample_error = |e: DataError, k: usize| ImuFileError::Log {
        path: path.to_path_buf(),
        place: match e.column_name {
            Some(c) => format!("sample {k} (counted from 0), {c}"),
            None => format!("sample {k} (counted from 0)"),
        },
        message: e.message,
    };
    let mut b = RestRecordBuilder::new(record.format);
    for (k, ((t, g), a)) in record
        .times_s
        .iter()
        .zip(&record.gyro)
        .zip(&record.accel)
        .enumerate()
    {
        // The builder's "line" is the sample's index here, so its errors name the sample.
        b.push(k, *t, &[g.x, g.y, g.z, a.x, a.y, a.z])
            .map_err(|e| sample_error(e, k))?;
    }
    let n = record.times_s.len();
    drop(record);
    b.finish().map_err(|e| {
        let k = e.line.min(n);
        sample_error(e, k)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::go_on;
    use crate::sim::recorded::IMU_RATES_HEADER;

    fn text(n: usize, row: impl Fn(usize) -> String) -> String {
        let mut s = format!("{IMU_RATES_HEADER}\n");
        for k in 0..n {
            s.push_str(&row(k));
            s.push('\n');
        }
        s
    }

    /// A pseudo-random reading in [−0.5, 0.5) for sample k and channel c.
    fn noise(k: usize, c: usize) -> f64 {
        let mut s = (k as u64 * 6 + c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        s ^= s >> 29;
        s = s.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        s ^= s >> 32;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    fn row(k: usize, t: f64) -> String {
        let v: Vec<String> = (0..6).map(|c| format!("{:?}", noise(k, c))).collect();
        format!("{t:?},{}", v.join(","))
    }

    #[test]
    fn phases_are_the_cumulative_sums_less_the_first_value() {
        let t = text(200, |k| row(k, k as f64 * 0.01));
        let r = read_rest_record(t.as_bytes(), &go_on).unwrap();
        assert_eq!((r.samples, r.phase_points()), (200, 201));
        assert!((r.tau0_s - 0.01).abs() < 1e-15);
        let mut sum = 0.0;
        for k in 0..200 {
            sum += noise(k, 4) - noise(0, 4);
            assert_eq!(r.phase[4].get(k + 1), sum);
        }
    }

    #[test]
    fn gaps_short_records_and_saturation_are_refused_by_line_and_column() {
        // A gap after sample 150 (line 152 is the first after it).
        let t = text(300, |k| {
            row(k, k as f64 * 0.01 + if k > 150 { 0.05 } else { 0.0 })
        });
        let e = read_rest_record(t.as_bytes(), &go_on).unwrap_err();
        assert_eq!((e.line, e.column), (153, 1), "{e}");
        assert!(e.message.starts_with("gap of 0.06 s"), "{e}");
        // A gap among the first intervals is found once their median is known.
        let t = text(300, |k| {
            row(k, k as f64 * 0.01 + if k > 5 { 0.05 } else { 0.0 })
        });
        let e = read_rest_record(t.as_bytes(), &go_on).unwrap_err();
        assert_eq!(e.line, 8, "{e}");
        // Too short: the length.
        let t = text(99, |k| row(k, k as f64 * 0.01));
        let e = read_rest_record(t.as_bytes(), &go_on).unwrap_err();
        assert!(e.message.contains("has 99 samples"), "{e}");
        // accel_y clipped at its largest value for 120 samples from sample 40 (line 42).
        let t = text(400, |k| {
            let mut r = row(k, k as f64 * 0.01);
            if (40..160).contains(&k) {
                let mut f: Vec<String> = r.split(',').map(String::from).collect();
                f[5] = "0.5".into();
                r = f.join(",");
            }
            r
        });
        let e = read_rest_record(t.as_bytes(), &go_on).unwrap_err();
        assert_eq!((e.line, e.column), (42, 6), "{e}");
        assert_eq!(e.column_name.as_deref(), Some("accel_y_m_s2"));
        assert!(e.message.contains("accel_y is saturated"), "{e}");
        // The same value held 99 times is taken.
        let t = text(400, |k| {
            let mut r = row(k, k as f64 * 0.01);
            if (40..139).contains(&k) {
                let mut f: Vec<String> = r.split(',').map(String::from).collect();
                f[5] = "0.5".into();
                r = f.join(",");
            }
            r
        });
        assert!(read_rest_record(t.as_bytes(), &go_on).is_ok());
        // NaN: the reader names line and column.
        let t = text(300, |k| {
            if k == 7 {
                format!("{:?},0,0,NaN,0,0,0", k as f64 * 0.01)
            } else {
                row(k, k as f64 * 0.01)
            }
        });
        let e = read_rest_record(t.as_bytes(), &go_on).unwrap_err();
        assert_eq!((e.line, e.column), (9, 4), "{e}");
    }
}
