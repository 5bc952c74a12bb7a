//! What the two bag readers share: `sensor_msgs/Imu` decoded (ROS 2's CDR through serde and
//! `cdr-encoding`, ROS 1's little-endian serialization field by field), and the choice of the
//! topic. The sample is the message's `angular_velocity` (rad/s) and `linear_acceleration`
//! (m/s²), in the message's frame, taken as slewcal's platform frame P; the orientation and
//! the covariances are read past and not used.

use super::ImuFileError;
use std::collections::BTreeSet;
use std::path::Path;

/// The sample of one IMU message: its header stamp (ns) and gyro xyz, accel xyz.
pub(super) type ImuMessage = (i64, [f64; 6]);

mod cdr {
    use serde::Deserialize;

    #[derive(Deserialize)]
    pub struct Time {
        pub sec: i32,
        pub nanosec: u32,
    }
    #[derive(Deserialize)]
    pub struct Header {
        pub stamp: Time,
        #[allow(dead_code)]
        pub frame_id: String,
    }
    #[derive(Deserialize)]
    #[allow(dead_code)]
    pub struct Quaternion {
        pub x: f64,
        pub y: f64,
        pub z: f64,
        pub w: f64,
    }
    #[derive(Deserialize)]
    pub struct Vector3 {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }
    /// `sensor_msgs/msg/Imu`, its fields in the order of the message definition.
    #[derive(Deserialize)]
    #[allow(dead_code)]
    pub struct Imu {
        pub header: Header,
        pub orientation: Quaternion,
        pub orientation_covariance: [f64; 9],
        pub angular_velocity: Vector3,
        pub angular_velocity_covariance: [f64; 9],
        pub linear_acceleration: Vector3,
        pub linear_acceleration_covariance: [f64; 9],
    }
}

/// A ROS 2 `sensor_msgs/msg/Imu` in CDR: the 4-byte encapsulation header (plain CDR, little or
/// big endian), then the message.
pub(super) fn cdr_imu(data: &[u8]) -> Result<ImuMessage, String> {
    use byteorder::{BigEndian, LittleEndian};
    let (head, body) = data
        .split_at_checked(4)
        .ok_or_else(|| format!("{} bytes; a CDR message has a 4-byte header", data.len()))?;
    let decoded = match (head[0], head[1]) {
        (0, 1) => cdr_encoding::from_bytes::<cdr::Imu, LittleEndian>(body),
        (0, 0) => cdr_encoding::from_bytes::<cdr::Imu, BigEndian>(body),
        (a, b) => {
            return Err(format!(
                "CDR representation {a:#04x}{b:02x}; expected plain CDR (0x0001 little endian or 0x0000 big endian)"
            ))
        }
    };
    let (m, _) = decoded.map_err(|e| {
        format!(
            "not a sensor_msgs/msg/Imu in CDR ({} bytes): {e}",
            data.len()
        )
    })?;
    if m.header.stamp.nanosec >= 1_000_000_000 {
        return Err(format!(
            "header.stamp.nanosec = {}; allowed: < 1e9",
            m.header.stamp.nanosec
        ));
    }
    let ns = i64::from(m.header.stamp.sec) * 1_000_000_000 + i64::from(m.header.stamp.nanosec);
    let (w, a) = (&m.angular_velocity, &m.linear_acceleration);
    Ok((ns, [w.x, w.y, w.z, a.x, a.y, a.z]))
}

/// A ROS 1 `sensor_msgs/Imu`: header (seq u32, stamp secs u32 and nsecs u32, frame_id as a
/// u32 length and its bytes), orientation (4 f64), its covariance (9), angular_velocity (3),
/// its covariance (9), linear_acceleration (3), its covariance (9); little endian, unaligned.
pub(super) fn ros1_imu(data: &[u8]) -> Result<ImuMessage, String> {
    let u32_at = |i: usize| -> Option<u32> {
        data.get(i..i + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
    };
    let short = || format!("{} bytes: too short for a sensor_msgs/Imu", data.len());
    let (secs, nsecs, len) = match (u32_at(4), u32_at(8), u32_at(12)) {
        (Some(s), Some(n), Some(l)) => (s, n, l as usize),
        _ => return Err(short()),
    };
    let start = 16usize.checked_add(len).ok_or_else(short)?;
    let want = start + 37 * 8;
    if data.len() != want {
        return Err(format!(
            "{} bytes where a sensor_msgs/Imu with a {len}-byte frame_id has {want}",
            data.len()
        ));
    }
    if nsecs >= 1_000_000_000 {
        return Err(format!("header.stamp.nsecs = {nsecs}; allowed: < 1e9"));
    }
    let f = |k: usize| {
        let i = start + 8 * k;
        f64::from_le_bytes(data[i..i + 8].try_into().expect("8 bytes"))
    };
    // orientation 0..4, its covariance 4..13, angular_velocity 13..16, its covariance 16..25,
    // linear_acceleration 25..28.
    let ns = i64::from(secs) * 1_000_000_000 + i64::from(nsecs);
    Ok((ns, [f(13), f(14), f(15), f(25), f(26), f(27)]))
}

/// Which topic's messages are the samples: the one asked for, or the only topic of IMU
/// messages.
pub(super) struct TopicChoice<'a> {
    wanted: Option<&'a str>,
    chosen: Option<String>,
    imu_topics: BTreeSet<String>,
    other_topics: BTreeSet<String>,
}

