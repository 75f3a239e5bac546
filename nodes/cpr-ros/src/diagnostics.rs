//! Publishing node health on /diagnostics (diagnostic_msgs/DiagnosticArray), the way
//! diagnostic_updater does: one status per component, named `<node>: <component>`.

use crate::node::{RosNode, StartupError};
use crate::qos::TopicRole;
use crate::qos_audit::Incompatibility;
use crate::time;
use cpr_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use cpr_msgs::std_msgs::Header;
use ros2_client::Publisher;
use std::sync::{Arc, Mutex};

/// Level of a diagnostic status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok = 0,
    Warn = 1,
    Error = 2,
    Stale = 3,
}

/// One component's health.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub component: String,
    pub level: Level,
    pub message: String,
    pub values: Vec<(String, String)>,
}

impl Status {
    pub fn new(component: impl Into<String>, level: Level, message: impl Into<String>) -> Self {
        Status {
            component: component.into(),
            level,
            message: message.into(),
            values: Vec::new(),
        }
    }

    /// Adds a key/value pair shown by rqt_robot_monitor and read by the supervisor.
    pub fn value(mut self, key: impl Into<String>, value: impl ToString) -> Self {
        self.values.push((key.into(), value.to_string()));
        self
    }
}

/// Publisher of /diagnostics for one node. Every message also carries the node's `qos`
/// status: WARN naming each incompatible QoS match the runtime's audit found
/// ([`crate::qos_audit`]), OK when there is none.
pub struct Diagnostics {
    publisher: Publisher<DiagnosticArray>,
    node_name: String,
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
                stamp: time::now(),
                frame_id: String::new(),
            },
            status: statuses
                .iter()
                .chain(std::iter::once(&qos))
                .map(|s| DiagnosticStatus {
                    level: s.level as u8,
                    name: format!("{}: {}", self.node_name, s.component),
                    message: s.message.clone(),
                    hardware_id: "cpr".into(),
                    values: s
                        .values
                        .iter()
                        .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                        .collect(),
                })
                .collect(),
        }
    }

    /// Publishes the statuses; a failed write is not fatal (diagnostics are best-effort news).
    pub fn publish(&self, statuses: &[Status]) {
        let _ = self.publisher.publish(self.message(statuses));
    }
}
