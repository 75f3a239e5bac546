//! The drive bridge's own figures and events as a bag carries them, so that the report says
//! what the bridge (`nodes/cpr-dct0040-bridge/src/node.rs`) says.
//!
//! **Loop latency** is the bridge's: from publishing a joint state to the arrival at the
//! bridge of the effort command computed from it (`LoopLatency` in
//! `nodes/cpr-dct0040-bridge/src/stats.rs`, 1 µs bins). The bridge reports it twice:
//! - at shutdown, one /rosout line `loop over … s: latency joint state → effort command
//!   p50 N µs, p99 N µs, max N µs (N samples); …` — the figure over the whole run, used
//!   when the bag has it;
//! - every second on /diagnostics, status `<node>: effort commands`, values
//!   `loop_latency_us_p50`, `_p99`, `_max` (over the last second) and
//!   `loop_latency_total_us_p99` (since the bridge started) — used otherwise: p99 is the
//!   last total p99, max the largest window max, p50 the median of the window p50s.
//!
//! Events the report does not count as faults (they are how a run starts and ends):
//! [`is_startup_wait`] and [`is_stale_after_stop`].

use cpr_msgs::diagnostic_msgs::DiagnosticStatus;
use serde::Serialize;

/// `control.loop_latency_s` of the report (seconds).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LoopLatencyReport {
    /// `bridge_summary` (the shutdown line), `bridge_diagnostics` (the 1 s windows) or
    /// `none` (the bag has neither).
    pub source: String,
    /// Samples (joint state → command pairs) when the summary line gives them.
    pub count: Option<u64>,
    /// Diagnostics windows that carried a latency.
    pub windows: u64,
    pub p50: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
}

/// The figures of the bridge's shutdown line: (p50, p99, max) µs and the sample count.
pub fn parse_loop_summary(msg: &str) -> Option<([u64; 3], u64)> {
    let rest = msg.strip_prefix("loop over ")?;
    let rest = &rest[rest.find("latency joint state")?..];
    let number_after = |key: &str| -> Option<u64> {
        let i = rest.find(key)? + key.len();
        let digits: String = rest[i..]
            .trim_start()
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        digits.parse().ok()
    };
    let p50 = number_after(" p50 ")?;
    let p99 = number_after(" p99 ")?;
    let max = number_after(" max ")?;
    let count = number_after("µs (")?;
    Some(([p50, p99, max], count))
}

/// Collects the bridge's latency from /rosout lines and /diagnostics statuses.
#[derive(Debug, Clone, Default)]
pub struct BridgeLatency {
    summary: Option<([u64; 3], u64)>,
    window_p50_us: Vec<u64>,
    window_max_us: u64,
    total_p99_us: Option<u64>,
}

impl BridgeLatency {
    /// A /rosout message text.
    pub fn on_log(&mut self, msg: &str) {
        if let Some(s) = parse_loop_summary(msg) {
            self.summary = Some(s);
        }
    }

    /// A /diagnostics status: the bridge's `effort commands` status carries the values.
    pub fn on_status(&mut self, s: &DiagnosticStatus) {
        if !is_component(&s.name, "effort commands") {
            return;
        }
        let value = |key: &str| -> Option<u64> {
            s.values
                .iter()
                .find(|kv| kv.key == key)
                .and_then(|kv| kv.value.trim().parse().ok())
        };
        let (Some(p50), Some(max)) = (value("loop_latency_us_p50"), value("loop_latency_us_max"))
        else {
            return;
        };
        if let Some(t) = value("loop_latency_total_us_p99").filter(|&t| t > 0) {
            self.total_p99_us = Some(t);
        }
        // An empty window (no joint state answered in that second) says 0 for all.
        if max == 0 {
            return;
        }
        self.window_p50_us.push(p50);
        self.window_max_us = self.window_max_us.max(max);
    }

    /// The report's `loop_latency_s`.
    pub fn report(&self) -> LoopLatencyReport {
        let s = |us: u64| Some(us as f64 * 1e-6);
        let windows = self.window_p50_us.len() as u64;
        if let Some(([p50, p99, max], count)) = self.summary {
            return LoopLatencyReport {
                source: "bridge_summary".into(),
                count: Some(count),
                windows,
                p50: s(p50),
                p99: s(p99),
                max: s(max),
            };
        }
        if windows == 0 {
            return LoopLatencyReport {
                source: "none".into(),
                count: None,
                windows,
                p50: None,
                p99: None,
                max: None,
            };
        }
        let mut p50s = self.window_p50_us.clone();
        p50s.sort_unstable();
        LoopLatencyReport {
            source: "bridge_diagnostics".into(),
            count: None,
            windows,
            p50: s(p50s[(p50s.len() - 1) / 2]),
            p99: self.total_p99_us.and_then(s),
            max: s(self.window_max_us),
        }
    }
}

