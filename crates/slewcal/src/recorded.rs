//! Recorded data: what a lab with a real centrifuge records, and what the truth simulator
//! ([`crate::sensor`]) writes — the input of the estimator ([`crate::estimate`]).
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
//! finite number, time that does not increase, a gap in the samples (an interval longer than
//! 1.5 times the median interval), too few rows, or a fix outside the IMU's time span is a
//! [`DataError`] naming the line and column (1-based, as an editor shows them).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Header of an IMU file of rates.
pub const IMU_RATES_HEADER: &str =
    "time_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2";
/// Header of an IMU file of increments.
pub const IMU_INCREMENTS_HEADER: &str =
    "time_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dv_x_m_s,dv_y_m_s,dv_z_m_s";
/// Header of a fixes file.
pub const FIXES_HEADER: &str = "time_s,x_m,y_m,z_m";

/// What the IMU rows hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuFormat {
    /// Rates sampled at the row's time: ω (rad/s), f (m/s²).
    Rates,
    /// Integrals over the interval ending at the row's time: Δθ (rad), Δv (m/s).
    Increments,
}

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
    }
}

/// A data file that could not be used; line and column are 1-based.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}{}: {message}", column_name.as_ref().map(|n| format!(" (`{n}`)")).unwrap_or_default())]
pub struct DataError {
    pub line: usize,
    pub column: usize,
    pub column_name: Option<String>,
    pub message: String,
}

fn data_err(line: usize, column: usize, name: Option<&str>, message: String) -> DataError {
    DataError {
        line,
        column,
        column_name: name.map(str::to_string),
        message,
    }
}

/// A row: its line number and values.
type Row = (usize, Vec<f64>);

/// Rows of a CSV with a fixed header: `(line number, values)`. Blank lines are skipped.
pub(crate) fn parse_table(text: &str, headers: &[&str]) -> Result<(usize, Vec<Row>), DataError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let (hline, header) = lines
        .next()
        .ok_or_else(|| data_err(1, 1, None, "empty file (expected a header)".into()))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let choice = headers
        .iter()
        .enumerate()
        .map(|(k, h)| (k, h.split(',').collect::<Vec<_>>()))
        .max_by_key(|(_, want)| cols.iter().zip(want).filter(|(a, b)| a == b).count())
        .expect("at least one header");
    let (k, want) = choice;
    if cols != want {
        let alternatives = headers
            .iter()
            .map(|h| format!("`{h}`"))
            .collect::<Vec<_>>()
            .join(" or ");
        // The first column that differs from the closest header.
        let c = (0..want.len().max(cols.len()))
            .find(|&c| cols.get(c) != want.get(c))
            .unwrap_or(0);
        let message = match (cols.get(c), want.get(c)) {
            (_, Some(w)) if !cols.contains(w) => format!("missing column `{w}`"),
            (Some(found), Some(w)) => format!("column `{found}` where `{w}` is expected"),
            (Some(found), None) => format!("unexpected column `{found}`"),
            (None, _) => "missing columns".into(),
        };
        return Err(data_err(
            hline,
            c + 1,
            None,
            format!("{message}; the header must be {alternatives}"),
        ));
    }
    let mut rows = Vec::new();
    for (line, l) in lines {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() < want.len() {
            let c = fields.len() + 1;
            return Err(data_err(
                line,
                c,
                Some(want[c - 1]),
                format!("missing value: {} of {} columns", fields.len(), want.len()),
            ));
        }
        if fields.len() > want.len() {
            return Err(data_err(
                line,
                want.len() + 1,
                None,
                format!(
                    "{} values where the header has {}",
                    fields.len(),
                    want.len()
                ),
            ));
        }
        let mut v = Vec::with_capacity(want.len());
        for (c, f) in fields.iter().enumerate() {
            let x: f64 = f.parse().map_err(|_| {
                data_err(line, c + 1, Some(want[c]), format!("`{f}` is not a number"))
            })?;
            if !x.is_finite() {
                return Err(data_err(
                    line,
                    c + 1,
                    Some(want[c]),
                    format!("`{f}` is not a finite number"),
                ));
            }
            v.push(x);
        }
        if let Some((pl, prev)) = rows.last().map(|(pl, r): &(usize, Vec<f64>)| (*pl, r[0])) {
            if v[0] <= prev {
                return Err(data_err(
                    line,
                    1,
                    Some(want[0]),
                    format!("time {} s does not increase (line {pl}: {prev} s)", v[0]),
                ));
            }
        }
        rows.push((line, v));
    }
    Ok((k, rows))
}

/// Parse an IMU file (rates or increments, by the header).
pub fn parse_imu_csv(text: &str) -> Result<ImuRecord, DataError> {
    let (k, rows) = parse_table(text, &[IMU_RATES_HEADER, IMU_INCREMENTS_HEADER])?;
    let format = [ImuFormat::Rates, ImuFormat::Increments][k];
    if rows.len() < 4 {
        return Err(data_err(
            rows.last().map_or(2, |r| r.0 + 1),
            1,
            None,
            format!("{} samples; at least 4 are needed", rows.len()),
        ));
    }
    // Gaps: an interval longer than 1.5 median intervals.
    let mut dt: Vec<f64> = rows.windows(2).map(|w| w[1].1[0] - w[0].1[0]).collect();
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    for w in rows.windows(2) {
        let h = w[1].1[0] - w[0].1[0];
        if h > 1.5 * median {
            return Err(data_err(
                w[1].0,
                1,
                Some("time_s"),
                format!(
                    "gap of {h} s after t = {} s (line {}); the sample interval is {median} s",
                    w[0].1[0], w[0].0
                ),
            ));
        }
    }
    Ok(ImuRecord {
        format,
        times_s: rows.iter().map(|r| r.1[0]).collect(),
        gyro: rows
            .iter()
            .map(|r| Vector3::new(r.1[1], r.1[2], r.1[3]))
            .collect(),
        accel: rows
            .iter()
            .map(|r| Vector3::new(r.1[4], r.1[5], r.1[6]))
            .collect(),
    })
}

/// Parse a fixes file; every fix must lie within `imu_span_s` (start, end) when given.
pub fn parse_fixes_csv(text: &str, imu_span_s: Option<(f64, f64)>) -> Result<Vec<Fix>, DataError> {
    let (_, rows) = parse_table(text, &[FIXES_HEADER])?;
    if rows.is_empty() {
        return Err(data_err(2, 1, None, "no fixes".into()));
    }
    if let Some((t0, t1)) = imu_span_s {
        for (line, v) in &rows {
            if v[0] <= t0 + 1e-9 || v[0] > t1 + 1e-9 {
                return Err(data_err(
                    *line,
                    1,
                    Some("time_s"),
                    format!(
                        "fix at {} s is outside the IMU's time span ({t0} s, {t1} s]",
                        v[0]
                    ),
                ));
            }
        }
    }
    Ok(rows
        .into_iter()
        .map(|(_, v)| Fix {
            t_s: v[0],
            x_e: Vector3::new(v[1], v[2], v[3]),
        })
        .collect())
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
}
