//! The bag of a lock-step run: the same rosbag2 MCAP bag the recorder writes of the real
//! stack (same topics, types, `offered_qos_profiles`, CDR payloads), with simulated stamps and
//! /clock. The log time of a message is when the recorder would have taken it (published +
//! one hop); the publish time is when it was published.

use cpr_msgs::qos::{TopicQos, TopicRole, CPR_TOPICS};
use cpr_msgs::RosMessage;
use rosbag2_mcap::{offered_qos_yaml, BagWriter, QosProfile, TopicId, TopicInfo, WriterOptions};
use std::collections::HashMap;
use std::path::Path;

/// The QoS a topic is published with (the table of `cpr_msgs::qos`, plus /rosout and /clock).
fn topic_qos(topic: &str) -> TopicQos {
    match topic {
        // rcl's /rosout: reliable, transient local, keep last 1000.
        "/rosout" => TopicQos {
            reliable: true,
            transient_local: true,
            depth: 1000,
        },
        // rclcpp's ClockQoS: best effort, keep last 1.
        "/clock" => TopicRole::Sensor.qos(),
        _ => CPR_TOPICS
            .iter()
            .find(|(name, _, _)| *name == topic)
            .map(|(_, _, role)| role.qos())
            .unwrap_or(TopicRole::Event.qos()),
    }
}

/// Writes messages as they are published.
pub struct BagSink {
    writer: BagWriter,
    topics: HashMap<&'static str, (TopicId, u32)>,
}

impl BagSink {
    /// Creates the bag directory (must not exist or be empty).
    pub fn create(dir: &Path) -> Result<BagSink, String> {
        let writer = BagWriter::create(dir, WriterOptions::default()).map_err(|e| e.to_string())?;
        Ok(BagSink {
            writer,
            topics: HashMap::new(),
        })
    }

    /// Records `message` on `topic`, published at `publish_ns` and taken at `log_ns`.
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &'static str,
        message: &M,
        publish_ns: u64,
        log_ns: u64,
    ) -> Result<(), String> {
        let (id, sequence) = match self.topics.get_mut(topic) {
            Some(entry) => {
                entry.1 = entry.1.wrapping_add(1);
                *entry
            }
            None => {
                let qos = topic_qos(topic);
                let info = TopicInfo {
                    name: topic.to_string(),
                    type_name: M::ROS_NAME.to_string(),
                    definition: M::definition(),
                    type_description_hash: M::type_hash(),
                    offered_qos_profiles: offered_qos_yaml(&[QosProfile {
                        reliable: qos.reliable,
                        transient_local: qos.transient_local,
                        keep_last: Some(qos.depth),
                    }]),
                };
                let id = self.writer.add_topic(&info).map_err(|e| e.to_string())?;
                self.topics.insert(topic, (id, 0));
                (id, 0)
            }
        };
        let payload = cpr_msgs::cdr::to_payload(message).map_err(|e| format!("{topic}: {e}"))?;
        self.writer
            .write(id, sequence, log_ns, publish_ns, &payload)
            .map_err(|e| e.to_string())
    }

    /// Finishes the bag (summary, metadata.yaml); returns the message count.
    pub fn finish(self) -> Result<u64, String> {
        self.writer
            .finish()
            .map(|s| s.message_count)
            .map_err(|e| e.to_string())
    }
}
