//! Recorded data: what a lab with a real centrifuge records, and what the truth simulator
//! ([`crate::sim::sensor`]) writes — the input of the estimator ([`crate::sim::estimate`]).
//!
//! * **IMU CSV**, one row per sample, time in seconds, readings in the platform frame P
//!   (MODEL.md "Frames and conventions"), in one of two forms chosen by the header:
//!   * rates, [`IMU_RATES_HEADER`]: `time_s, gyro_x_rad_s, …, accel_z_m_s2` — ω̃_IP^P (rad/s)
//!     and f̃^P (m/s²) sampled at `time_s`;
//!   * increments, [`IMU_INCREMENTS_HEADER`]: `time_s, dtheta_x_rad, …, dv_z_m_s` — Δθ (rad)
//!     and Δv (m/s), the integrals of ω̃ and f̃ over the interval from the previous row's time
//!     to this row's (the first row gives the start time; its increments are not used).
//! * **Fixes CSV**, [`FIXES_HEADER`]: `time_s, x_m, y_m, z_m`, the ECEF reference position of
//!   the IMU (m), within the IMU's time span.
//!
//! Parsing is strict and never panics: a missing or unknown column, a value that is not a
//! finite number or lies outside its plausible range ([`MAX_ABS_TIME_S`], [`MAX_ABS_RATE_RAD_S`],
//! [`MAX_ABS_SPECIFIC_FORCE_M_S2`], [`MAX_ABS_POSITION_M`]), a time that does not increase
//! (equal times included; in the IMU file a row that repeats the row before exactly is dropped
//! and counted instead), a gap in the samples (an interval longer than 1.5 times the median
//! interval) longer than [`ImuReadOptions::max_gap_s`], too few rows, or a fix outside the
//! IMU's time span is a [`DataError`] naming the line and column (1-based, as an editor shows
//! them).
//!
//! The readers stream: [`read_imu_csv`] and [`read_fixes_csv`] take any [`BufRead`] and hold
//! one line at a time (the strict line reader is `sim/csv.rs`), and the samples are
//! stored as plain `f64` (56 bytes per IMU sample). Rate files (`replay.file`, a designed
//! slew's `slew_` file) are [`parse_rate_csv`] and [`format_rate_csv`]. The IMU samples' own
//! checks are [`crate::sim::samples`]'s, shared with the logs of other tools
//! ([`crate::sim::imu_file`]). No equations.

pub use super::csv::{short_number, DataError, MAX_ABS_TIME_S};
pub use super::samples::{
    CountsScale, ImuFormat, ImuReadOptions, ImuReadReport, ImuRecord, OptionError, TimeZero,
    MAX_ABS_RATE_RAD_S, MAX_ABS_SPECIFIC_FORCE_M_S2,
};

use super::csv::{check_bound, data_err, parse_table, TableReader};
use super::samples::{SampleError, SampleSink, Stamp};
use nalgebra::Vector3;
use std::io::BufRead;

/// Header of an IMU file of rates.
pub const IMU_RATES_HEADER: &str =
    "time_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2";
/// Header of an IMU file of increments.
pub const IMU_INCREMENTS_HEADER: &str =
    "time_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_m_s,dv_y_m_s,dv_z_m_s";
/// Header of a fixes file.
pub const FIXES_HEADER: &str = "time_s,x_m,y_m,z_m";

/// Largest |ECEF coordinate| of a fix (m), well beyond geostationary orbit.
pub const MAX_ABS_POSITION_M: f64 = 1e9;

impl ImuFormat {
    pub fn header(self) -> &'static str {
        match self {
            ImuFormat::Rates => IMU_RATES_HEADER,
            ImuFormat::Increments => IMU_INCREMENTS_HEADER,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            ImuFormat::Rates => "rates",
            ImuFormat::Increments => "increments",
        }
    }
}

/// One position fix: the ECEF reference position of the IMU at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    pub t_s: f64,
    pub x_e: Vector3<f64>,
}

