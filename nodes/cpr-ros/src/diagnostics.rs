//! Publishing node health on /diagnostics (diagnostic_msgs/DiagnosticArray), the way
//! diagnostic_updater does: one status per component, named `<node>: <component>`.

use crate::node::{RosNode, StartupError};
use crate::qos::TopicRole;
use crate::qos_audit::Incompatibility;
use cpr_msgs::diagnostic_msgs::DiagnosticArray;
use cpr_msgs::std_msgs::Header;
use ros2_client::Publisher;
use std::sync::{Arc, Mutex};

pub use cpr_msgs::diagnostics::{Level, Status};

/// Publisher of /diagnostics for one node. Every message also carries the node's `qos`
/// status: WARN naming each incompatible QoS match the runtime's audit found
/// ([`crate::qos_audit`]), OK when there is none.
pub struct Diagnostics {
    publisher: Publisher<DiagnosticArray>,
    node_name: String,
    /// Stamps: the node's clock (ROS time, /clock with `use_sim_time`).
    clock: crate::clock::NodeClock,
    incompatibilities: Arc<Mutex<Vec<Incompatibility>>>,
}

/// The `qos` status for a set of findings.
pub fn qos_status(found: &[Incompatibility]) -> Status {
    match found {
        [] => Status::new("qos", Level::Ok, "no incompatible QoS matches"),
        [one, rest @ ..] => {
            let message = if rest.is_empty() {
                one.describe()
            } else {
                format!("{} (and {} more)", one.describe(), rest.len())
            };
            let mut status = Status::new("qos", Level::Warn, message);
            for (i, f) in found.iter().enumerate() {
                status = status
                    .value(format!("{i}.topic"), &f.topic)
                    .value(format!("{i}.policy"), &f.policy)
                    .value(format!("{i}.other_guid"), &f.other)
                    .value(format!("{i}.other_kind"), &f.other_kind);
            }
            status
        }
    }
}

impl Diagnostics {
    /// Creates the /diagnostics publisher of `node`.
    pub fn new(node: &mut RosNode) -> Result<Diagnostics, StartupError> {
        let publisher = node.publisher::<DiagnosticArray>("/diagnostics", TopicRole::Event)?;
        Ok(Diagnostics {
            publisher,
            node_name: node.identity.name.clone(),
            clock: node.clock(),
            incompatibilities: node.incompatibility_slot(),
        })
    }

    /// The message for a set of statuses (exposed for tests and for the recorder), with the
    /// `qos` status appended.
    pub fn message(&self, statuses: &[Status]) -> DiagnosticArray {
        let found = self
            .incompatibilities
            .lock()
            .map(|f| f.clone())
            .unwrap_or_default();
        let qos = qos_status(&found);
        DiagnosticArray {
            header: Header {
                stamp: self.clock.stamp(self.clock.now()),
                frame_id: String::new(),
            },
            status: statuses
                .iter()
                .chain(std::iter::once(&qos))
                .map(|s| s.to_message(&self.node_name, "cpr"))
                .collect(),
        }
    }

    /// Publishes the statuses; a failed write is not fatal (diagnostics are best-effort news).
    pub fn publish(&self, statuses: &[Status]) {
        let _ = self.publisher.publish(self.message(statuses));
    }
}
