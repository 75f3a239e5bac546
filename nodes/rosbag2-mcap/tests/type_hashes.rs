//! RIHS01 type hashes in bags, where rosbag2 (Jazzy) keeps them: each topic's
//! `type_description_hash` in metadata.yaml and `topic_type_hash` in its MCAP channels. Checked
//! with rosbags (its rosbag2 reader, and its own hash of the definition the bag stores) and the
//! Python `mcap` package (tests/rosbags_check.py), software this project did not write.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Float64MultiArray;
use cpr_msgs::RosMessage;
use rosbag2_mcap::{read_metadata_yaml, BagReader, WriterOptions};
use serde_json::Value;

const PIP: &str = "pip install rosbags mcap";

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/rosbags_check.py")
}

/// The JSON report of tests/rosbags_check.py on `bag`.
fn rosbags_check(bag: &Path) -> Value {
    let out = Command::new("python3")
        .arg(script())
        .arg(bag)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): install Python 3 and `{PIP}`"));
    assert_ne!(
        out.status.code(),
        Some(3),
        "Python packages missing: `{PIP}`\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "rosbags_check.py: {e}: {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

#[test]
fn every_topic_of_a_split_bag_carries_the_type_hash_rosbags_computes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("hashes");
    let options = WriterOptions {
        split_max_duration_ns: Some(1_000_000_000),
        ..Default::default()
    };
    let expected = reference_bag(&dir, 2200, options);

    // Our own reader gives the hashes back, from the channels and from metadata.yaml.
    let mut reader = BagReader::open(&dir).unwrap();
    let mut seen = 0;
    for m in reader.by_ref() {
        let want = if m.topic.name == "/cpr/joint_states" {
            JointState::type_hash()
        } else {
            Float64MultiArray::type_hash()
        };
        assert_eq!(m.topic.type_description_hash, want, "{}", m.topic.name);
        seen += 1;
    }
    assert_eq!(seen, expected.len());
    assert!(reader.damage().is_none());
    let meta = read_metadata_yaml(&dir).unwrap();
    for (topic, _) in &meta.topics {
        assert!(
            topic.type_description_hash.starts_with("RIHS01_"),
            "{topic:?}"
        );
    }

    // rosbags and mcap agree: the hash of each topic is the one of the definition in the
    // bag, in metadata.yaml and in the channel of each of the three files.
    let report = rosbags_check(&dir);
    assert_eq!(report["ok"], true, "{report}");
    let topics = report["topics"].as_array().unwrap();
    assert_eq!(topics.len(), 2, "{report}");
    for t in topics {
        let want = match t["type"].as_str() {
            Some("sensor_msgs/msg/JointState") => JointState::type_hash(),
            Some("std_msgs/msg/Float64MultiArray") => Float64MultiArray::type_hash(),
            other => panic!("unexpected type {other:?}"),
        };
        assert_eq!(t["digest"], want.as_str(), "{t}");
        assert_eq!(t["computed"], want.as_str(), "{t}");
        assert_eq!(t["channel_hashes"].as_array().unwrap().len(), 3, "{t}");
        assert_eq!(t["decoded"], t["count"], "{t}");
    }
}

#[test]
fn a_topic_of_unknown_type_keeps_an_empty_hash_and_the_bag_still_opens() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("unknown");
    let mut w = rosbag2_mcap::BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let mut topic = joint_topic();
    topic.type_description_hash = String::new();
    let id = w.add_topic(&topic).unwrap();
    let payload = cpr_msgs::cdr::to_payload(&joint_state(0)).unwrap();
    w.write(id, 0, T0, T0, &payload).unwrap();
    w.finish().unwrap();
    let meta = read_metadata_yaml(&dir).unwrap();
    assert_eq!(meta.topics[0].0.type_description_hash, "");
    let report = rosbags_check(&dir);
    // rosbags reads it (one message decoded); the check names the missing hash.
    assert_eq!(report["topics"][0]["decoded"], 1, "{report}");
    assert_eq!(report["topics"][0]["digest"], "", "{report}");
    assert_eq!(report["ok"], false, "{report}");
}