/// A recorded-data set: IMU samples and position fixes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedData {
    pub imu: ImuRecord,
    pub fixes: Vec<Fix>,
    /// Zero-velocity updates, in time order (from static intervals,
    /// [`crate::sim::static_intervals`]).
    pub zupts: Vec<Zupt>,
}

/// A zero-velocity update: the reference velocity of the IMU at `t_s` (m/s, E): zero on a
/// static table; the truth simulator adds the reference's noise so that the filter's R is the
/// truth's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zupt {
    pub t_s: f64,
    pub v_e: Vector3<f64>,
}

impl RecordedData {
    /// Subtract `offset_s` from every IMU and fix time: data stamped by a clock whose
    /// `offset_s` is the profile's t = 0 then count from it.
    pub fn shift_time_s(&mut self, offset_s: f64) {
        for t in &mut self.imu.times_s {
            *t -= offset_s;
        }
        for f in &mut self.fixes {
            f.t_s -= offset_s;
        }
        for z in &mut self.zupts {
            z.t_s -= offset_s;
        }
    }
}

/// The rows of an IMU file (rates or increments, by the header) from `reader`, one line at a
/// time, each checked as [`read_imu_csv`] checks it (finite numbers, increasing time, the
/// plausible bounds) and handed to `on_row(format, line, [time_s, gyro xyz, accel xyz])`; an
/// error of `on_row` stops the reading and is returned. Nothing is kept: the caller keeps what
/// it needs. Returns the file's form.
pub fn stream_imu_csv(
    reader: impl BufRead,
    mut on_row: impl FnMut(ImuFormat, usize, &[f64; 7]) -> Result<(), DataError>,
) -> Result<ImuFormat, DataError> {
    let mut r = TableReader::new(reader, &[IMU_RATES_HEADER, IMU_INCREMENTS_HEADER])?;
    let format = [ImuFormat::Rates, ImuFormat::Increments][r.choice];
    let names = r.columns.clone();
    let mut v = [0.0; 7];
    let mut prev_t: Option<f64> = None;
    while let Some(line) = r.next_row(&mut v)? {
        // An increment covers the interval since the previous row; the first row's is unused.
        let scale = match (format, prev_t) {
            (ImuFormat::Rates, _) => Some((1.0, "per sample")),
            (ImuFormat::Increments, Some(prev)) => Some((v[0] - prev, "times the interval")),
            (ImuFormat::Increments, None) => None,
        };
        if let Some((h, how)) = scale {
            check_bound(
                line,
                &names,
                &v,
                1..4,
                MAX_ABS_RATE_RAD_S * h,
                &format!("{MAX_ABS_RATE_RAD_S:e} rad/s {how}"),
            )?;
            check_bound(
                line,
                &names,
                &v,
                4..7,
                MAX_ABS_SPECIFIC_FORCE_M_S2 * h,
                &format!("{MAX_ABS_SPECIFIC_FORCE_M_S2:e} m/s² {how}"),
            )?;
        }
        prev_t = Some(v[0]);
        on_row(format, line, &v)?;
    }
    Ok(format)
}

/// Read an IMU file (rates or increments, by the header) from `reader`, one line at a time.
/// A row that repeats the stamp and the six readings of the row before is dropped and counted
/// ([`ImuReadReport::duplicates_dropped`]); the same time with other readings is an error.
pub fn read_imu_csv(
    reader: impl BufRead,
    options: &ImuReadOptions,
) -> Result<(ImuRecord, ImuReadReport), DataError> {
    read_imu_csv_with(reader, options, TimeZero::Stamp, None)
}

