//! Round trip: what the writer is given is what the reader gives back, and the files carry
//! the records rosbag2's MCAP storage writes.

mod common;

use common::*;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Float64MultiArray;
use cpr_msgs::RosMessage;
use rosbag2_mcap::{bag_info, read_metadata_yaml, BagReader, BagWriter, TopicId, WriterOptions};
use yaml_rust2::YamlLoader;

#[test]
fn messages_come_back_with_values_times_topics_and_sequence() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run1");
    let expected = reference_bag(&dir, 2000, WriterOptions::default());
    assert_eq!(expected.len(), 2500);

    let mut reader = BagReader::open(&dir).unwrap();
    let topics = reader.topics();
    assert_eq!(
        topics,
        vec![joint_topic(), torque_topic()],
        "topics from the summary"
    );
    let mut got = Vec::new();
    for m in reader.by_ref() {
        if m.topic.name == "/cpr/joint_states" {
            let js: JointState = cpr_msgs::cdr::from_payload(&m.data).unwrap();
            assert_eq!(
                js,
                joint_state(m.sequence as u64),
                "decoded joint state {}",
                m.sequence
            );
            assert_eq!(*m.topic, joint_topic());
        } else {
            let tq: Float64MultiArray = cpr_msgs::cdr::from_payload(&m.data).unwrap();
            assert_eq!(tq, torques(m.sequence as u64 * 4));
            assert_eq!(*m.topic, torque_topic());
        }
        got.push(Expected {
            topic: m.topic.name.clone(),
            sequence: m.sequence,
            log_time_ns: m.log_time_ns,
            publish_time_ns: m.publish_time_ns,
            data: m.data,
        });
    }
    assert!(reader.damage().is_none(), "{:?}", reader.damage());
    assert_eq!(reader.bytes_read(), reader.total_bytes());
    assert_eq!(got, expected);

    // The single file opens on its own too.
    let (single, damage) = read_all(&dir.join("run1_0.mcap"));
    assert!(damage.is_none());
    assert_eq!(single, expected);
}

