//! ROS 1 bags (format 2.0): the connections of type `sensor_msgs/Imu`, read with the `rosbag`
//! crate (which maps the file into memory and decompresses bz2 or lz4 chunks one at a time),
//! each message decoded from ROS 1's serialization. A sample's time is the message header's
//! stamp, or the record's `time` (when the recorder received it).

use super::mcap_ros2::field_message;
use super::ros::{log_time_ns, message_error, ros1_imu, TopicChoice};
use super::{ImuFileError, ImuFileOptions, ImuFileReader, StampSource};
use crate::sim::recorded::{ImuFormat, ImuReadReport, ImuRecord};
use crate::sim::samples::{SampleSink, Stamp};
use rosbag::{ChunkRecord, IndexRecord, MessageRecord, RosBag};
use std::collections::BTreeMap;
use std::path::Path;

/// The type name of ROS 1's IMU message.
pub const IMU_TYPE: &str = "sensor_msgs/Imu";

/// A ROS 1 bag.
pub struct RosBag1;

impl ImuFileReader for RosBag1 {
    fn name(&self) -> &'static str {
        "rosbag1"
    }
    fn description(&self) -> &'static str {
        "ROS 1 bag, version 2.0 (sensor_msgs/Imu)"
    }
    fn detect(&self, head: &[u8]) -> bool {
        head.starts_with(b"#ROSBAG V2.0\n")
    }
    fn has_log_time(&self) -> bool {
        true
    }
    fn read(
        &self,
        path: &Path,
        options: &ImuFileOptions,
    ) -> Result<(ImuRecord, ImuReadReport), ImuFileError> {
        let bag = RosBag::new(path).map_err(|source| ImuFileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let broken = |place: String, e: rosbag::Error| ImuFileError::Log {
            path: path.to_path_buf(),
            place,
            message: format!("not a readable ROS 1 bag: {e}"),
        };
        // Connection id → (topic, type), from the index section and from the chunks.
        let mut connections: BTreeMap<u32, (String, String)> = BTreeMap::new();
        for r in bag.index_records() {
            if let IndexRecord::Connection(c) =
                r.map_err(|e| broken("the index section".into(), e))?
            {
                connections.insert(c.id, (c.topic.to_string(), c.tp.to_string()));
            }
        }
        let mut choice = TopicChoice::new(options.topic.as_deref());
        let mut sink = SampleSink::new(
            ImuFormat::Rates,
            "message",
            options.time_zero,
            options.counts,
        );
        let mut index = 0;
        for (k, record) in bag.chunk_records().enumerate() {
            let ChunkRecord::Chunk(chunk) =
                record.map_err(|e| broken(format!("chunk record {k}"), e))?
            else {
                continue;
            };
            for m in chunk.messages() {
                match m.map_err(|e| broken(format!("a message of chunk record {k}"), e))? {
                    MessageRecord::Connection(c) => {
                        connections.insert(c.id, (c.topic.to_string(), c.tp.to_string()));
                    }
                    MessageRecord::MessageData(m) => {
                        let Some((topic, tp)) = connections.get(&m.conn_id) else {
                            return Err(ImuFileError::Log {
                                path: path.to_path_buf(),
                                place: format!("chunk record {k}"),
                                message: format!(
                                    "a message on connection {}, which the bag does not declare",
                                    m.conn_id
                                ),
                            });
                        };
                        if !choice.take(path, topic, tp, tp == IMU_TYPE)? {
                            continue;
                        }
                        let (header_ns, v) =
                            ros1_imu(m.data).map_err(|e| message_error(path, topic, index, e))?;
                        let ns = match options.stamp {
                            StampSource::Header => header_ns,
                            StampSource::Log => log_time_ns(m.time)
                                .map_err(|e| message_error(path, topic, index, e))?,
                        };
                        sink.push(index, Stamp::Nanos(ns), v).map_err(|e| {
                            message_error(path, topic, index, field_message(e, options.stamp))
                        })?;
                        index += 1;
                    }
                }
            }
        }
        let topic = choice.found(path, IMU_TYPE)?;
        sink.finish(&options.read, self.name(), index)
            .map_err(|(i, e)| message_error(path, &topic, i, field_message(e, options.stamp)))
    }
}