/// [`read_imu_csv`], with t = 0 where `time_zero` puts it and the readings converted from
/// raw counts by `counts`.
pub fn read_imu_csv_with(
    reader: impl BufRead,
    options: &ImuReadOptions,
    time_zero: TimeZero,
    counts: Option<CountsScale>,
) -> Result<(ImuRecord, ImuReadReport), DataError> {
    let mut r = TableReader::new(reader, &[IMU_RATES_HEADER, IMU_INCREMENTS_HEADER])?;
    r.allow_repeats = true;
    let format = [ImuFormat::Rates, ImuFormat::Increments][r.choice];
    let names = r.columns.clone();
    let at = |line: usize, e: SampleError| {
        let column = e.field.map_or(1, |f| f + 1);
        data_err(line, column, e.field.map(|f| names[f]), e.message)
    };
    let mut sink = SampleSink::new(format, "line", time_zero, counts);
    let mut v = [0.0; 7];
    let mut last_line = 1;
    while let Some(line) = r.next_row(&mut v)? {
        let raw = [v[1], v[2], v[3], v[4], v[5], v[6]];
        sink.push(line, Stamp::Seconds(v[0]), raw)
            .map_err(|e| at(line, e))?;
        last_line = line;
    }
    sink.finish(options, SLEWCAL_CSV, last_line + 1)
        .map_err(|(line, e)| at(line, e))
}

/// The name of slewcal's own IMU CSV among the formats ([`crate::sim::imu_file::FORMATS`]).
pub const SLEWCAL_CSV: &str = "slewcal_csv";

/// Parse an IMU file's text with the strict default options (every gap is an error).
pub fn parse_imu_csv(text: &str) -> Result<ImuRecord, DataError> {
    read_imu_csv(text.as_bytes(), &ImuReadOptions::default()).map(|(rec, _)| rec)
}

/// Read a fixes file from `reader`, one line at a time; every fix must lie within
/// `imu_span_s` (start, end] when given.
pub fn read_fixes_csv(
    reader: impl BufRead,
    imu_span_s: Option<(f64, f64)>,
) -> Result<Vec<Fix>, DataError> {
    let mut r = TableReader::new(reader, &[FIXES_HEADER])?;
    let names = r.columns.clone();
    let mut v = [0.0; 4];
    let mut fixes = Vec::new();
    while let Some(line) = r.next_row(&mut v)? {
        check_bound(
            line,
            &names,
            &v,
            1..4,
            MAX_ABS_POSITION_M,
            "an ECEF coordinate in m",
        )?;
        if let Some((t0, t1)) = imu_span_s {
            if v[0] <= t0 + 1e-9 || v[0] > t1 + 1e-9 {
                return Err(data_err(
                    line,
                    1,
                    Some("time_s"),
                    format!(
                        "fix at {} s is outside the IMU's time span ({} s, {} s]",
                        short_number(v[0]),
                        short_number(t0),
                        short_number(t1)
                    ),
                ));
            }
        }
        fixes.push(Fix {
            t_s: v[0],
            x_e: Vector3::new(v[1], v[2], v[3]),
        });
    }
    if fixes.is_empty() {
        return Err(data_err(r.lines.line, 1, None, "no fixes".into()));
    }
    Ok(fixes)
}

/// Parse a fixes file's text (see [`read_fixes_csv`]).
pub fn parse_fixes_csv(text: &str, imu_span_s: Option<(f64, f64)>) -> Result<Vec<Fix>, DataError> {
    read_fixes_csv(text.as_bytes(), imu_span_s)
}

/// IMU samples given as rows `(time_s, gyro xyz, accel xyz)` in `format` (the columns of its
/// header), read exactly as the rows of an IMU file ([`read_imu_csv`]): the rows are written
/// with round-trip precision and read back, so every check and every number is the file's. An
/// error's line is the row's index + 2 (the header is line 1).
pub fn read_imu_rows(
    format: ImuFormat,
    rows: &[[f64; 7]],
    options: &ImuReadOptions,
) -> Result<(ImuRecord, ImuReadReport), DataError> {
    let mut text = String::with_capacity(rows.len() * 140 + 100);
    text.push_str(format.header());
    text.push('\n');
    for r in rows {
        push_row(&mut text, r);
    }
    read_imu_csv(text.as_bytes(), options)
}

/// Position fixes given as rows `(time_s, x_m, y_m, z_m)`, read exactly as the rows of a fixes
/// file ([`read_fixes_csv`], within `imu_span_s` when given); an error's line is the row's
/// index + 2.
pub fn read_fixes_rows(
    rows: &[[f64; 4]],
    imu_span_s: Option<(f64, f64)>,
) -> Result<Vec<Fix>, DataError> {
    let mut text = String::from(FIXES_HEADER);
    text.push('\n');
    for r in rows {
        push_row(&mut text, r);
    }
    read_fixes_csv(text.as_bytes(), imu_span_s)
}

