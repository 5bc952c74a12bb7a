//! The EuRoC MAV / TUM-VI / Kalibr IMU CSV (`mav0/imu0/data.csv`): a header
//! `#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]`
//! (Kalibr's `timestamp,omega_x,…,alpha_z` too), then per sample an integer time stamp in ns
//! and the gyro's rates (rad/s) and the accelerometer's specific force (m/s²) in the sensor
//! frame S, taken as slewcal's platform frame P. The stamps stay integers until they become
//! seconds ([`crate::sim::samples`]), so Unix stamps lose no ns with `TimeZero::FirstSample`.

use super::{first_line, open_text, text_error, ImuFileError, ImuFileOptions, ImuFileReader};
use crate::sim::csv::data_err;
use crate::sim::recorded::{ImuFormat, ImuReadReport, ImuRecord};
use crate::sim::samples::{SampleError, SampleSink, Stamp};
use std::path::Path;

/// The EuRoC / TUM-VI / Kalibr IMU CSV.
pub struct Euroc;

/// The column names accepted after the time stamp (without the unit), per column: EuRoC's
/// and TUM-VI's, and Kalibr's.
const NAMES: [[&str; 2]; 6] = [
    ["w_RS_S_x", "omega_x"],
    ["w_RS_S_y", "omega_y"],
    ["w_RS_S_z", "omega_z"],
    ["a_RS_S_x", "alpha_x"],
    ["a_RS_S_y", "alpha_y"],
    ["a_RS_S_z", "alpha_z"],
];
const UNITS: [&str; 6] = [
    "[rad s^-1]",
    "[rad s^-1]",
    "[rad s^-1]",
    "[m s^-2]",
    "[m s^-2]",
    "[m s^-2]",
];

/// The columns as messages name them.
const COLUMNS: [&str; 7] = [
    "#timestamp [ns]",
    "w_RS_S_x [rad s^-1]",
    "w_RS_S_y [rad s^-1]",
    "w_RS_S_z [rad s^-1]",
    "a_RS_S_x [m s^-2]",
    "a_RS_S_y [m s^-2]",
    "a_RS_S_z [m s^-2]",
];

fn is_timestamp(field: &str) -> bool {
    let f = field.trim().trim_start_matches('#').trim_start();
    f == "timestamp" || f.starts_with("timestamp ") || f.starts_with("timestamp[")
}

impl ImuFileReader for Euroc {
    fn name(&self) -> &'static str {
        "euroc"
    }
    fn description(&self) -> &'static str {
        "EuRoC / TUM-VI / Kalibr CSV (header `#timestamp [ns],w_RS_S_x [rad s^-1],…,a_RS_S_z [m s^-2]`)"
    }
    fn detect(&self, head: &[u8]) -> bool {
        first_line(head).is_some_and(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            fields.len() == 7 && is_timestamp(fields[0])
        })
    }
    fn read(
        &self,
        path: &Path,
        options: &ImuFileOptions,
    ) -> Result<(ImuRecord, ImuReadReport), ImuFileError> {
        let data = |source| ImuFileError::Data {
            path: path.to_path_buf(),
            source,
        };
        let mut lines = open_text(path)?;
        if !lines.next_line().map_err(data)? {
            return Err(data(data_err(
                1,
                1,
                None,
                format!("empty file (expected the header `{}`)", COLUMNS.join(",")),
            )));
        }
        check_header(&lines.buf)
            .map_err(|(column, message)| data(data_err(lines.line, column, None, message)))?;
        let mut sink = SampleSink::new(ImuFormat::Rates, "line", options.time_zero, options.counts);
        let mut last = lines.line;
        while lines.next_line().map_err(data)? {
            let line = lines.line;
            let (ns, v) = parse_row(&lines.buf).map_err(|e| text_error(path, line, e, &COLUMNS))?;
            sink.push(line, Stamp::Nanos(ns), v)
                .map_err(|e| text_error(path, line, e, &COLUMNS))?;
            last = line;
        }
        sink.finish(&options.read, self.name(), last + 1)
            .map_err(|(line, e)| text_error(path, line, e, &COLUMNS))
    }
}

/// The header's columns: a time stamp, then the gyro's x, y, z and the accelerometer's; the
/// error's column (1-based) and message.
fn check_header(line: &str) -> Result<(), (usize, String)> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    let want = COLUMNS.join(",");
    if !is_timestamp(fields[0]) {
        return Err((
            1,
            format!(
                "column `{}` where `#timestamp [ns]` is expected; the header must be `{want}`",
                fields[0]
            ),
        ));
    }
    if fields.len() != 7 {
        return Err((
            fields.len().min(7) + 1,
            format!(
                "{} columns where 7 are expected; the header must be `{want}`",
                fields.len()
            ),
        ));
    }
    for (k, f) in fields[1..].iter().enumerate() {
        let (name, unit) = match f.find('[') {
            Some(i) => (f[..i].trim(), Some(f[i..].trim())),
            None => (*f, None),
        };
        if !NAMES[k].contains(&name) || unit.is_some_and(|u| u != UNITS[k]) {
            return Err((
                k + 2,
                format!(
                    "column `{f}` where `{}` (or Kalibr's `{}`) is expected; the header must be `{want}`",
                    COLUMNS[k + 1],
                    NAMES[k][1]
                ),
            ));
        }
    }
    Ok(())
}

/// A row: its stamp (ns) and six readings; an error names its field (0 the stamp).
fn parse_row(line: &str) -> Result<(i64, [f64; 6]), SampleError> {
    let mut fields = line.split(',').map(str::trim);
    let ts = fields.next().unwrap_or("");
    let ns: i64 = ts.parse().map_err(|_| SampleError {
        field: Some(0),
        message: format!("`{ts}` is not an integer time stamp in ns"),
    })?;
    let mut v = [0.0; 6];
    let mut n = 0;
    for (k, f) in fields.enumerate() {
        if k >= 6 {
            return Err(SampleError {
                field: None,
                message: format!("{} values where the header has 7", line.split(',').count()),
            });
        }
        v[k] = f.parse().map_err(|_| SampleError {
            field: Some(k + 1),
            message: format!("`{f}` is not a number"),
        })?;
        n += 1;
    }
    if n < 6 {
        return Err(SampleError {
            field: Some(n + 1),
            message: format!("missing value: {} of 7 columns", n + 1),
        });
    }
    Ok((ns, v))
}