#[test]
fn files_carry_rosbag2_schema_channel_and_metadata_records() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    let expected = reference_bag(&dir, 400, WriterOptions::default());
    let bytes = std::fs::read(dir.join("rec_0.mcap")).unwrap();

    let header = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    match header {
        mcap::records::Record::Header(h) => assert_eq!(h.profile, "ros2"),
        other => panic!("first record is {other:?}"),
    }
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, expected.len() as u64);
    assert_eq!(stats.message_start_time, expected[0].log_time_ns);
    assert_eq!(stats.message_end_time, expected.last().unwrap().log_time_ns);
    assert_eq!(summary.schemas.len(), 2, "one schema per type");
    for s in summary.schemas.values() {
        assert_eq!(s.encoding, "ros2msg");
        let want = match s.name.as_str() {
            "sensor_msgs/msg/JointState" => JointState::definition(),
            "std_msgs/msg/Float64MultiArray" => Float64MultiArray::definition(),
            other => panic!("unexpected schema {other}"),
        };
        assert_eq!(std::str::from_utf8(&s.data).unwrap(), want);
        assert!(
            want.contains("MSG: std_msgs/msg/Header")
                || want.contains("MSG: std_msgs/msg/MultiArrayLayout"),
            "full definition with dependencies"
        );
    }
    for c in summary.channels.values() {
        assert_eq!(c.message_encoding, "cdr");
        let want = if c.topic == "/cpr/joint_states" {
            joint_topic()
        } else {
            torque_topic()
        };
        assert_eq!(c.schema.as_ref().unwrap().name, want.type_name);
        assert_eq!(
            c.metadata.get("offered_qos_profiles"),
            Some(&want.offered_qos_profiles)
        );
        assert!(c.metadata.contains_key("topic_type_hash"));
    }
    assert!(!summary.chunk_indexes.is_empty());
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd"));

    let idx = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "rosbag2")
        .expect("rosbag2 metadata record");
    let meta = mcap::read::metadata(&bytes, idx).unwrap();
    let text = &meta.metadata["serialized_metadata"];
    let y = &YamlLoader::load_from_str(text).unwrap()[0];
    assert_eq!(y["version"].as_i64(), Some(9));
    assert_eq!(y["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(y["message_count"].as_i64(), Some(expected.len() as i64));
    assert_eq!(y["relative_file_paths"][0].as_str(), Some("rec_0.mcap"));
}

#[test]
fn metadata_yaml_describes_the_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("meta");
    let expected = reference_bag(&dir, 1000, WriterOptions::default());
    let m = read_metadata_yaml(&dir).unwrap();
    let first = expected[0].log_time_ns;
    let last = expected.last().unwrap().log_time_ns;
    assert_eq!(m.version, 9);
    assert_eq!(m.storage_identifier, "mcap");
    assert_eq!(m.message_count, 1250);
    assert_eq!(m.starting_time_ns, first);
    assert_eq!(m.duration_ns, last - first);
    assert_eq!(
        m.duration_ns, 999_000_000,
        "1000 samples at 1 kHz span 0.999 s"
    );
    assert_eq!(m.compression_format, "");
    assert_eq!(m.compression_mode, "");
    assert_eq!(m.ros_distro, "jazzy");
    assert_eq!(m.relative_file_paths, vec!["meta_0.mcap".to_string()]);
    assert_eq!(m.files.len(), 1);
    assert_eq!(m.files[0].path, "meta_0.mcap");
    assert_eq!(m.files[0].message_count, 1250);
    assert_eq!(m.files[0].starting_time_ns, first);
    assert_eq!(m.files[0].duration_ns, last - first);
    let names: Vec<(&str, &str, u64)> = m
        .topics
        .iter()
        .map(|(t, n)| (t.name.as_str(), t.type_name.as_str(), *n))
        .collect();
    assert_eq!(
        names,
        vec![
            ("/cpr/joint_states", "sensor_msgs/msg/JointState", 1000),
            ("/cpr/joint_torques", "std_msgs/msg/Float64MultiArray", 250)
        ]
    );
    assert_eq!(
        m.topics[0].0.offered_qos_profiles,
        joint_topic().offered_qos_profiles
    );
    assert_eq!(
        m.topics[1].0.offered_qos_profiles,
        torque_topic().offered_qos_profiles
    );

    // rosbag2 version 9 stores the QoS as a YAML list with policy names, not as a string.
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let y = &YamlLoader::load_from_str(&text).unwrap()[0]["rosbag2_bagfile_information"];
    let tm = &y["topics_with_message_count"][1]["topic_metadata"];
    assert_eq!(tm["serialization_format"].as_str(), Some("cdr"));
    let q = &tm["offered_qos_profiles"][0];
    assert_eq!(q["history"].as_str(), Some("keep_last"));
    assert_eq!(q["depth"].as_i64(), Some(10));
    assert_eq!(q["reliability"].as_str(), Some("best_effort"));
    assert_eq!(q["durability"].as_str(), Some("volatile"));
    assert_eq!(q["liveliness"].as_str(), Some("automatic"));
    assert_eq!(q["avoid_ros_namespace_conventions"].as_bool(), Some(false));
    assert!(y["custom_data"].is_null());

    let info = bag_info(&dir).unwrap();
    assert_eq!(info.message_count, 1250);
    assert_eq!((info.start_ns, info.end_ns), (first, last));
    assert_eq!(info.compression, "zstd");
    assert_eq!(info.files.len(), 1);
    assert_eq!(
        info.bytes,
        std::fs::metadata(dir.join("meta_0.mcap")).unwrap().len()
    );
    assert_eq!(info.topics.len(), 2);
    assert_eq!(info.topics[0], (joint_topic(), 1000));
    assert_eq!(info.topics[1], (torque_topic(), 250));
    assert!(info.damage.is_none());
}

#[test]
fn add_topic_is_idempotent_and_rejects_conflicts() {
    let tmp = tempfile::tempdir().unwrap();
    let mut w = BagWriter::create(&tmp.path().join("b"), WriterOptions::default()).unwrap();
    let a = w.add_topic(&joint_topic()).unwrap();
    assert_eq!(w.add_topic(&joint_topic()).unwrap(), a);
    let mut wrong = joint_topic();
    wrong.type_name = "std_msgs/msg/Float64MultiArray".into();
    let e = w.add_topic(&wrong).unwrap_err().to_string();
    assert!(
        e.contains("/cpr/joint_states") && e.contains("sensor_msgs/msg/JointState"),
        "{e}"
    );
    let e = w
        .write(TopicId(7), 0, 1, 1, &[0, 1, 0, 0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown topic id 7"), "{e}");
    // A second topic of a known type shares its schema.
    let mut other = joint_topic();
    other.name = "/cpr/joint_states_cmd".into();
    let b = w.add_topic(&other).unwrap();
    assert_ne!(a, b);
    w.write(
        b,
        0,
        T0,
        T0,
        &cpr_msgs::cdr::to_payload(&joint_state(0)).unwrap(),
    )
    .unwrap();
    let s = w.finish().unwrap();
    assert_eq!(s.message_count, 1);
    let bytes = std::fs::read(tmp.path().join("b/b_0.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.schemas.len(), 1);
    assert_eq!(summary.channels.len(), 2);
}