/// One CSV row of `values` with round-trip precision (a non-finite value is written as Rust
/// prints it, `NaN` or `inf`, which the readers refuse as not finite).
pub(crate) fn push_row(out: &mut String, values: &[f64]) {
    for (k, v) in values.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        out.push_str(&format!("{v:?}"));
    }
    out.push('\n');
}

/// The IMU samples as CSV, with round-trip precision.
pub fn format_imu_csv(imu: &ImuRecord) -> String {
    let mut out = String::with_capacity(imu.times_s.len() * 140);
    out.push_str(imu.format.header());
    out.push('\n');
    for ((t, g), a) in imu.times_s.iter().zip(&imu.gyro).zip(&imu.accel) {
        out.push_str(&format!(
            "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            g.x, g.y, g.z, a.x, a.y, a.z
        ));
    }
    out
}

/// The fixes as CSV, with round-trip precision.
pub fn format_fixes_csv(fixes: &[Fix]) -> String {
    let mut out = String::from(FIXES_HEADER);
    out.push('\n');
    for f in fixes {
        out.push_str(&format!(
            "{:?},{:?},{:?},{:?}\n",
            f.t_s, f.x_e.x, f.x_e.y, f.x_e.z
        ));
    }
    out
}

/// A rate file that could not be read: the recorded-data files' error (file line and column,
/// 1-based, and the column's name).
pub type RateCsvError = DataError;

/// The header of a rate file.
pub const RATE_CSV_HEADER: &str = "time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s";

/// A rate history as CSV: the header, then `(t, ω_x, ω_y, ω_z)` at t = 0 and at every decision
/// point, with round-trip precision (the rate ramps linearly between rows).
pub fn format_rate_csv(rates: &[(f64, Vector3<f64>)]) -> String {
    let mut out = String::from(RATE_CSV_HEADER);
    out.push('\n');
    for (t, w) in rates {
        out.push_str(&format!("{t:?},{:?},{:?},{:?}\n", w.x, w.y, w.z));
    }
    out
}

/// Header of a reorientation file: each row an ideal (known, instantaneous) reorientation at
/// `time_s`, the rotation vector in platform axes (deg), applied as `C ← C R` at that instant.
pub const REORIENT_CSV_HEADER: &str = "time_s,rx_deg,ry_deg,rz_deg";

/// A reorientation file of `(t, rotation vector in rad)`, written in degrees.
pub fn format_reorient_csv(rows: &[(f64, Vector3<f64>)]) -> String {
    let mut out = String::from(REORIENT_CSV_HEADER);
    out.push('\n');
    for (t, r) in rows {
        let d = r.map(f64::to_degrees);
        out.push_str(&format!("{t:?},{:?},{:?},{:?}\n", d.x, d.y, d.z));
    }
    out
}

/// Parse a reorientation file ([`format_reorient_csv`]): increasing finite times, the
/// rotation vectors in degrees, returned in radians.
pub fn parse_reorient_csv(text: &str) -> Result<Vec<(f64, Vector3<f64>)>, RateCsvError> {
    let (_, rows) = parse_table(text, &[REORIENT_CSV_HEADER])?;
    Ok(rows
        .into_iter()
        .map(|(_, v)| {
            (
                v[0],
                Vector3::new(v[1].to_radians(), v[2].to_radians(), v[3].to_radians()),
            )
        })
        .collect())
}

