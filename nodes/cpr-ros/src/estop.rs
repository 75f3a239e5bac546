//! Hearing /cpr/estop from every kind of publisher.
//!
//! An e-stop must be heard whoever sends it and however. DDS matches a reader and a writer
//! only when the writer offers at least what the reader requests: a transient-local reader
//! never hears a volatile writer (the QoS every rclcpp/rclpy publisher gets by default, and
//! what `ros2 topic pub` uses), a reliable reader never hears a best-effort one (sensor-data
//! QoS). So [`EstopInput`] reads the topic three times:
//!
//! | reader | hears |
//! | --- | --- |
//! | reliable, transient local, keep last 1 | latched writers, including their value from before we joined |
//! | reliable, volatile, keep last 10 | every reliable writer (volatile or latched), with retransmission |
//! | best effort, volatile, keep last 10 | every writer, best-effort ones included |
//!
//! The same sample may arrive through several readers; [`EstopVotes`] keeps, per writer, the
//! value of its newest sample (by the writer's sequence number, so a late duplicate or a
//! replayed old sample never overrides a newer one). The e-stop is asserted while any writer's
//! latest value is true. A writer that leaves the graph takes its vote with it (as its latched
//! value disappears in ROS 2); the nodes' own latches keep the robot stopped until a reset.
//!
//! Publishing stays reliable + transient local ([`crate::TopicRole::Latched`]): the
//! recommended way, so that a node that starts late still learns the e-stop.

use crate::node::{RosNode, StartupError};
use crate::qos::{RoleProfile, TopicRole};
use cpr_msgs::std_msgs::Bool;
use futures::{Stream, StreamExt};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{QosProfile, Subscription};

/// A writer's identity on the bus (its 16-byte GUID).
pub type WriterId = [u8; 16];

/// One e-stop sample as received: who sent it, its sequence number, its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EstopSample {
    pub writer: WriterId,
    pub sequence: i64,
    pub asserted: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Vote {
    writer: WriterId,
    sequence: i64,
    asserted: bool,
}

/// The latest e-stop value of every writer heard (pure; see the module docs).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EstopVotes {
    votes: Vec<Vote>,
}

impl EstopVotes {
    /// Takes a sample in. Returns false for a duplicate or an older sample of a writer
    /// already heard (nothing changes then).
    pub fn observe(&mut self, sample: EstopSample) -> bool {
        match self.votes.iter_mut().find(|v| v.writer == sample.writer) {
            Some(v) if sample.sequence <= v.sequence => false,
            Some(v) => {
                v.sequence = sample.sequence;
                v.asserted = sample.asserted;
                true
            }
            None => {
                self.votes.push(Vote {
                    writer: sample.writer,
                    sequence: sample.sequence,
                    asserted: sample.asserted,
                });
                true
            }
        }
    }

    /// True while any writer's latest value is true.
    pub fn asserted(&self) -> bool {
        self.votes.iter().any(|v| v.asserted)
    }

    /// Writers heard so far (still on the graph).
    pub fn writers(&self) -> usize {
        self.votes.len()
    }

    /// Drops the votes of writers for which `alive` is false; returns the dropped writers
    /// and whether each was asserting.
    pub fn retain_writers(&mut self, alive: impl Fn(&WriterId) -> bool) -> Vec<(WriterId, bool)> {
        let mut gone = Vec::new();
        self.votes.retain(|v| {
            let keep = alive(&v.writer);
            if !keep {
                gone.push((v.writer, v.asserted));
            }
            keep
        });
        gone
    }
}