impl<'a> TopicChoice<'a> {
    pub fn new(wanted: Option<&'a str>) -> Self {
        TopicChoice {
            wanted,
            chosen: None,
            imu_topics: BTreeSet::new(),
            other_topics: BTreeSet::new(),
        }
    }

    /// Whether a message on `topic` (of type `kind`; `is_imu` when it is the IMU message) is a
    /// sample; a second IMU topic when none was asked for, or an asked topic of another type,
    /// is an error.
    pub fn take(
        &mut self,
        path: &Path,
        topic: &str,
        kind: &str,
        is_imu: bool,
    ) -> Result<bool, ImuFileError> {
        if !is_imu {
            if self.wanted == Some(topic) {
                return Err(topic_error(
                    path,
                    format!("topic `{topic}` holds {kind}, not IMU messages"),
                ));
            }
            if !self.other_topics.contains(topic) {
                self.other_topics.insert(topic.to_string());
            }
            return Ok(false);
        }
        if !self.imu_topics.contains(topic) {
            self.imu_topics.insert(topic.to_string());
        }
        match (self.wanted, &self.chosen) {
            (Some(w), _) => Ok(w == topic),
            (None, Some(c)) if c == topic => Ok(true),
            (None, Some(c)) => Err(topic_error(
                path,
                format!(
                    "more than one topic of IMU messages (`{c}`, `{topic}`): name the topic to read"
                ),
            )),
            (None, None) => {
                self.chosen = Some(topic.to_string());
                Ok(true)
            }
        }
    }

    /// After the last message: an error when the topic asked for, or any IMU topic, was not
    /// found (naming the topics there are).
    pub fn found(&self, path: &Path, imu_type: &str) -> Result<String, ImuFileError> {
        let list = |s: &BTreeSet<String>| {
            if s.is_empty() {
                "none".to_string()
            } else {
                s.iter()
                    .map(|t| format!("`{t}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        match (self.wanted, &self.chosen) {
            (Some(w), _) if self.imu_topics.contains(w) => Ok(w.to_string()),
            (None, Some(c)) => Ok(c.clone()),
            (w, _) => Err(topic_error(
                path,
                format!(
                    "{}; topics of {imu_type}: {}; other topics: {}",
                    match w {
                        Some(w) => format!("no messages on topic `{w}`"),
                        None => format!("no {imu_type} messages"),
                    },
                    list(&self.imu_topics),
                    list(&self.other_topics)
                ),
            )),
        }
    }
}

fn topic_error(path: &Path, message: String) -> ImuFileError {
    ImuFileError::Option {
        path: path.to_path_buf(),
        option: "topic",
        message,
    }
}

/// A bag's message error at the `index`-th message of `topic` (counted from 0).
pub(super) fn message_error(
    path: &Path,
    topic: &str,
    index: usize,
    message: String,
) -> ImuFileError {
    ImuFileError::Log {
        path: path.to_path_buf(),
        place: format!("message {index} of topic `{topic}` (counted from 0)"),
        message,
    }
}

/// A stamp in ns that fits an i64, or the error.
pub(super) fn log_time_ns(t: u64) -> Result<i64, String> {
    i64::try_from(t).map_err(|_| format!("log time {t} ns is out of range; allowed: < 2^63 ns"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ROS 1 message laid out by hand from the message definition: the fields land where
    /// the decoder reads them.
    #[test]
    fn ros1_imu_reads_the_rates_and_forces() {
        let mut m = Vec::new();
        m.extend_from_slice(&7u32.to_le_bytes());
        m.extend_from_slice(&12u32.to_le_bytes());
        m.extend_from_slice(&345u32.to_le_bytes());
        m.extend_from_slice(&4u32.to_le_bytes());
        m.extend_from_slice(b"imu0");
        for k in 0..37 {
            m.extend_from_slice(&(k as f64).to_le_bytes());
        }
        let (ns, v) = ros1_imu(&m).unwrap();
        assert_eq!(ns, 12_000_000_345);
        assert_eq!(v, [13.0, 14.0, 15.0, 25.0, 26.0, 27.0]);
        assert!(ros1_imu(&m[..m.len() - 1])
            .unwrap_err()
            .contains("bytes where"));
        assert!(cdr_imu(&[0, 7, 0, 0]).unwrap_err().contains("plain CDR"));
    }
}