/// Parse a rate file written by [`format_rate_csv`] (or by hand, or by a test stand): a header
/// naming the four columns, then rows with increasing finite times starting at 0.
pub fn parse_rate_csv(text: &str) -> Result<Vec<(f64, Vector3<f64>)>, RateCsvError> {
    // Header, finite numbers and increasing time are checked as for every data file.
    let (_, rows) = parse_table(text, &[RATE_CSV_HEADER])?;
    let err = |line: usize, message: String| RateCsvError {
        line,
        column: 1,
        column_name: Some("time_s".into()),
        message,
    };
    match rows.first() {
        None => return Err(err(2, "no rows".into())),
        Some((line, v)) if v[0] != 0.0 => {
            return Err(err(
                *line,
                format!("the first row must be at time 0, found {}", v[0]),
            ))
        }
        _ => {}
    }
    Ok(rows
        .into_iter()
        .map(|(_, v)| (v[0], Vector3::new(v[1], v[2], v[3])))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors_name_line_and_column() {
        let imu = ImuRecord {
            format: ImuFormat::Increments,
            times_s: vec![0.0, 0.01, 0.02, 0.03],
            gyro: vec![Vector3::new(1e-3, -2.0, 0.1); 4],
            accel: vec![Vector3::new(0.5, 9.8, -1.0 / 3.0); 4],
        };
        let text = format_imu_csv(&imu);
        assert_eq!(parse_imu_csv(&text).unwrap(), imu);
        let bad = text.replace("0.02,", "0.02,abc,");
        let bad = bad.replacen("abc,0.001,", "abc,", 1);
        let e = parse_imu_csv(&bad).unwrap_err();
        assert_eq!((e.line, e.column), (4, 2), "{e}");
        let e = parse_imu_csv("time_s,gyro_x_rad_s\n").unwrap_err();
        assert!(
            e.to_string().contains("missing column `gyro_y_rad_s`"),
            "{e}"
        );
        let fixes = vec![Fix {
            t_s: 0.5,
            x_e: Vector3::new(1.0, 2.0, 3.0),
        }];
        let e = parse_fixes_csv(&format_fixes_csv(&fixes), Some((0.0, 0.03))).unwrap_err();
        assert_eq!((e.line, e.column), (2, 1), "{e}");
    }

    fn imu_text(times: &[f64]) -> String {
        let mut s = String::from(IMU_RATES_HEADER);
        s.push('\n');
        for t in times {
            s.push_str(&format!("{t},0.1,0,0,0,0,-9.8\n"));
        }
        s
    }

    /// A repeated time with other readings is refused, naming its line and column, like a
    /// decreasing one; a row that repeats the row before exactly is dropped and counted.
    #[test]
    fn equal_and_decreasing_times_name_line_and_column() {
        let (rec, report) = read_imu_csv(
            imu_text(&[0.0, 0.01, 0.02, 0.02, 0.03]).as_bytes(),
            &ImuReadOptions::default(),
        )
        .unwrap();
        assert_eq!(rec.times_s, [0.0, 0.01, 0.02, 0.03]);
        assert_eq!(report.duplicates_dropped, 1);
        let text = imu_text(&[0.0, 0.01, 0.02, 0.02, 0.03]).replacen("0.02,0.1", "0.02,0.2", 1);
        let e = parse_imu_csv(&text).unwrap_err();
        assert_eq!((e.line, e.column), (5, 1), "{e}");
        assert!(e.to_string().contains("repeats the time of line 4"), "{e}");
        let e = parse_imu_csv(&imu_text(&[0.0, 0.01, 0.02, 0.015, 0.03])).unwrap_err();
        assert_eq!((e.line, e.column), (5, 1), "{e}");
        assert!(e.to_string().contains("does not increase"), "{e}");
        let fixes = format!("{FIXES_HEADER}\n0.1,1,2,3\n0.1,1,2,3\n");
        let e = parse_fixes_csv(&fixes, None).unwrap_err();
        assert_eq!((e.line, e.column), (3, 1), "{e}");
    }

    /// The gap limit is checked where the options are made: NaN, negative or beyond the limit
    /// is an error naming `max_gap_s`, never a reader that silently bridges every gap.
    #[test]
    fn bridging_refuses_what_is_out_of_range() {
        for bad in [f64::NAN, -1e-3, 1000.5, f64::INFINITY] {
            let e = ImuReadOptions::bridging(bad).unwrap_err();
            assert_eq!(e.name, "max_gap_s", "{bad}");
            assert!(
                e.to_string().contains("allowed: 0 ≤ max_gap_s ≤ 1000 s"),
                "{e}"
            );
        }
        for good in [0.0, 0.05, ImuReadOptions::MAX_GAP_LIMIT_S] {
            assert_eq!(ImuReadOptions::bridging(good).unwrap().max_gap_s(), good);
        }
    }

    /// Gaps: refused by default, bridged and counted up to `max_gap_s`; the error names the
    /// line of the sample after the gap, also after blank lines.
    #[test]
    fn gaps_are_refused_or_bridged_and_counted() {
        let mut t: Vec<f64> = (0..20).map(|k| k as f64 * 0.01).collect();
        t.retain(|x| !(0.045..0.075).contains(x)); // 0.05, 0.06, 0.07 dropped
        t.retain(|x| (x - 0.15).abs() > 1e-9); // 0.15 dropped
        let mut text = imu_text(&t);
        text.insert_str(text.find('\n').unwrap() + 1, "\n\n"); // two blank lines
        let e = parse_imu_csv(&text).unwrap_err();
        assert!(e.is_gap(), "{e}");
        // Header, two blank lines, samples 0.00..0.04 on lines 4..8, 0.08 on line 9.
        assert_eq!((e.line, e.column), (9, 1), "{e}");
        assert!(
            e.to_string()
                .contains("gap of 0.04 s after t = 0.04 s (line 8)"),
            "{e}"
        );
        let opts = ImuReadOptions::bridging(0.05).unwrap();
        let (rec, report) = read_imu_csv(text.as_bytes(), &opts).unwrap();
        assert_eq!(rec.times_s, t);
        assert_eq!(report.gaps_bridged, 2);
        assert!((report.longest_gap_s - 0.04).abs() < 1e-12);
        assert!((report.median_interval_s - 0.01).abs() < 1e-12);
        let opts = ImuReadOptions::bridging(0.03).unwrap();
        let e = read_imu_csv(text.as_bytes(), &opts).unwrap_err();
        assert!(e.to_string().contains("bridged up to 0.03 s"), "{e}");
    }

    /// Values beyond the plausible ranges name line, column and the bound.
    #[test]
    fn implausible_values_name_the_bound() {
        let text = imu_text(&[0.0, 0.01, 0.02, 0.03]).replacen("0.01,0.1,", "0.01,1e300,", 1);
        let e = parse_imu_csv(&text).unwrap_err();
        assert_eq!((e.line, e.column), (3, 2), "{e}");
        assert!(e.to_string().contains("allowed: |value| ≤ 10000"), "{e}");
        let e = parse_fixes_csv(&format!("{FIXES_HEADER}\n0.1,1,2e12,3\n"), None).unwrap_err();
        assert_eq!((e.line, e.column), (2, 3), "{e}");
        let e = parse_imu_csv(&imu_text(&[0.0, 1e11, 2e11, 3e11])).unwrap_err();
        assert_eq!((e.line, e.column), (3, 1), "{e}");
        // Not UTF-8: an error, not a panic.
        let e = read_imu_csv(&b"time_s\xff\n"[..], &ImuReadOptions::default()).unwrap_err();
        assert_eq!(e.line, 1, "{e}");
    }

    #[test]
    fn rate_csv_round_trips_and_rejects_bad_rows() {
        let rates = vec![
            (0.0, Vector3::zeros()),
            (0.4027682889217683, Vector3::new(0.8, -0.4, 0.0)),
            (0.8055365778435366, Vector3::new(-0.8, 0.4, 0.4)),
        ];
        assert_eq!(parse_rate_csv(&format_rate_csv(&rates)).unwrap(), rates);
        let bad = |t: &str| parse_rate_csv(t).unwrap_err();
        assert_eq!(
            bad("time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,0,0,0\n0.4,x,0,0\n").line,
            3
        );
        assert_eq!(
            bad(
                "time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,0,0,0\n0.4,1,0,0\n0.2,0,0,0\n"
            )
            .line,
            4
        );
        assert_eq!(bad("t,w\n").line, 1);
        assert_eq!(
            bad("time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,nan,0,0\n").column,
            2
        );
    }
}