/// The three QoS profiles the e-stop is read with (module docs).
pub fn reader_profiles() -> [QosProfile; 3] {
    let latched = TopicRole::Latched.profile();
    let reliable_volatile = QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Wait(std::time::Duration::from_millis(5)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let best_effort = QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    [latched, reliable_volatile, best_effort]
}

/// The readers of /cpr/estop (see the module docs).
pub struct EstopInput {
    readers: Vec<Subscription<Bool>>,
    topic: String,
}

impl EstopInput {
    /// Readers of `name` (relative names land in the node's namespace) with the three
    /// profiles of [`reader_profiles`].
    pub fn new(node: &mut RosNode, name: &str) -> Result<EstopInput, StartupError> {
        let mut readers = Vec::new();
        for profile in reader_profiles() {
            readers.push(node.subscription_with_qos::<Bool>(name, TopicRole::Latched, profile)?);
        }
        let topic = node.resolve_name(name)?.to_string();
        Ok(EstopInput { readers, topic })
    }

    /// The resolved topic name, e.g. `/cpr/estop`.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Every sample waiting in any reader, without blocking (for nodes that poll).
    pub fn take_all(&self) -> Vec<EstopSample> {
        let mut out = Vec::new();
        for reader in &self.readers {
            while let Ok(Some((message, info))) = reader.take() {
                out.push(sample(message, &info));
            }
        }
        out
    }

    /// The samples of all three readers as one stream (for nodes that select).
    pub fn stream(&self) -> impl Stream<Item = EstopSample> + '_ {
        futures::stream::select_all(self.readers.iter().map(|r| {
            r.async_stream()
                .filter_map(|received| async move {
                    received.ok().map(|(message, info)| sample(message, &info))
                })
                .boxed()
        }))
    }

    /// Drops the votes of writers that left the graph (call about once a second). Local
    /// writers (this participant's own) always count. Returns the dropped writers.
    pub fn prune(&self, node: &RosNode, votes: &mut EstopVotes) -> Vec<(WriterId, bool)> {
        let remote = node.remote_writers(&self.topic);
        let own = node.participant_prefix();
        votes.retain_writers(|w| w[..12] == own[..] || remote.iter().any(|r| r.guid == *w))
    }
}

fn sample(message: Bool, info: &ros2_client::MessageInfo) -> EstopSample {
    EstopSample {
        writer: info.publisher_gid().to_bytes16(),
        sequence: info.sequence_number(),
        asserted: message.data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(writer: u8, sequence: i64, asserted: bool) -> EstopSample {
        EstopSample {
            writer: [writer; 16],
            sequence,
            asserted,
        }
    }

    #[test]
    fn any_writer_saying_true_asserts_and_all_false_releases() {
        let mut v = EstopVotes::default();
        assert!(!v.asserted(), "nobody heard: not asserted");
        assert!(v.observe(s(1, 1, false)));
        assert!(v.observe(s(2, 1, true)));
        assert!(v.asserted());
        assert!(v.observe(s(1, 2, true)));
        assert!(v.observe(s(2, 2, false)));
        assert!(v.asserted(), "writer 1 still says true");
        assert!(v.observe(s(1, 3, false)));
        assert!(!v.asserted());
        assert_eq!(v.writers(), 2);
    }

    #[test]
    fn a_duplicate_or_older_sample_from_another_reader_changes_nothing() {
        let mut v = EstopVotes::default();
        assert!(v.observe(s(1, 1, true)));
        assert!(v.observe(s(1, 2, false)));
        // The same writer's true, delivered late by the best-effort reader: ignored.
        assert!(!v.observe(s(1, 1, true)));
        assert!(!v.observe(s(1, 2, false)), "duplicate");
        assert!(!v.asserted());
    }

    #[test]
    fn a_writer_that_leaves_takes_its_vote_with_it() {
        let mut v = EstopVotes::default();
        v.observe(s(1, 1, true));
        v.observe(s(2, 5, false));
        let gone = v.retain_writers(|w| w[0] != 1);
        assert_eq!(gone, vec![([1; 16], true)]);
        assert!(!v.asserted());
        assert_eq!(v.writers(), 1);
    }

    #[test]
    fn the_three_profiles_match_volatile_latched_and_best_effort_writers() {
        use ros2_client::dds::rustdds::QosPolicies;
        let readers = reader_profiles().map(|p| QosPolicies::from(&p));
        let default_pub = QosPolicies::from(
            &QosProfile::publisher_default()
                .reliability_reliable(WhenFull::DEFAULT)
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 10 }),
        );
        let latched_pub = QosPolicies::from(&TopicRole::Latched.profile());
        let sensor_pub = QosPolicies::from(
            &QosProfile::publisher_default()
                .reliability_best_effort()
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 5 }),
        );
        let matches = |writer: &QosPolicies| {
            readers
                .iter()
                .map(|r| writer.compliance_failure_wrt(r).is_none())
                .collect::<Vec<_>>()
        };
        // The latched reader hears only latched writers; the best-effort one hears all.
        assert_eq!(matches(&latched_pub), [true, true, true]);
        assert_eq!(matches(&default_pub), [false, true, true]);
        assert_eq!(matches(&sensor_pub), [false, false, true]);
    }
}
