//! Recorded IMU logs in the formats IMUs are recorded in, read into one [`ImuRecord`]: the one
//! entry point is [`read_imu_file`] (a path and [`ImuFileOptions`]; the format detected by
//! content or forced), and each format is one type implementing [`ImuFileReader`], registered
//! by one line in [`FORMATS`]:
//!
//! | name | file | stamps | readings |
//! |---|---|---|---|
//! | `slewcal_csv` | slewcal's IMU CSV, rates or increments ([`crate::sim::recorded`]) | `time_s` (s) | SI |
//! | `euroc` | the EuRoC / TUM-VI / Kalibr CSV, `#timestamp [ns],w_RS_S_x [rad s^-1],…,a_RS_S_z [m s^-2]` ([`euroc`]) | integer ns | rad/s, m/s² |
//! | `mcap_ros2` | a ROS 2 bag in MCAP, `sensor_msgs/msg/Imu` in CDR ([`mcap_ros2`]) | header stamp or log time (ns) | rad/s, m/s² |
//! | `rosbag1` | a ROS 1 bag (v2.0), `sensor_msgs/Imu` ([`rosbag1`]) | header stamp or record time (ns) | rad/s, m/s² |
//! | `imu_tk` | imu_tk's two ASCII files, `time x y z` per line, the accelerometer's and the gyro's ([`imu_tk`]) | s | raw counts |
//!
//! Every sample passes [`crate::sim::samples`]'s checks (finite, plausible, increasing; exact
//! duplicates dropped and counted; gaps). The readers stream: a text file one line at a time,
//! an MCAP file one chunk at a time (the `mcap` crate's streaming reader), a ROS 1 bag through
//! the `rosbag` crate's memory map of the file (pages of the file, not heap); what grows is the
//! record, 56 bytes per sample. A file that cannot be used is an [`ImuFileError`] naming the
//! file and the line (text) or the message's index among its topic's messages, counted from 0
//! (bags), and what was expected. No equations.

pub mod euroc;
pub mod imu_tk;
pub mod mcap_ros2;
mod ros;
pub mod rosbag1;
mod slewcal_csv;

use super::csv::{data_err, DataError};
use super::samples::{ImuReadOptions, ImuReadReport, ImuRecord, SampleError};
use crate::sim::recorded::{CountsScale, TimeZero};
use std::io::Read;
use std::path::{Path, PathBuf};

/// A format of IMU log: how it is recognized and read.
pub trait ImuFileReader: Sync {
    /// Its name (`--format` in the CLI, `file_format` in the read report).
    fn name(&self) -> &'static str;
    /// What its files look like, for messages.
    fn description(&self) -> &'static str;
    /// Whether a file that starts with `head` (its first bytes, up to 4 KiB) is of this format.
    fn detect(&self, head: &[u8]) -> bool;
    /// Whether its samples have a log time besides the header's stamp ([`StampSource::Log`]).
    fn has_log_time(&self) -> bool {
        false
    }
    /// Read the samples of `path`.
    fn read(
        &self,
        path: &Path,
        options: &ImuFileOptions,
    ) -> Result<(ImuRecord, ImuReadReport), ImuFileError>;
}

/// The formats, in the order detection tries them.
pub static FORMATS: &[&dyn ImuFileReader] = &[
    &mcap_ros2::McapRos2,
    &rosbag1::RosBag1,
    &slewcal_csv::SlewcalCsv,
    &euroc::Euroc,
    &imu_tk::ImuTk,
];

/// The names of [`FORMATS`].
pub fn format_names() -> Vec<&'static str> {
    FORMATS.iter().map(|f| f.name()).collect()
}

/// Which time stamp of a bag's message is the sample's time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StampSource {
    /// The message header's stamp (`header.stamp`): when the IMU sampled.
    #[default]
    Header,
    /// The time the recorder logged the message (MCAP's `log_time`, a ROS 1 record's `time`).
    Log,
}

/// How an IMU log is read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImuFileOptions {
    /// The format by name ([`format_names`]); `None`: detected by content.
    pub format: Option<String>,
    /// A bag's topic; `None`: its only topic of IMU messages.
    pub topic: Option<String>,
    /// A bag's stamp: the header's or the log time.
    pub stamp: StampSource,
    /// Where t = 0 lies: at the stamps' zero, or at the first sample.
    pub time_zero: TimeZero,
    /// Convert raw counts (imu_tk's files need it; any other file may hold counts too).
    pub counts: Option<CountsScale>,
    /// imu_tk's gyro file (the accelerometer's is the path read).
    pub gyro_file: Option<PathBuf>,
    /// Gaps bridged.
    pub read: ImuReadOptions,
}

/// An IMU log that could not be read or used.
#[derive(Debug, thiserror::Error)]
pub enum ImuFileError {
    #[error("cannot read data file {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A text file: `source` names the line and column.
    #[error("cannot use data file {}", path.display())]
    Data {
        path: PathBuf,
        #[source]
        source: DataError,
    },
    /// A bag: where (a message's index among its topic's messages, or the file) and why.
    #[error("cannot use data file {}: {place}: {message}", path.display())]
    Log {
        path: PathBuf,
        place: String,
        message: String,
    },
    /// An option the file needs, or one that does not apply to it (`format`, `topic`,
    /// `stamp`, `counts`, `gyro_file`).
    #[error("cannot use data file {}: {message}", path.display())]
    Option {
        path: PathBuf,
        option: &'static str,
        message: String,
    },
}

