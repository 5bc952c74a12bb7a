//! ROS 2 bags in MCAP (rosbag2's default storage since Iron): the channels whose schema is
//! `sensor_msgs/msg/Imu` with message encoding `cdr`, read with the `mcap` crate's streaming
//! reader (one chunk in memory at a time, zstd or lz4 chunks decompressed as they come) and
//! decoded with serde's CDR (`cdr-encoding`). A sample's time is the message header's stamp,
//! or MCAP's `log_time` (the recorder's clock).

use super::ros::{cdr_imu, log_time_ns, message_error, TopicChoice};
use super::{ImuFileError, ImuFileOptions, ImuFileReader, StampSource};
use crate::sim::recorded::{ImuFormat, ImuReadReport, ImuRecord};
use crate::sim::samples::{SampleError, SampleSink, Stamp};
use std::path::Path;

/// The schema name of ROS 2's IMU message.
pub const IMU_SCHEMA: &str = "sensor_msgs/msg/Imu";

/// A ROS 2 bag in MCAP.
pub struct McapRos2;

/// A sample's error, naming the message's field.
pub(super) fn field_message(e: SampleError, stamp: StampSource) -> String {
    let field = match (e.field, stamp) {
        (Some(0), StampSource::Header) => "header.stamp",
        (Some(0), StampSource::Log) => "log time",
        (Some(1), _) => "angular_velocity.x",
        (Some(2), _) => "angular_velocity.y",
        (Some(3), _) => "angular_velocity.z",
        (Some(4), _) => "linear_acceleration.x",
        (Some(5), _) => "linear_acceleration.y",
        (Some(6), _) => "linear_acceleration.z",
        _ => return e.message,
    };
    format!("{field}: {}", e.message)
}

impl ImuFileReader for McapRos2 {
    fn name(&self) -> &'static str {
        "mcap_ros2"
    }
    fn description(&self) -> &'static str {
        "ROS 2 bag in MCAP (sensor_msgs/msg/Imu in CDR)"
    }
    fn detect(&self, head: &[u8]) -> bool {
        head.starts_with(mcap::MAGIC)
    }
    fn has_log_time(&self) -> bool {
        true
    }
    fn read(
        &self,
        path: &Path,
        options: &ImuFileOptions,
    ) -> Result<(ImuRecord, ImuReadReport), ImuFileError> {
        let file = std::fs::File::open(path).map_err(|source| ImuFileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let reader = mcap::io::MessageReader::new(std::io::BufReader::with_capacity(1 << 16, file));
        let mut choice = TopicChoice::new(options.topic.as_deref());
        let mut sink = SampleSink::new(
            ImuFormat::Rates,
            "message",
            options.time_zero,
            options.counts,
        );
        let mut index = 0;
        for (read, m) in reader.enumerate() {
            let m = m.map_err(|e| ImuFileError::Log {
                path: path.to_path_buf(),
                place: format!("after {read} messages ({index} of them IMU samples)"),
                message: format!("not a readable MCAP file: {e}"),
            })?;
            let channel = &m.channel;
            let schema = channel
                .schema
                .as_ref()
                .map_or("no schema", |s| s.name.as_str());
            if !choice.take(path, &channel.topic, schema, schema == IMU_SCHEMA)? {
                continue;
            }
            let topic = &channel.topic;
            if channel.message_encoding != "cdr" {
                return Err(message_error(
                    path,
                    topic,
                    index,
                    format!(
                        "message encoding `{}`; expected `cdr`",
                        channel.message_encoding
                    ),
                ));
            }
            let (header_ns, v) =
                cdr_imu(&m.data).map_err(|e| message_error(path, topic, index, e))?;
            let ns = match options.stamp {
                StampSource::Header => header_ns,
                StampSource::Log => {
                    log_time_ns(m.log_time).map_err(|e| message_error(path, topic, index, e))?
                }
            };
            sink.push(index, Stamp::Nanos(ns), v)
                .map_err(|e| message_error(path, topic, index, field_message(e, options.stamp)))?;
            index += 1;
        }
        let topic = choice.found(path, IMU_SCHEMA)?;
        sink.finish(&options.read, self.name(), index)
            .map_err(|(i, e)| message_error(path, &topic, i, field_message(e, options.stamp)))
    }
}
