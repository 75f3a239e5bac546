//! Logging to stderr and /rosout with ROS 2 levels (`--ros-args --log-level`).
//!
//! Each /rosout record carries its call site as rcl's do: `file` and `line` of the call
//! (the methods are `#[track_caller]`), and `function` when the line is logged through the
//! macros of [`crate::log_macros`] (the path of the enclosing function, e.g.
//! `cpr_controller::run`); the methods cannot know it and leave it empty. The writer's QoS is rcl's (see [`crate::rosout`]).

use cpr_msgs::rcl_interfaces::Log;
use cpr_params::{LogLevel, NodeIdentity};
use ros2_client::Publisher;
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
    rosout: Option<Arc<Publisher<Log>>>,
    name: String,
    threshold: Severity,
}

impl Logger {
    /// A logger named after the node (`cpr.cpr_controller`, as rcl names it) writing to
    /// `rosout` (stderr only with `None`), for lines at `level` and above.
    pub fn new(
        rosout: Option<Publisher<Log>>,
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
            rosout: rosout.map(Arc::new),
            name,
            threshold: threshold(level),
        }
    }

    /// Logs `text` with the caller's file and line.
    #[track_caller]
    pub fn log(&self, severity: Severity, text: &str) {
        let at = std::panic::Location::caller();
        self.log_at(severity, text, at.file(), "", at.line());
    }

    /// Logs `text` with an explicit call site (`function` may be empty).
    pub fn log_at(&self, severity: Severity, text: &str, file: &str, function: &str, line: u32) {
        if severity < self.threshold {
            return;
        }
        eprintln!("[{}] [{}]: {}", severity.label(), self.name, text);
        if let Some(rosout) = &self.rosout {
            let _ = rosout.publish(log_record(
                crate::time::now(),
                severity,
                &self.name,
                text,
                file,
                function,
                line,
            ));
        }
    }

    #[track_caller]
    pub fn debug(&self, text: &str) {
        self.log(Severity::Debug, text)
    }
    #[track_caller]
    pub fn info(&self, text: &str) {
        self.log(Severity::Info, text)
    }
    #[track_caller]
    pub fn warn(&self, text: &str) {
        self.log(Severity::Warn, text)
    }
    #[track_caller]
    pub fn error(&self, text: &str) {
        self.log(Severity::Error, text)
    }
}

/// The `rcl_interfaces/msg/Log` record of one line.
pub fn log_record(
    stamp: cpr_msgs::builtin_interfaces::Time,
    severity: Severity,
    name: &str,
    text: &str,
    file: &str,
    function: &str,
    line: u32,
) -> Log {
    Log {
        stamp,
        level: severity as u8,
        name: name.to_string(),
        msg: text.to_string(),
        file: file.to_string(),
        function: function.to_string(),
        line,
    }
}

/// Forwards what RustDDS and ros2-client log (through the `log` crate) at WARN and above to
/// `logger` (stderr and /rosout): their reports of refused matches, lost participants and
/// failed writes would otherwise be lost. The first node of a process installs it; the same
/// text is forwarded at most once every [`FORWARD_REPEAT`] (with a count of the repeats).
pub fn forward_dds_log(logger: &Logger) {
    let forwarder = FORWARDER.get_or_init(|| DdsLogForwarder {
        logger: std::sync::Mutex::new(None),
        seen: std::sync::Mutex::new(std::collections::HashMap::new()),
    });
    if let Ok(mut slot) = forwarder.logger.lock() {
        if slot.is_none() {
            *slot = Some(logger.clone());
        }
    }
    if log::set_logger(forwarder).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
}

/// What RustDDS logs at WARN that is not a problem of the node:
/// - a datagram longer than an Ethernet frame (discovery data, large diagnostics; the kernel
///   fragments it, loopback carries 64 KiB);
/// - /clock seen with two types: ros2-client 0.12's spinner reads /clock as
///   builtin_interfaces/Time in every node, while /clock is rosgraph_msgs/Clock (the
///   simulator's, cpr-play's, every ROS 2 publisher's). The nodes' own /clock reader
///   (`use_sim_time`) has the right type; the two types have the same CDR layout;
/// - a service request without the related-sample-identity inline QoS (ros2-client's own
///   clients, Cyclone DDS's Python binding): the server answers it under the request's own
///   sample identity, as RPC over DDS's enhanced mapping defines.
fn benign(text: &str) -> bool {
    text.contains("Message size = ")
        || text.contains("related_sample_identity missing")
        || (text.contains("Inconsistent topic update")
            && text.contains("rosgraph_msgs::msg::dds_::Clock_")
            && text.contains("builtin_interfaces::msg::dds_::Time_"))
}