impl ImuFileError {
    /// Whether this is a gap longer than [`ImuReadOptions::max_gap_s`] (a caller may say how
    /// to bridge it).
    pub fn is_gap(&self) -> bool {
        match self {
            ImuFileError::Data { source, .. } => source.is_gap(),
            // A bag's message: `gap of …`, or after the field it names (`header.stamp: gap of …`).
            ImuFileError::Log { message, .. } => {
                let gap = |m: &str| m.starts_with(super::csv::GAP_MESSAGE);
                gap(message) || message.split_once(": ").is_some_and(|(_, m)| gap(m))
            }
            _ => false,
        }
    }
}

/// Read the IMU samples of `path` in the format `options.format` names, or the one its content
/// shows: the record (rates, or a slewcal CSV's increments) and the read report.
pub fn read_imu_file(
    path: &Path,
    options: &ImuFileOptions,
) -> Result<(ImuRecord, ImuReadReport), ImuFileError> {
    let reader = match &options.format {
        Some(name) => {
            *FORMATS
                .iter()
                .find(|f| f.name() == name)
                .ok_or_else(|| ImuFileError::Option {
                    path: path.to_path_buf(),
                    option: "format",
                    message: format!(
                        "format `{name}` is not known; allowed: {}",
                        format_names().join(", ")
                    ),
                })?
        }
        None => detect_format(path)?,
    };
    if options.stamp == StampSource::Log && !reader.has_log_time() {
        return Err(ImuFileError::Option {
            path: path.to_path_buf(),
            option: "stamp",
            message: format!(
                "a {} has no log time; allowed: the header's stamp (the log time is a bag's: {})",
                reader.description(),
                FORMATS
                    .iter()
                    .filter(|f| f.has_log_time())
                    .map(|f| f.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    if options.gyro_file.is_some() && reader.name() != imu_tk::ImuTk.name() {
        return Err(ImuFileError::Option {
            path: path.to_path_buf(),
            option: "gyro_file",
            message: format!(
                "a second (gyro) file goes with imu_tk's files only; this is a {}",
                reader.description()
            ),
        });
    }
    reader.read(path, options)
}

/// The format whose [`ImuFileReader::detect`] knows the first bytes of `path`.
pub fn detect_format(path: &Path) -> Result<&'static dyn ImuFileReader, ImuFileError> {
    let mut head = Vec::with_capacity(4096);
    std::fs::File::open(path)
        .and_then(|f| f.take(4096).read_to_end(&mut head))
        .map_err(|source| ImuFileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    FORMATS
        .iter()
        .copied()
        .find(|f| f.detect(&head))
        .ok_or_else(|| ImuFileError::Option {
            path: path.to_path_buf(),
            option: "format",
            message: format!(
                "not a known IMU log; expected one of: {}",
                FORMATS
                    .iter()
                    .map(|f| format!("{} ({})", f.name(), f.description()))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        })
}

/// The first line of `head` (without its line end, and without a UTF-8 byte-order mark), if
/// it is text.
fn first_line(head: &[u8]) -> Option<&str> {
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let end = head.iter().position(|&b| b == b'\n').unwrap_or(head.len());
    std::str::from_utf8(&head[..end])
        .ok()
        .map(|l| l.trim_end_matches('\r'))
}

/// Open `path` for reading line by line.
fn open_text(
    path: &Path,
) -> Result<crate::sim::csv::TextLines<std::io::BufReader<std::fs::File>>, ImuFileError> {
    std::fs::File::open(path)
        .map(|f| crate::sim::csv::TextLines::new(std::io::BufReader::new(f)))
        .map_err(|source| ImuFileError::Read {
            path: path.to_path_buf(),
            source,
        })
}

/// A text file's error at `line`, with the column named by `columns[field]`.
fn text_error(path: &Path, line: usize, e: SampleError, columns: &[&str]) -> ImuFileError {
    ImuFileError::Data {
        path: path.to_path_buf(),
        source: data_err(
            line,
            e.field.map_or(1, |f| f + 1),
            e.field.and_then(|f| columns.get(f).copied()),
            e.message,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each format's first bytes are known to its own detector only.
    #[test]
    fn each_format_is_detected_by_its_own_reader_only() {
        let heads: [(&str, &[u8]); 5] = [
            ("mcap_ros2", b"\x89MCAP0\r\n\x01..."),
            ("rosbag1", b"#ROSBAG V2.0\n\x04..."),
            (
                "slewcal_csv",
                b"time_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2\n0,0,0,0,0,0,0\n",
            ),
            (
                "euroc",
                b"#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n1403636579758555392,-0.099,0.14,0.02,8.1,-1.9,-2.4\n",
            ),
            ("imu_tk", b"  1.4053e+04   32300 32830 38420\n1.4054e+04 32301 32829 38421\n"),
        ];
        for (name, head) in heads {
            let found: Vec<&str> = FORMATS
                .iter()
                .filter(|f| f.detect(head))
                .map(|f| f.name())
                .collect();
            assert_eq!(found, [name], "{}", String::from_utf8_lossy(head));
        }
        assert!(FORMATS.iter().all(|f| !f.detect(b"hello\n")));
    }
}
