//! Logging to stderr and /rosout with ROS 2 levels (`--ros-args --log-level`).

use cpr_params::{LogLevel, NodeIdentity};
use ros2_client::{NodeLoggingHandle, RosoutRaw};
use std::sync::Arc;

/// Severity of a log line, as rcl_interfaces/msg/Log numbers it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Debug = 10,
    Info = 20,
    Warn = 30,
    Error = 40,
    Fatal = 50,
}

impl Severity {
    fn label(self) -> &'static str {
        match self {
            Severity::Debug => "DEBUG",
            Severity::Info => "INFO",
            Severity::Warn => "WARN",
            Severity::Error => "ERROR",
            Severity::Fatal => "FATAL",
        }
    }

    fn ros(self) -> ros2_client::log::LogLevel {
        use ros2_client::log::LogLevel as L;
        match self {
            Severity::Debug => L::Debug,
            Severity::Info => L::Info,
            Severity::Warn => L::Warn,
            Severity::Error => L::Error,
            Severity::Fatal => L::Fatal,
        }
    }
}

/// Threshold for a `--log-level` value (`unset` means info, as rcl).
pub fn threshold(level: Option<LogLevel>) -> Severity {
    match level {
        Some(LogLevel::Debug) => Severity::Debug,
        Some(LogLevel::Warn) => Severity::Warn,
        Some(LogLevel::Error) => Severity::Error,
        Some(LogLevel::Fatal) => Severity::Fatal,
        _ => Severity::Info,
    }
}

/// Writes each line to stderr (`[LEVEL] [node]: text`) and to /rosout.
#[derive(Clone)]
pub struct Logger {
    rosout: Arc<NodeLoggingHandle>,
    name: String,
    threshold: Severity,
}

impl Logger {
    pub fn new(
        rosout: NodeLoggingHandle,
        identity: &NodeIdentity,
        level: Option<LogLevel>,
    ) -> Self {
        let name = if identity.namespace == "/" {
            identity.name.clone()
        } else {
            format!(
                "{}.{}",
                identity.namespace.trim_start_matches('/').replace('/', "."),
                identity.name
            )
        };
        Logger {
            rosout: Arc::new(rosout),
            name,
            threshold: threshold(level),
        }
    }

    pub fn log(&self, severity: Severity, text: &str) {
        if severity < self.threshold {
            return;
        }
        eprintln!("[{}] [{}]: {}", severity.label(), self.name, text);
        self.rosout.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            severity.ros(),
            &self.name,
            text,
            file!(),
            "",
            line!(),
        );
    }

    pub fn debug(&self, text: &str) {
        self.log(Severity::Debug, text)
    }
    pub fn info(&self, text: &str) {
        self.log(Severity::Info, text)
    }
    pub fn warn(&self, text: &str) {
        self.log(Severity::Warn, text)
    }
    pub fn error(&self, text: &str) {
        self.log(Severity::Error, text)
    }
}
