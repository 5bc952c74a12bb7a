//! The IMU log formats against files their own tools' libraries write: ROS 2 bags in MCAP
//! written by the `mcap` crate's `Writer` (the messages' CDR packed here byte by byte from the
//! CDR rules, not by the reader's serde), an EuRoC-layout CSV, and slewcal's CSV, all holding
//! the same samples: every reader must return them bit for bit. Then the bag readers' choices
//! (topic, stamp, time zero), duplicates and disorder. (ROS 1 bags from `rosbags` and MCAP
//! from `mcap-ros2-support` are checked in the Python package's tests.)

use slewcal::sim::imu_file::{read_imu_file, ImuFileError, ImuFileOptions, StampSource};
use slewcal::sim::recorded::{format_imu_csv, ImuFormat, ImuReadOptions, ImuRecord, TimeZero};
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::Path;

/// A sample: stamp (ns), gyro xyz (rad/s), accel xyz (m/s²).
pub type Sample = (i64, [f64; 6]);

/// `n` samples at 100 Hz from `t0_ns`, with readings whose every bit matters (no short
/// decimal form).
pub fn samples(n: usize, t0_ns: i64) -> Vec<Sample> {
    (0..n)
        .map(|k| {
            let x = k as f64;
            (
                t0_ns + k as i64 * 10_000_000,
                [
                    0.8 * (0.37 * x).sin() + 1.234567891234e-5,
                    -0.4 * (0.11 * x).cos(),
                    std::f64::consts::PI / 7.0 + 1e-9 * x,
                    0.05 * (0.2 * x).sin() - 1.0 / 3.0,
                    9.80665 * (1.0 + 1e-7 * x),
                    -2.0f64.sqrt() * 1e-3,
                ],
            )
        })
        .collect()
}

/// A ROS 2 `sensor_msgs/msg/Imu` in little-endian CDR, packed by the rules: the 4-byte
/// encapsulation header, then each field at a multiple of its size from the end of that header.
pub fn cdr_imu(ns: i64, v: &[f64; 6], frame_id: &str) -> Vec<u8> {
    let mut b = vec![0x00, 0x01, 0x00, 0x00];
    let align = |b: &mut Vec<u8>, n: usize| {
        while !(b.len() - 4).is_multiple_of(n) {
            b.push(0);
        }
    };
    b.extend_from_slice(&((ns.div_euclid(1_000_000_000)) as i32).to_le_bytes());
    b.extend_from_slice(&(ns.rem_euclid(1_000_000_000) as u32).to_le_bytes());
    b.extend_from_slice(&(frame_id.len() as u32 + 1).to_le_bytes());
    b.extend_from_slice(frame_id.as_bytes());
    b.push(0);
    align(&mut b, 8);
    let mut f = [0.0f64; 37];
    f[3] = 1.0; // orientation w
    f[4] = -1.0; // orientation_covariance[0]: "no orientation"
    f[13..16].copy_from_slice(&v[..3]);
    f[25..28].copy_from_slice(&v[3..]);
    for x in f {
        b.extend_from_slice(&x.to_le_bytes());
    }
    b
}

/// The IMU message definition rosbag2 stores as the schema (its text is not read).
const IMU_MSG: &str = "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n";

/// An MCAP file as rosbag2 writes one, by the `mcap` crate's writer (zstd chunks, its
/// default): the samples on `topic`, logged `log_delay_ns` after their stamps, plus a
/// non-IMU topic; `extra` adds a second IMU topic.
pub fn write_mcap(
    path: &Path,
    topic: &str,
    samples: &[Sample],
    log_delay_ns: i64,
    extra: Option<&str>,
) {
    let file = std::fs::File::create(path).unwrap();
    let mut w = mcap::Writer::new(BufWriter::new(file)).unwrap();
    let imu = w
        .add_schema("sensor_msgs/msg/Imu", "ros2msg", IMU_MSG.as_bytes())
        .unwrap();
    let string = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        .unwrap();
    let meta = BTreeMap::new();
    let ch = w.add_channel(imu, topic, "cdr", &meta).unwrap();
    let other = w.add_channel(string, "/rosout_text", "cdr", &meta).unwrap();
    let second = extra.map(|t| w.add_channel(imu, t, "cdr", &meta).unwrap());
    for (k, (ns, v)) in samples.iter().enumerate() {
        let header = |channel_id| mcap::records::MessageHeader {
            channel_id,
            sequence: k as u32,
            log_time: (ns + log_delay_ns) as u64,
            publish_time: (ns + log_delay_ns) as u64,
        };
        w.write_to_known_channel(&header(ch), &cdr_imu(*ns, v, "imu_link"))
            .unwrap();
        if k % 10 == 0 {
            w.write_to_known_channel(&header(other), &[0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0])
                .unwrap();
        }
        if let Some(s) = second {
            w.write_to_known_channel(&header(s), &cdr_imu(*ns, v, "imu1"))
                .unwrap();
        }
    }
    w.finish().unwrap();
}

