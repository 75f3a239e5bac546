//! Finding the endpoints that DDS refuses to match with ours because of their QoS.
//!
//! DDS matches a writer and a reader of a topic only when the writer offers at least what the
//! reader requests (durability, reliability, deadline, liveliness, ...). When it refuses, the
//! two sides simply never hear each other: an e-stop button publishing with a QoS our readers
//! do not accept would do nothing, silently. The node runtime therefore compares, about once a
//! second, every endpoint the node created with every endpoint discovery reports on the same
//! topic ([`incompatibilities`], pure), logs each new finding once (WARN, /rosout) and reports
//! the current ones on /diagnostics (component `qos`, WARN, naming topic, policy and the other
//! side's GUID).
//!
//! A remote endpoint counts as refused only when it matches none of this node's endpoints of
//! the opposite kind on that topic: the e-stop is read with three profiles on purpose
//! (`crate::estop`), and a volatile writer that the transient-local reader refuses is heard by
//! the other two.

use ros2_client::dds::rustdds::qos::QosPolicyId;
use ros2_client::dds::rustdds::QosPolicies;

/// Reader or writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndpointKind {
    Reader,
    Writer,
}

impl EndpointKind {
    pub fn name(self) -> &'static str {
        match self {
            EndpointKind::Reader => "reader",
            EndpointKind::Writer => "writer",
        }
    }
}

/// An endpoint on the graph: its GUID, topic (DDS name, e.g. `rt/cpr/estop`) and QoS.
#[derive(Debug, Clone, PartialEq)]
pub struct Endpoint {
    pub guid: [u8; 16],
    pub dds_topic: String,
    pub kind: EndpointKind,
    pub qos: QosPolicies,
}

/// One refused match.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Incompatibility {
    /// ROS topic name, e.g. `/cpr/teleop/target`.
    pub topic: String,
    /// The policy DDS refused on (e.g. `Reliability`).
    pub policy: String,
    /// Our side of it.
    pub ours: String,
    /// The other side's GUID, as `ros2 topic info -v` prints GIDs.
    pub other: String,
    /// What the other side is (reader or writer).
    pub other_kind: String,
}

impl Incompatibility {
    /// One line for the log and /diagnostics.
    pub fn describe(&self) -> String {
        format!(
            "incompatible QoS on {}: {} policy: the {} {} and our {} do not match, they will not hear each other",
            self.topic, self.policy, self.other_kind, self.other, self.ours
        )
    }
}

/// `rt/cpr/estop` → `/cpr/estop` (other prefixes are kept as they are).
pub fn ros_topic(dds_topic: &str) -> String {
    match dds_topic.strip_prefix("rt/") {
        Some(rest) => format!("/{rest}"),
        None => dds_topic.to_string(),
    }
}

/// GUID bytes as dotted hex (the form of `ros2 topic info -v`).
pub fn guid_text(guid: &[u8; 16]) -> String {
    guid.iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(".")
}

fn policy_name(id: QosPolicyId) -> String {
    format!("{id:?}")
}

/// Every remote endpoint refused by all of our endpoints of the opposite kind on its topic.
pub fn incompatibilities(ours: &[Endpoint], remote: &[Endpoint]) -> Vec<Incompatibility> {
    let mut out = Vec::new();
    for other in remote {
        let mine: Vec<&Endpoint> = ours
            .iter()
            .filter(|e| e.dds_topic == other.dds_topic && e.kind != other.kind)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let failures: Vec<QosPolicyId> = mine
            .iter()
            .filter_map(|e| match other.kind {
                // The writer offers, the reader requests.
                EndpointKind::Writer => other.qos.compliance_failure_wrt(&e.qos),
                EndpointKind::Reader => e.qos.compliance_failure_wrt(&other.qos),
            })
            .collect();
        if failures.len() == mine.len() {
            out.push(Incompatibility {
                topic: ros_topic(&other.dds_topic),
                policy: policy_name(failures[0]),
                ours: if mine.len() == 1 {
                    mine[0].kind.name().to_string()
                } else {
                    format!("{} {}s", mine.len(), mine[0].kind.name())
                },
                other: guid_text(&other.guid),
                other_kind: other.kind.name().to_string(),
            });
        }
    }
    out.sort();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estop::reader_profiles;
    use crate::qos::{RoleProfile, TopicRole};
    use ros2_client::qos::{Durability, History};

    fn endpoint(guid: u8, topic: &str, kind: EndpointKind, qos: QosPolicies) -> Endpoint {
        Endpoint {
            guid: [guid; 16],
            dds_topic: topic.into(),
            kind,
            qos,
        }
    }

    fn best_effort_writer() -> QosPolicies {
        QosPolicies::from(
            &ros2_client::QosProfile::publisher_default()
                .reliability_best_effort()
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 5 }),
        )
    }

    #[test]
    fn a_best_effort_writer_of_a_reliable_topic_is_named_with_topic_policy_and_guid() {
        let ours = [endpoint(
            1,
            "rt/cpr/teleop/target",
            EndpointKind::Reader,
            QosPolicies::from(&TopicRole::Event.profile()),
        )];
        let remote = [endpoint(
            0xab,
            "rt/cpr/teleop/target",
            EndpointKind::Writer,
            best_effort_writer(),
        )];
        let found = incompatibilities(&ours, &remote);
        assert_eq!(found.len(), 1, "{found:?}");
        let text = found[0].describe();
        assert!(text.contains("/cpr/teleop/target"), "{text}");
        assert!(text.contains("Reliability"), "{text}");
        assert!(text.contains("ab.ab.ab"), "{text}");
    }

    #[test]
    fn a_writer_heard_by_one_of_several_readers_is_not_reported() {
        let ours: Vec<Endpoint> = reader_profiles()
            .iter()
            .enumerate()
            .map(|(i, p)| {
                endpoint(
                    i as u8,
                    "rt/cpr/estop",
                    EndpointKind::Reader,
                    QosPolicies::from(p),
                )
            })
            .collect();
        let remote = [endpoint(
            9,
            "rt/cpr/estop",
            EndpointKind::Writer,
            best_effort_writer(),
        )];
        assert!(incompatibilities(&ours, &remote).is_empty());
        // Only the latched reader: the same writer is refused.
        assert_eq!(incompatibilities(&ours[..1], &remote).len(), 1);
    }

    #[test]
    fn our_latched_writer_refused_by_nobody_and_other_topics_ignored() {
        let ours = [endpoint(
            1,
            "rt/cpr/status",
            EndpointKind::Writer,
            QosPolicies::from(&TopicRole::Latched.profile()),
        )];
        let volatile_reader = QosPolicies::from(&TopicRole::Event.profile());
        let remote = [
            endpoint(
                2,
                "rt/cpr/status",
                EndpointKind::Reader,
                volatile_reader.clone(),
            ),
            endpoint(3, "rt/other", EndpointKind::Reader, best_effort_writer()),
        ];
        assert!(incompatibilities(&ours, &remote).is_empty());
        // A reader that requests transient local from our volatile event writer is refused.
        let ours = [endpoint(
            1,
            "rt/diagnostics",
            EndpointKind::Writer,
            volatile_reader,
        )];
        let remote = [endpoint(
            4,
            "rt/diagnostics",
            EndpointKind::Reader,
            QosPolicies::from(&TopicRole::Latched.profile()),
        )];
        let found = incompatibilities(&ours, &remote);
        assert_eq!(found[0].policy, "Durability");
        assert_eq!(found[0].topic, "/diagnostics");
    }
}