/// Set when the node shuts down: what the libraries log while their participant is being
/// dropped (its tasks already gone) is the teardown, not a fault.
static FORWARD_STOPPED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Stops forwarding (called when the node shuts down).
pub fn stop_forwarding() {
    FORWARD_STOPPED.store(true, std::sync::atomic::Ordering::Release);
}

/// How often the same forwarded text may repeat.
pub const FORWARD_REPEAT: std::time::Duration = std::time::Duration::from_secs(10);

static FORWARDER: std::sync::OnceLock<DdsLogForwarder> = std::sync::OnceLock::new();

struct DdsLogForwarder {
    logger: std::sync::Mutex<Option<Logger>>,
    /// Per text: when it was last forwarded and how many times it came since.
    seen: std::sync::Mutex<std::collections::HashMap<String, (std::time::Instant, u64)>>,
}

thread_local! {
    /// Set while a forwarded line is being written: what the writing itself logs is dropped.
    static FORWARDING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

impl log::Log for DdsLogForwarder {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::Level::Warn
            && (metadata.target().starts_with("rustdds")
                || metadata.target().starts_with("ros2_client"))
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata())
            || FORWARDING.with(|f| f.get())
            || FORWARD_STOPPED.load(std::sync::atomic::Ordering::Acquire)
        {
            return;
        }
        let text = format!("{}: {}", record.target(), record.args());
        if benign(&text) {
            return;
        }
        let repeats = {
            let Ok(mut seen) = self.seen.lock() else {
                return;
            };
            let now = std::time::Instant::now();
            if seen.len() > 1000 {
                seen.retain(|_, (at, _)| now.duration_since(*at) < FORWARD_REPEAT);
            }
            let entry = seen.entry(text.clone()).or_insert((now, u64::MAX));
            if entry.1 != u64::MAX && now.duration_since(entry.0) < FORWARD_REPEAT {
                entry.1 += 1;
                return;
            }
            let repeats = if entry.1 == u64::MAX { 0 } else { entry.1 };
            *entry = (now, 0);
            repeats
        };
        let Some(logger) = self.logger.lock().ok().and_then(|l| l.clone()) else {
            return;
        };
        let text = if repeats > 0 {
            format!("{text} (repeated {repeats} times)")
        } else {
            text
        };
        FORWARDING.with(|f| f.set(true));
        let severity = match record.level() {
            log::Level::Error => Severity::Error,
            _ => Severity::Warn,
        };
        logger.log_at(
            severity,
            &text,
            record.file().unwrap_or_default(),
            record.module_path().unwrap_or_default(),
            record.line().unwrap_or_default(),
        );
        FORWARDING.with(|f| f.set(false));
    }

    fn flush(&self) {}
}

#[cfg(test)]
mod tests {
    use super::benign;

    #[test]
    fn library_reports_that_are_no_fault_of_the_node_are_not_forwarded() {
        assert!(benign(
            "ros2_client::service::wrappers: RequestWrapper::unwrap: related_sample_identity \
             missing. Using sample_identity = RmwRequestId { .. }"
        ));
        assert!(benign(
            "rustdds::discovery::discovery_db: Inconsistent topic update from GUID {..}: type \
             was: \"rosgraph_msgs::msg::dds_::Clock_\" new type: \
             \"builtin_interfaces::msg::dds_::Time_\""
        ));
        // A real type conflict on another topic is forwarded.
        assert!(!benign(
            "rustdds::discovery::discovery_db: Inconsistent topic update from GUID {..}: type \
             was: \"sensor_msgs::msg::dds_::JointState_\" new type: \
             \"std_msgs::msg::dds_::String_\""
        ));
        assert!(!benign("rustdds: Writer refused a match: incompatible QoS"));
    }
}