/// The EuRoC layout: its header, then `stamp,w xyz,a xyz` with round-trip precision.
pub fn write_euroc(path: &Path, samples: &[Sample]) {
    let mut f = BufWriter::new(std::fs::File::create(path).unwrap());
    writeln!(f, "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]").unwrap();
    for (ns, v) in samples {
        writeln!(
            f,
            "{ns},{:?},{:?},{:?},{:?},{:?},{:?}",
            v[0], v[1], v[2], v[3], v[4], v[5]
        )
        .unwrap();
    }
}

/// What the samples are as a record: t = ns / 1e9 (s).
fn record(samples: &[Sample]) -> ImuRecord {
    ImuRecord {
        format: ImuFormat::Rates,
        times_s: samples.iter().map(|(ns, _)| *ns as f64 / 1e9).collect(),
        gyro: samples
            .iter()
            .map(|(_, v)| nalgebra::Vector3::new(v[0], v[1], v[2]))
            .collect(),
        accel: samples
            .iter()
            .map(|(_, v)| nalgebra::Vector3::new(v[3], v[4], v[5]))
            .collect(),
    }
}

/// Every number of two records, bit for bit.
pub fn same_bits(a: &ImuRecord, b: &ImuRecord) -> bool {
    let bits = |r: &ImuRecord| -> Vec<u64> {
        r.times_s
            .iter()
            .copied()
            .chain(
                r.gyro
                    .iter()
                    .chain(&r.accel)
                    .flat_map(|v| v.iter().copied()),
            )
            .map(f64::to_bits)
            .collect()
    };
    a.format == b.format && bits(a) == bits(b)
}

fn read(
    path: &Path,
    options: &ImuFileOptions,
) -> (ImuRecord, slewcal::sim::recorded::ImuReadReport) {
    read_imu_file(path, options).unwrap_or_else(|e| {
        panic!(
            "{e}: {:?}",
            std::error::Error::source(&e).map(|s| s.to_string())
        )
    })
}

#[test]
fn xval_every_format_reads_the_same_samples_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let s = samples(200, 0);
    let truth = record(&s);
    let csv = dir.path().join("imu.csv");
    std::fs::write(&csv, format_imu_csv(&truth)).unwrap();
    let euroc = dir.path().join("data.csv");
    write_euroc(&euroc, &s);
    let bag = dir.path().join("imu.mcap");
    write_mcap(&bag, "/imu0", &s, 2_500_000, None);
    let options = ImuFileOptions::default();
    for (path, format) in [
        (&csv, "slewcal_csv"),
        (&euroc, "euroc"),
        (&bag, "mcap_ros2"),
    ] {
        let (rec, report) = read(path, &options);
        assert_eq!(report.file_format, format);
        assert_eq!(report.duplicates_dropped, 0);
        assert!(same_bits(&rec, &truth), "{format}");
        // Forcing the format reads the same.
        let forced = ImuFileOptions {
            format: Some(format.into()),
            ..ImuFileOptions::default()
        };
        assert!(same_bits(&read(path, &forced).0, &truth), "{format} forced");
    }
    // The log time: the stamps 2.5 ms later.
    let log = ImuFileOptions {
        stamp: StampSource::Log,
        ..ImuFileOptions::default()
    };
    let (rec, _) = read(&bag, &log);
    let later: Vec<Sample> = s.iter().map(|(ns, v)| (ns + 2_500_000, *v)).collect();
    assert!(same_bits(&rec, &record(&later)));
    // A CSV has no log time.
    let e = read_imu_file(&euroc, &log).unwrap_err();
    assert!(
        matches!(
            e,
            ImuFileError::Option {
                option: "stamp",
                ..
            }
        ),
        "{e}"
    );
}

