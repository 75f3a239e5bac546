//! Interop with MCAP software this project did not write: Python `mcap` +
//! `mcap-ros2-support` (tests/support/mcap_interop.py) decode our bags, and we read theirs.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Float64MultiArray;
use rosbag2_mcap::{bag_info, BagReader, WriterOptions};
use serde_json::Value;

const PIP: &str = "pip install mcap mcap-ros2-support zstandard";

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/support/mcap_interop.py")
}

/// Runs the script; panics with the install hint if python3 or the packages are missing.
fn python(args: &[&str]) -> std::process::Output {
    let out = Command::new("python3")
        .arg(script())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): install Python 3 and `{PIP}`"));
    if out.status.code() == Some(3) {
        panic!(
            "Python MCAP packages missing: `{PIP}`\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    out
}

fn python_ok(args: &[&str]) -> String {
    let out = python(args);
    assert!(
        out.status.success(),
        "mcap_interop.py {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn python_mcap_decodes_every_message_of_our_split_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("interop");
    let options = WriterOptions {
        split_max_duration_ns: Some(1_000_000_000),
        ..Default::default()
    };
    let expected = reference_bag(&dir, 2200, options);
    let json: Value = serde_json::from_str(&python_ok(&["read", dir.to_str().unwrap()])).unwrap();
    assert_eq!(json["message_count"].as_u64(), Some(expected.len() as u64));
    let files = json["files"].as_array().unwrap();
    assert_eq!(files.len(), 3);
    assert_eq!(files[0]["path"], "interop_0.mcap");
    assert_eq!(files[0]["messages"].as_u64(), Some(1250));

    let js = &json["topics"]["/cpr/joint_states"];
    assert_eq!(js["type"], "sensor_msgs/msg/JointState");
    assert_eq!(js["count"].as_u64(), Some(2200));
    assert_eq!(js["first_sequence"].as_u64(), Some(0));
    assert_eq!(js["first_publish_time"].as_u64(), Some(T0));
    assert_eq!(js["first_log_time"].as_u64(), Some(T0 + 150_000));
    assert_eq!(
        js["offered_qos_profiles"].as_str().unwrap(),
        joint_topic().offered_qos_profiles
    );
    for (key, i) in [("first", 0u64), ("last", 2199)] {
        let want: JointState = joint_state(i);
        let got = &js[key];
        assert_eq!(
            got["header"]["stamp"]["sec"].as_i64(),
            Some(want.header.stamp.sec as i64)
        );
        assert_eq!(
            got["header"]["stamp"]["nanosec"].as_u64(),
            Some(want.header.stamp.nanosec as u64)
        );
        assert_eq!(got["header"]["frame_id"], "base_link");
        assert_eq!(got["name"], serde_json::json!(["q1", "q2", "q3"]));
        assert_eq!(f64s(&got["position"]), want.position, "{key}");
        assert_eq!(f64s(&got["velocity"]), want.velocity, "{key}");
        assert_eq!(f64s(&got["effort"]), want.effort, "{key}");
    }
    let tq = &json["topics"]["/cpr/joint_torques"];
    assert_eq!(tq["type"], "std_msgs/msg/Float64MultiArray");
    assert_eq!(tq["count"].as_u64(), Some(550));
    assert_eq!(f64s(&tq["last"]["data"]), torques(2196).data);
}

#[test]
fn the_python_checker_rejects_files_without_rosbag2_conventions() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("py.mcap");
    python_ok(&["write", file.to_str().unwrap()]);
    // mcap_ros2's writer adds no QoS metadata and no rosbag2 record: `read` must say so.
    let out = python(&["read", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("offered_qos_profiles"));
}

#[test]
fn we_read_a_file_written_by_python_mcap_ros2() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("py.mcap");
    python_ok(&["write", file.to_str().unwrap()]);
    let mut r = BagReader::open(&file).unwrap();
    let types: Vec<(String, String)> = r
        .topics()
        .into_iter()
        .map(|t| (t.name, t.type_name))
        .collect();
    assert!(types.contains(&(
        "/cpr/joint_states".into(),
        "sensor_msgs/msg/JointState".into()
    )));
    let (mut n_js, mut n_tq) = (0u64, 0u64);
    for m in r.by_ref() {
        match m.topic.name.as_str() {
            "/cpr/joint_states" => {
                let i = n_js;
                assert_eq!(m.sequence as u64, i);
                let stamp = T0 + i * 10_000_000;
                assert_eq!((m.log_time_ns, m.publish_time_ns), (stamp + 50_000, stamp));
                let js: JointState = cpr_msgs::cdr::from_payload(&m.data).unwrap();
                assert_eq!(js.header.stamp.sec as u64, stamp / 1_000_000_000);
                assert_eq!(js.header.stamp.nanosec as u64, stamp % 1_000_000_000);
                assert_eq!(js.header.frame_id, "base_link");
                assert_eq!(js.name, ["q1", "q2", "q3"]);
                assert_eq!(
                    js.position,
                    [0.001 * i as f64, 0.002 * i as f64, 0.003 * i as f64]
                );
                assert_eq!(js.effort, [10.0 * i as f64, -1.5, 0.0]);
                assert!(m.topic.definition.contains("MSG: builtin_interfaces/Time"));
                n_js += 1;
            }
            "/cpr/joint_torques" => {
                let a: Float64MultiArray = cpr_msgs::cdr::from_payload(&m.data).unwrap();
                assert_eq!(a.data, [(n_tq * 4) as f64, 2.5, -3.0]);
                assert_eq!(a.layout.dim[0].label, "joint");
                assert_eq!(m.topic.type_name, "std_msgs/msg/Float64MultiArray");
                n_tq += 1;
            }
            other => panic!("unexpected topic {other}"),
        }
    }
    assert!(r.damage().is_none(), "{:?}", r.damage());
    assert_eq!((n_js, n_tq), (20, 5));
    let info = bag_info(&file).unwrap();
    assert_eq!(info.message_count, 25);
    assert_eq!(info.compression, "zstd");
    assert_eq!(info.start_ns, T0 + 50_000);
}

#[test]
fn python_mcap_decodes_a_recovered_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("revived");
    let mut w = rosbag2_mcap::BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let mut flushed = 0;
    let expected = write_stream(&mut w, 1500, 400, |_, n| flushed = n);
    std::mem::forget(w); // kill -9
    let report = rosbag2_mcap::recover(&dir).unwrap();
    assert_eq!(report.message_count, flushed as u64);
    let json: Value = serde_json::from_str(&python_ok(&["read", dir.to_str().unwrap()])).unwrap();
    assert_eq!(json["message_count"].as_u64(), Some(flushed as u64));
    let last = expected[..flushed]
        .iter()
        .rev()
        .find(|e| e.topic == "/cpr/joint_states")
        .unwrap();
    let js = &json["topics"]["/cpr/joint_states"];
    assert_eq!(js["last_log_time"].as_u64(), Some(last.log_time_ns));
    assert_eq!(
        f64s(&js["last"]["effort"]),
        joint_state(last.sequence as u64).effort
    );
}
