//! One component's health as diagnostic_updater reports it: what node cores return and the
//! node runtime publishes on /diagnostics (as `diagnostic_msgs/DiagnosticStatus`, named
//! `<node>: <component>`).

use crate::diagnostic_msgs::{DiagnosticStatus, KeyValue};

/// Level of a diagnostic status (`diagnostic_msgs/DiagnosticStatus` numbers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok = 0,
    Warn = 1,
    Error = 2,
    Stale = 3,
}

impl Level {
    /// The level of a `DiagnosticStatus.level` byte (unknown values are ERROR).
    pub fn from_byte(level: u8) -> Level {
        match level {
            0 => Level::Ok,
            1 => Level::Warn,
            3 => Level::Stale,
            _ => Level::Error,
        }
    }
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

    /// The message of node `node_name`: named `<node>: <component>`.
    pub fn to_message(&self, node_name: &str, hardware_id: &str) -> DiagnosticStatus {
        DiagnosticStatus {
            level: self.level as u8,
            name: format!("{node_name}: {}", self.component),
            message: self.message.clone(),
            hardware_id: hardware_id.into(),
            values: self
                .values
                .iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        }
    }
}