/// Unix stamps counted from the first sample keep every ns: the same record as stamps from 0,
/// from the EuRoC CSV and from the bag.
#[test]
fn xval_unix_stamps_from_the_first_sample_are_the_samples_from_zero() {
    let dir = tempfile::tempdir().unwrap();
    let unix = 1_700_000_000_123_456_789;
    let truth = record(&samples(50, 0));
    let s = samples(50, unix);
    let euroc = dir.path().join("data.csv");
    write_euroc(&euroc, &s);
    let bag = dir.path().join("imu.mcap");
    write_mcap(&bag, "/imu0", &s, 0, None);
    let first = ImuFileOptions {
        time_zero: TimeZero::FirstSample,
        ..ImuFileOptions::default()
    };
    for path in [&euroc, &bag] {
        assert!(same_bits(&read(path, &first).0, &truth));
        // As Unix seconds the f64 resolves only 0.24 µs: not the same record.
        let (rec, _) = read(path, &ImuFileOptions::default());
        assert!((rec.times_s[0] - 1_700_000_000.123_456_7).abs() < 3e-7);
    }
}

/// The only IMU topic by default; with two, an error naming both until one is chosen; a topic
/// of another type, or one not there, is an error naming the topics there are.
#[test]
fn xval_the_topic_is_the_only_imu_topic_or_the_one_named() {
    let dir = tempfile::tempdir().unwrap();
    let s = samples(20, 0);
    let bag = dir.path().join("two.mcap");
    write_mcap(&bag, "/imu0", &s, 0, Some("/imu1"));
    let e = read_imu_file(&bag, &ImuFileOptions::default()).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(
            e,
            ImuFileError::Option {
                option: "topic",
                ..
            }
        ),
        "{text}"
    );
    assert!(text.contains("`/imu0`, `/imu1`"), "{text}");
    let topic = |t: &str| ImuFileOptions {
        topic: Some(t.into()),
        ..ImuFileOptions::default()
    };
    assert!(same_bits(&read(&bag, &topic("/imu1")).0, &record(&s)));
    let e = read_imu_file(&bag, &topic("/rosout_text"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("holds std_msgs/msg/String, not IMU messages"),
        "{e}"
    );
    let e = read_imu_file(&bag, &topic("/imu2"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no messages on topic `/imu2`") && e.contains("`/rosout_text`"),
        "{e}"
    );
}

/// An exact duplicate message is dropped and counted; one out of order is refused naming its
/// index among the topic's messages.
#[test]
fn xval_duplicates_are_dropped_and_disorder_names_the_message() {
    let dir = tempfile::tempdir().unwrap();
    let s = samples(30, 0);
    let mut dup = s.clone();
    dup.insert(8, s[7]);
    dup.insert(20, s[18]);
    let bag = dir.path().join("dup.mcap");
    write_mcap(&bag, "/imu", &dup, 0, None);
    let (rec, report) = read(&bag, &ImuFileOptions::default());
    assert!(same_bits(&rec, &record(&s)));
    assert_eq!(report.duplicates_dropped, 2);
    let mut swapped = s.clone();
    swapped.swap(12, 13);
    write_mcap(&bag, "/imu", &swapped, 0, None);
    let e = read_imu_file(&bag, &ImuFileOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("message 13 of topic `/imu` (counted from 0): header.stamp: time 0.12 s does not increase (message 12: 0.13 s)"),
        "{e}"
    );
    // The same stamp with other readings is not a duplicate.
    let mut other = s.clone();
    other[5].0 = other[4].0;
    write_euroc(&dir.path().join("e.csv"), &other);
    let e = read_imu_file(&dir.path().join("e.csv"), &ImuFileOptions::default()).unwrap_err();
    let ImuFileError::Data { source, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!((source.line, source.column), (7, 1), "{source}");
    assert!(
        source
            .message
            .contains("repeats the time of line 6 with other readings"),
        "{source}"
    );
}

/// Bad input names the file, the line and column or the message, and what was expected.
#[test]
fn xval_bad_logs_name_the_place_and_what_is_expected() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x");
    let data_error = |text: &str| {
        std::fs::write(&p, text).unwrap();
        match read_imu_file(&p, &ImuFileOptions::default()).unwrap_err() {
            ImuFileError::Data { source, .. } => source,
            e => panic!("{e}"),
        }
    };
    let h = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]";
    let e = data_error(&format!("{h}\n1000,0,0,0,0,0,9.8\n1.5e9,0,0,0,0,0,9.8\n"));
    assert_eq!((e.line, e.column), (3, 1), "{e}");
    assert!(e.message.contains("not an integer time stamp in ns"), "{e}");
    let e = data_error(&format!("{h}\n1000,0,0,x,0,0,9.8\n"));
    assert_eq!(
        (e.line, e.column, e.column_name.as_deref()),
        (2, 4, Some("w_RS_S_z [rad s^-1]")),
        "{e}"
    );
    let e = data_error(&h.replace("a_RS_S_y [m s^-2]", "a_RS_S_y [g]"));
    assert_eq!((e.line, e.column), (1, 6), "{e}");
    assert!(e.message.contains("`a_RS_S_y [m s^-2]`"), "{e}");
    // A truncated bag: the mcap reader's error, after the messages it read.
    let bag = dir.path().join("cut.mcap");
    write_mcap(&bag, "/imu", &samples(500, 0), 0, None);
    let bytes = std::fs::read(&bag).unwrap();
    std::fs::write(&bag, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_imu_file(&bag, &ImuFileOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cut.mcap") && e.contains("not a readable MCAP file"),
        "{e}"
    );
    // Not a known format: the formats and what they look like.
    std::fs::write(&p, "hello\n").unwrap();
    let e = read_imu_file(&p, &ImuFileOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not a known IMU log") && e.contains("euroc (EuRoC"),
        "{e}"
    );
    // A gap in a bag names the message after it.
    let mut s = samples(40, 0);
    s.drain(20..23);
    write_mcap(&bag, "/imu", &s, 0, None);
    let e = read_imu_file(&bag, &ImuFileOptions::default()).unwrap_err();
    assert!(e.is_gap(), "{e}");
    assert!(
        e.to_string().contains("message 20 of topic `/imu`")
            && e.to_string().contains("(message 19)"),
        "{e}"
    );
    let bridged = ImuFileOptions {
        read: ImuReadOptions::bridging(0.05).unwrap(),
        ..ImuFileOptions::default()
    };
    assert_eq!(read(&bag, &bridged).1.gaps_bridged, 1);
}

/// imu_tk's pair: counts scaled, the two files in lockstep, each needed option named.
#[test]
fn xval_imu_tk_pairs_read_counts_into_the_same_samples() {
    use slewcal::sim::recorded::CountsScale;
    let dir = tempfile::tempdir().unwrap();
    let (acc, gyro) = (dir.path().join("acc.txt"), dir.path().join("gyro.txt"));
    // Counts as integers, scales powers of two: the readings are exact.
    let counts = CountsScale::new(2f64.powi(-14), 32768.0, 2f64.powi(-10), -16.0).unwrap();
    let mut a = String::new();
    let mut g = String::new();
    let mut want = Vec::new();
    for k in 0..20 {
        let t = k as f64 * 0.01;
        let (gc, ac) = (
            [32768.0 + k as f64, 32760.0, 33000.0],
            [-16.0, 100.0 + k as f64, 10042.0],
        );
        a.push_str(&format!("{t:e}   {} {} {}\n", ac[0], ac[1], ac[2]));
        g.push_str(&format!("{t:e} {} {} {}\n", gc[0], gc[1], gc[2]));
        want.push((
            t,
            [gc[0], gc[1], gc[2]].map(|c| (c - 32768.0) / 16384.0),
            ac.map(|c| (c + 16.0) / 1024.0),
        ));
    }
    std::fs::write(&acc, &a).unwrap();
    std::fs::write(&gyro, &g).unwrap();
    let options = ImuFileOptions {
        gyro_file: Some(gyro.clone()),
        counts: Some(counts),
        ..ImuFileOptions::default()
    };
    let (rec, report) = read(&acc, &options);
    assert_eq!(report.file_format, "imu_tk");
    for (k, (t, w, f)) in want.iter().enumerate() {
        assert_eq!(rec.times_s[k], *t);
        assert_eq!(rec.gyro[k].as_slice(), w);
        assert_eq!(rec.accel[k].as_slice(), f);
    }
    let e = read_imu_file(
        &acc,
        &ImuFileOptions {
            gyro_file: None,
            ..options.clone()
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ImuFileError::Option {
                option: "gyro_file",
                ..
            }
        ),
        "{e}"
    );
    let e = read_imu_file(
        &acc,
        &ImuFileOptions {
            counts: None,
            ..options.clone()
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ImuFileError::Option {
                option: "counts",
                ..
            }
        ),
        "{e}"
    );
    std::fs::write(&gyro, g.replacen("5e-2", "5.5e-2", 1)).unwrap();
    let e = read_imu_file(&acc, &options).unwrap_err();
    let ImuFileError::Data { path, source } = &e else {
        panic!("{e}")
    };
    assert_eq!(
        (path, source.line, source.column),
        (&gyro, 6, 1),
        "{source}"
    );
    assert!(
        source
            .message
            .contains("the accelerometer file's line 6 has 0.05 s"),
        "{source}"
    );
}
