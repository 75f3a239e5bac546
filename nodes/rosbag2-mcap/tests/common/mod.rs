//! Shared helpers for the rosbag2-mcap tests: real CPR message payloads and a reference bag.
#![allow(dead_code)]

use std::path::Path;

use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Float64MultiArray, Header};
use cpr_msgs::RosMessage;
use rosbag2_mcap::{offered_qos_yaml, BagWriter, QosProfile, TopicId, TopicInfo, WriterOptions};

/// 2026-01-01T00:00:00Z in ns.
pub const T0: u64 = 1_767_225_600_000_000_000;

pub fn topic<M: RosMessage>(name: &str, reliable: bool) -> TopicInfo {
    TopicInfo {
        name: name.into(),
        type_name: M::ROS_NAME.into(),
        definition: M::definition(),
        offered_qos_profiles: offered_qos_yaml(&[QosProfile {
            reliable,
            transient_local: false,
            keep_last: Some(10),
        }]),
        type_description_hash: M::type_hash(),
    }
}

pub fn joint_topic() -> TopicInfo {
    topic::<JointState>("/cpr/joint_states", true)
}

pub fn torque_topic() -> TopicInfo {
    topic::<Float64MultiArray>("/cpr/joint_torques", false)
}

/// Joint state i of a 1 kHz stream: three prismatic joints on a 2 Hz sine (m, m/s, N).
pub fn joint_state(i: u64) -> JointState {
    let t = i as f64 * 1e-3;
    let w = 2.0 * std::f64::consts::PI * 2.0;
    let stamp = T0 + i * 1_000_000;
    JointState {
        header: Header {
            stamp: Time {
                sec: (stamp / 1_000_000_000) as i32,
                nanosec: (stamp % 1_000_000_000) as u32,
            },
            frame_id: "base_link".into(),
        },
        name: vec!["q1".into(), "q2".into(), "q3".into()],
        position: (0..3).map(|k| 0.02 * (w * t + k as f64).sin()).collect(),
        velocity: (0..3)
            .map(|k| 0.02 * w * (w * t + k as f64).cos())
            .collect(),
        effort: (0..3).map(|k| 100.0 + i as f64 + k as f64).collect(),
    }
}

pub fn torques(i: u64) -> Float64MultiArray {
    Float64MultiArray {
        data: vec![i as f64 * 0.5, -(i as f64), 3.25],
        ..Default::default()
    }
}

/// One written message, as the reader must give it back.
#[derive(Clone, Debug, PartialEq)]
pub struct Expected {
    pub topic: String,
    pub sequence: u32,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub data: Vec<u8>,
}

/// Writes `n` joint states (1 kHz) and every 4th a torque message to `w`. Publish time is the
/// stamp; log time is 150 µs later. Calls `after_flush(bytes_written, count)` after each flush
/// made every `flush_every` messages (0 = never).
/// A writer that starts a new file every second of log time.
pub fn writer_splitting_every_second(dir: &Path) -> BagWriter {
    BagWriter::create(
        dir,
        WriterOptions {
            split_max_duration_ns: Some(1_000_000_000),
            ..Default::default()
        },
    )
    .unwrap()
}

pub fn write_stream(
    w: &mut BagWriter,
    n: u64,
    flush_every: u64,
    mut after_flush: impl FnMut(&BagWriter, usize),
) -> Vec<Expected> {
    let js = w.add_topic(&joint_topic()).unwrap();
    let tq = w.add_topic(&torque_topic()).unwrap();
    let mut out = Vec::new();
    for i in 0..n {
        let stamp = T0 + i * 1_000_000;
        let mut put = |id: TopicId, name: &str, seq: u32, data: Vec<u8>| {
            w.write(id, seq, stamp + 150_000, stamp, &data).unwrap();
            out.push(Expected {
                topic: name.into(),
                sequence: seq,
                log_time_ns: stamp + 150_000,
                publish_time_ns: stamp,
                data,
            });
        };
        put(
            js,
            "/cpr/joint_states",
            i as u32,
            cpr_msgs::cdr::to_payload(&joint_state(i)).unwrap(),
        );
        if i % 4 == 0 {
            put(
                tq,
                "/cpr/joint_torques",
                (i / 4) as u32,
                cpr_msgs::cdr::to_payload(&torques(i)).unwrap(),
            );
        }
        if flush_every > 0 && (i + 1) % flush_every == 0 {
            w.flush().unwrap();
            after_flush(w, out.len());
        }
    }
    out
}

/// Writes a finished reference bag of `n` joint states at `dir`.
pub fn reference_bag(dir: &Path, n: u64, options: WriterOptions) -> Vec<Expected> {
    let mut w = BagWriter::create(dir, options).unwrap();
    let out = write_stream(&mut w, n, 0, |_, _| {});
    w.finish().unwrap();
    out
}

pub fn read_all(path: &Path) -> (Vec<Expected>, Option<rosbag2_mcap::Damage>) {
    let mut r = rosbag2_mcap::BagReader::open(path).unwrap();
    let got: Vec<Expected> = r
        .by_ref()
        .map(|m| Expected {
            topic: m.topic.name.clone(),
            sequence: m.sequence,
            log_time_ns: m.log_time_ns,
            publish_time_ns: m.publish_time_ns,
            data: m.data,
        })
        .collect();
    (got, r.damage().cloned())
}
