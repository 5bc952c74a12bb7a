//! imu_tk's ASCII data (Pretto and Grisetti's IMU calibration toolkit, `importAsciiData`): two
//! files, the accelerometer's and the gyro's, each line a time stamp and three raw readings
//! (`ts x y z`, separated by spaces, or by commas as imu_tk's `DATASET_COMMA_SEPARATED`); the
//! time in seconds (imu_tk's `TIMESTAMP_UNIT_SEC`, the unit of its test application), the
//! readings raw counts, converted by the reader's [`crate::sim::recorded::CountsScale`]. The
//! two files hold the same samples line by line (the same time stamps); the accelerometer's is
//! the path read, the gyro's is [`super::ImuFileOptions::gyro_file`].

use super::{first_line, open_text, ImuFileError, ImuFileOptions, ImuFileReader};
use crate::sim::csv::data_err;
use crate::sim::recorded::{ImuFormat, ImuReadReport, ImuRecord};
use crate::sim::samples::{SampleError, SampleSink, Stamp};
use std::path::Path;

/// imu_tk's accelerometer and gyro files.
pub struct ImuTk;

/// The four numbers of a line, or why not (the 1-based column).
fn parse_line(line: &str) -> Result<[f64; 4], (usize, String)> {
    let mut v = [0.0f64; 4];
    let mut n = 0;
    for f in line
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|f| !f.is_empty())
    {
        if n == 4 {
            return Err((5, "more than 4 values; expected `time x y z`".into()));
        }
        v[n] = f.parse().map_err(|_| {
            (
                n + 1,
                format!("`{f}` is not a number; expected `time x y z`"),
            )
        })?;
        if !v[n].is_finite() {
            return Err((n + 1, format!("`{f}` is not a finite number")));
        }
        n += 1;
    }
    if n < 4 {
        return Err((n + 1, format!("{n} values; expected 4, `time x y z`")));
    }
    Ok(v)
}

const COLUMNS: [&str; 4] = ["time", "x", "y", "z"];

impl ImuFileReader for ImuTk {
    fn name(&self) -> &'static str {
        "imu_tk"
    }
    fn description(&self) -> &'static str {
        "imu_tk ASCII pair (lines `time x y z` in raw counts, one file for the accelerometer, one for the gyro)"
    }
    fn detect(&self, head: &[u8]) -> bool {
        first_line(head).is_some_and(|l| parse_line(l).is_ok())
    }
    fn read(
        &self,
        path: &Path,
        options: &ImuFileOptions,
    ) -> Result<(ImuRecord, ImuReadReport), ImuFileError> {
        let need = |option, message: &str| ImuFileError::Option {
            path: path.to_path_buf(),
            option,
            message: message.into(),
        };
        let Some(gyro_path) = options.gyro_file.as_deref() else {
            return Err(need(
                "gyro_file",
                "imu_tk keeps the gyro in a second file; this one is read as the accelerometer's: give the gyro's file too",
            ));
        };
        if options.counts.is_none() {
            return Err(need(
                "counts",
                "imu_tk's files hold raw counts: give their nominal scale and offset",
            ));
        }
        let mut acc = open_text(path)?;
        let mut gyro = open_text(gyro_path)?;
        let err = |p: &Path, line: usize, column: usize, name: Option<&str>, message: String| {
            ImuFileError::Data {
                path: p.to_path_buf(),
                source: data_err(line, column, name, message),
            }
        };
        let mut sink = SampleSink::new(ImuFormat::Rates, "line", options.time_zero, options.counts);
        let mut last = 0;
        loop {
            let a = acc.next_line().map_err(|source| ImuFileError::Data {
                path: path.to_path_buf(),
                source,
            })?;
            let g = gyro.next_line().map_err(|source| ImuFileError::Data {
                path: gyro_path.to_path_buf(),
                source,
            })?;
            match (a, g) {
                (false, false) => break,
                (true, false) => {
                    return Err(err(gyro_path, gyro.line, 1, None, format!("the gyro file ends here, but the accelerometer file goes on at line {}: the two files must hold the same samples, line by line", acc.line)))
                }
                (false, true) => {
                    return Err(err(path, acc.line, 1, None, format!("the accelerometer file ends here, but the gyro file goes on at line {}: the two files must hold the same samples, line by line", gyro.line)))
                }
                (true, true) => {}
            }
            let va = parse_line(&acc.buf)
                .map_err(|(c, m)| err(path, acc.line, c, COLUMNS.get(c - 1).copied(), m))?;
            let vg = parse_line(&gyro.buf)
                .map_err(|(c, m)| err(gyro_path, gyro.line, c, COLUMNS.get(c - 1).copied(), m))?;
            if va[0].to_bits() != vg[0].to_bits() {
                return Err(err(
                    gyro_path,
                    gyro.line,
                    1,
                    Some("time"),
                    format!(
                        "time {} s where the accelerometer file's line {} has {} s: the two files must hold the same samples, line by line",
                        vg[0], acc.line, va[0]
                    ),
                ));
            }
            let raw = [vg[1], vg[2], vg[3], va[1], va[2], va[3]];
            sink.push(acc.line, Stamp::Seconds(va[0]), raw)
                .map_err(|e: SampleError| {
                    // Fields 1..=3 are the gyro file's x, y, z; 4..=6 the accelerometer's.
                    match e.field {
                        Some(f @ 1..=3) => {
                            err(gyro_path, gyro.line, f + 1, Some(COLUMNS[f]), e.message)
                        }
                        Some(f @ 4..=6) => {
                            err(path, acc.line, f - 2, Some(COLUMNS[f - 3]), e.message)
                        }
                        _ => err(path, acc.line, 1, Some("time"), e.message),
                    }
                })?;
            last = acc.line;
        }
        sink.finish(&options.read, self.name(), last + 1)
            .map_err(|(line, e)| err(path, line, 1, e.field.map(|_| "time"), e.message))
    }
}