/// Whether a diagnostics status name (`<node>: <component>`) is that component.
pub fn is_component(name: &str, component: &str) -> bool {
    name == component
        || name
            .strip_suffix(component)
            .is_some_and(|head| head.ends_with(": "))
}

/// The bridge waiting for the drive's first reply at start-up: its `drive` status
/// "drive not enabled: no reply from the drive" and its `serial link` status
/// "no reply from drive N (k timeouts)", as a diagnostics or /rosout event text. Only an
/// INFO event if the drive did reply afterwards (the report decides at the end).
pub fn is_startup_wait(message: &str) -> bool {
    message.contains("drive not enabled: no reply from the drive")
        || message.contains("no reply from drive ")
}

/// The bridge's `effort commands` going stale: after the controller's orderly stop it is
/// the normal end of a run (the launcher stops the controller before the bridge).
pub fn is_stale_after_stop(message: &str) -> bool {
    message.contains("effort commands stale")
}

/// A /rosout line of the controller (`cpr_controller`, `nodes/cpr-controller/src/main.rs`)
/// announcing its orderly stop.
pub fn is_controller_stop(node: &str, msg: &str) -> bool {
    node.contains("controller") && msg.starts_with("shutting down")
}

/// Whether a bridge `drive` status shows that the drive has answered: its `status_bits`
/// are known, or it is enabled.
pub fn drive_replied(s: &DiagnosticStatus) -> bool {
    if !is_component(&s.name, "drive") {
        return false;
    }
    let bits = s.values.iter().find(|kv| kv.key == "status_bits");
    match bits {
        Some(kv) => kv.value != "unknown",
        None => s.message == "enabled",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpr_msgs::diagnostic_msgs::KeyValue;

    /// The bridge's shutdown line as `loop_summary` in
    /// `nodes/cpr-dct0040-bridge/src/node.rs` formats it.
    const LINE: &str = "loop over 61.2 s: latency joint state → effort command p50 231 µs, p99 412 µs, max 1873 µs (61034 samples); 61200 cycles, 3 with a late torque, 0 overruns, 1 timeouts";

    fn commands(p50: u64, p99: u64, max: u64, total_p99: u64) -> DiagnosticStatus {
        DiagnosticStatus {
            level: DiagnosticStatus::OK,
            name: "cpr_dct0040_bridge: effort commands".into(),
            message: "fresh effort commands".into(),
            hardware_id: "cpr".into(),
            values: vec![
                KeyValue::new("loop_latency_us_p50", p50.to_string()),
                KeyValue::new("loop_latency_us_p99", p99.to_string()),
                KeyValue::new("loop_latency_us_max", max.to_string()),
                KeyValue::new("loop_latency_total_us_p99", total_p99.to_string()),
            ],
        }
    }

    #[test]
    fn the_bridge_shutdown_line_gives_its_figures() {
        assert_eq!(parse_loop_summary(LINE), Some(([231, 412, 1873], 61034)));
        assert_eq!(parse_loop_summary("loop over: nothing"), None);
        assert_eq!(parse_loop_summary("shutting down"), None);
    }

    #[test]
    fn the_shutdown_line_wins_over_the_windows() {
        let mut b = BridgeLatency::default();
        b.on_status(&commands(250, 400, 900, 410));
        b.on_log(LINE);
        let r = b.report();
        assert_eq!(r.source, "bridge_summary");
        assert_eq!(r.count, Some(61034));
        assert!((r.p50.unwrap() - 231e-6).abs() < 1e-12);
        assert!((r.p99.unwrap() - 412e-6).abs() < 1e-12);
        assert!((r.max.unwrap() - 1873e-6).abs() < 1e-12);
    }

    #[test]
    fn without_the_line_the_windows_give_median_p50_total_p99_and_largest_max() {
        let mut b = BridgeLatency::default();
        for (p50, max, total) in [(220, 800, 300), (240, 2500, 350), (230, 900, 360)] {
            b.on_status(&commands(p50, 0, max, total));
        }
        // An empty window and another component's status change nothing.
        b.on_status(&commands(0, 0, 0, 0));
        let mut other = commands(999, 999, 9999, 9999);
        other.name = "cpr_dct0040_bridge: drive".into();
        b.on_status(&other);
        let r = b.report();
        assert_eq!(r.source, "bridge_diagnostics");
        assert_eq!(r.windows, 3);
        assert!((r.p50.unwrap() - 230e-6).abs() < 1e-12);
        assert!((r.p99.unwrap() - 360e-6).abs() < 1e-12);
        assert!((r.max.unwrap() - 2500e-6).abs() < 1e-12);
        assert_eq!(BridgeLatency::default().report().source, "none");
    }

    #[test]
    fn component_names_match_the_whole_component() {
        assert!(is_component("cpr_dct0040_bridge: drive", "drive"));
        assert!(is_component("drive", "drive"));
        assert!(!is_component("cpr_dct0040_bridge: overdrive", "drive"));
    }
}
