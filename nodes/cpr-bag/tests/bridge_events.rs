//! The report's loop latency is the drive bridge's own figure, and the bridge errors that
//! are how a run starts (waiting for the drive's first reply) and ends (stale commands after
//! the controller's orderly stop) are INFO events, not faults. A synthetic session
//! (`cpr_bag::synth`) with the bridge's /diagnostics and /rosout messages added, as
//! `nodes/cpr-dct0040-bridge/src/node.rs` writes them.

use cpr_bag::analysis::{Analyzer, Report};
use cpr_bag::synth::{generate, topics, Profile};
use cpr_msgs::cdr::to_payload;
use cpr_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use cpr_msgs::rcl_interfaces::Log;

const BRIDGE: &str = "cpr_dct0040_bridge";
const SUMMARY: &str = "loop over 8.0 s: latency joint state → effort command p50 231 µs, p99 412 µs, max 1873 µs (7012 samples); 8000 cycles, 0 with a late torque, 0 overruns, 0 timeouts";
const NO_REPLY: &str = "drive not enabled: no reply from the drive";
const STALE: &str = "effort commands stale (older than 3 cycles): zero torque";
/// The controller's orderly stop (s after the bag start); the bag's loop topics end there.
const STOP_S: f64 = 7.0;

/// One extra message: (time s, topic, type, payload).
type Extra = (f64, &'static str, &'static str, Vec<u8>);

fn status(
    component: &str,
    level: u8,
    message: &str,
    values: &[(&str, String)],
) -> DiagnosticStatus {
    DiagnosticStatus {
        level,
        name: format!("{BRIDGE}: {component}"),
        message: message.into(),
        hardware_id: "cpr".into(),
        values: values
            .iter()
            .map(|(k, v)| KeyValue::new(*k, v.clone()))
            .collect(),
    }
}

fn diagnostics(t: f64, statuses: Vec<DiagnosticStatus>) -> Extra {
    let m = DiagnosticArray {
        header: Default::default(),
        status: statuses,
    };
    (
        t,
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticArray",
        to_payload(&m).unwrap(),
    )
}

fn rosout(t: f64, level: u8, node: &str, msg: &str) -> Extra {
    let m = Log {
        level,
        name: node.into(),
        msg: msg.into(),
        ..Default::default()
    };
    (
        t,
        "/rosout",
        "rcl_interfaces/msg/Log",
        to_payload(&m).unwrap(),
    )
}

/// The bridge's `drive` status: before a reply its status bits are unknown.
fn drive(t: f64, replied: bool) -> Extra {
    let (level, message, bits) = if replied {
        (DiagnosticStatus::OK, "enabled", "ENABLED")
    } else {
        (DiagnosticStatus::ERROR, NO_REPLY, "unknown")
    };
    diagnostics(
        t,
        vec![status(
            "drive",
            level,
            message,
            &[("status_bits", bits.to_string())],
        )],
    )
}

/// The bridge's `effort commands` status with a latency window (µs).
fn commands(t: f64, level: u8, message: &str, p50: u32, max: u32, total_p99: u32) -> Extra {
    diagnostics(
        t,
        vec![status(
            "effort commands",
            level,
            message,
            &[
                ("loop_latency_us_p50", p50.to_string()),
                ("loop_latency_us_p99", (p50 + 100).to_string()),
                ("loop_latency_us_max", max.to_string()),
                ("loop_latency_total_us_p99", total_p99.to_string()),
            ],
        )],
    )
}

/// An 8 s session whose loop stops at `STOP_S`, fed with `extra` in log-time order.
fn analyse(extra: Vec<Extra>) -> Report {
    let p = Profile {
        duration_s: 8.0,
        ..Profile::default()
    };
    let topics = topics();
    let mut extra = extra;
    extra.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut extra = extra.into_iter().peekable();
    let mut a = Analyzer::new();
    let ns = |t: f64| p.epoch_ns + (t * 1e9).round() as u64;
    generate(&p, |m| {
        while let Some(e) = extra.next_if(|e| ns(e.0) <= m.log_time_ns) {
            a.feed(e.1, e.2, ns(e.0), &e.3);
        }
        let (name, ty, _) = &topics[m.topic];
        let looping = !name.ends_with("diagnostics") && !name.ends_with("status");
        if !looping || m.log_time_ns < ns(STOP_S) {
            a.feed(name, ty, m.log_time_ns, &m.data);
        }
    });
    for e in extra {
        a.feed(e.1, e.2, ns(e.0), &e.3);
    }
    a.finish();
    a.report()
}

/// A run as the launcher makes it: the bridge waits for the drive, the drive answers, the
/// controller stops first, the bridge then sees stale commands and stops.
fn orderly_run() -> Vec<Extra> {
    let ok = DiagnosticStatus::OK;
    vec![
        drive(0.2, false),
        rosout(0.2, Log::ERROR, BRIDGE, &format!("drive: {NO_REPLY}")),
        commands(
            0.2,
            DiagnosticStatus::WARN,
            "no effort command received yet: zero torque",
            0,
            0,
            0,
        ),
        drive(1.2, true),
        commands(1.2, ok, "fresh effort commands", 220, 800, 300),
        commands(2.2, ok, "fresh effort commands", 240, 2500, 350),
        commands(3.2, ok, "fresh effort commands", 230, 900, 360),
        rosout(
            STOP_S,
            Log::INFO,
            "cpr_controller",
            "shutting down: zero torque sent",
        ),
        commands(7.3, DiagnosticStatus::ERROR, STALE, 0, 0, 360),
        rosout(
            7.3,
            Log::ERROR,
            BRIDGE,
            &format!("effort commands: {STALE}"),
        ),
        rosout(7.6, Log::INFO, BRIDGE, SUMMARY),
        rosout(
            7.6,
            Log::INFO,
            BRIDGE,
            "shutting down: zero torque, drive disabled",
        ),
    ]
}

#[test]
fn loop_latency_is_the_bridges_shutdown_line() {
    let r = analyse(orderly_run());
    let l = &r.control.loop_latency_s;
    assert_eq!(l.source, "bridge_summary");
    assert_eq!(l.count, Some(7012));
    assert!((l.p50.unwrap() - 231e-6).abs() < 1e-12);
    assert!((l.p99.unwrap() - 412e-6).abs() < 1e-12);
    assert!((l.max.unwrap() - 1873e-6).abs() < 1e-12);
    // The recorder-observed lag is another quantity (the synthetic 0.3 ms), named as such.
    let lag = &r.control.recorder_lag_s;
    assert!((lag.mean.unwrap() - 0.0003).abs() < 1e-6);
    assert!(lag.source.starts_with("recorder-observed lag"));
}

#[test]
fn without_the_shutdown_line_loop_latency_comes_from_the_bridge_diagnostics() {
    let mut run = orderly_run();
    run.retain(|e| !(e.1 == "/rosout" && e.0 == 7.6));
    let r = analyse(run);
    let l = &r.control.loop_latency_s;
    assert_eq!(l.source, "bridge_diagnostics");
    assert_eq!(l.windows, 3);
    assert!((l.p50.unwrap() - 230e-6).abs() < 1e-12);
    assert!((l.p99.unwrap() - 360e-6).abs() < 1e-12);
    assert!((l.max.unwrap() - 2500e-6).abs() < 1e-12);
}

#[test]
fn start_up_wait_and_stale_after_the_controllers_stop_are_info_not_faults() {
    let r = analyse(orderly_run());
    let k = &r.control;
    assert!(k.faults.is_empty(), "{:?}", k.faults);
    let info: Vec<(f64, &str, Option<&str>)> = k
        .info
        .iter()
        .map(|e| (e.t_s, e.source.as_str(), e.note.as_deref()))
        .collect();
    assert_eq!(info.len(), 4, "{info:?}");
    let start = Some("start-up: before the drive's first reply");
    let stop = Some("after the controller's orderly stop");
    for (t, _, note) in &info {
        if *t < 1.0 {
            assert_eq!(*note, start);
        } else {
            assert!((*t - 7.3).abs() < 1e-6);
            assert_eq!(*note, stop);
        }
    }
    assert!(k.info.iter().all(|e| e.level == "INFO"));
    // The "no effort command received yet" WARN stays a warning.
    assert_eq!(k.warnings.len(), 1, "{:?}", k.warnings);
}

#[test]
fn the_same_errors_in_the_middle_of_a_run_are_faults() {
    let mut run = orderly_run();
    // The drive stops answering after it had answered; commands go stale while the
    // controller still runs.
    run.push(drive(4.0, false));
    run.push(commands(5.0, DiagnosticStatus::ERROR, STALE, 0, 0, 360));
    run.push(commands(
        5.5,
        DiagnosticStatus::OK,
        "fresh effort commands",
        230,
        900,
        360,
    ));
    let r = analyse(run);
    let f: Vec<(f64, &str)> = r
        .control
        .faults
        .iter()
        .map(|e| (e.t_s, e.message.as_str()))
        .collect();
    assert_eq!(f.len(), 2, "{f:?}");
    assert!((f[0].0 - 4.0).abs() < 1e-6 && f[0].1.ends_with(NO_REPLY));
    assert!((f[1].0 - 5.0).abs() < 1e-6 && f[1].1.ends_with(STALE));
    assert_eq!(r.control.info.len(), 4);
}

#[test]
fn a_drive_that_never_replies_is_a_fault() {
    let run = vec![
        drive(0.2, false),
        rosout(0.2, Log::ERROR, BRIDGE, &format!("drive: {NO_REPLY}")),
    ];
    let r = analyse(run);
    assert_eq!(r.control.faults.len(), 2, "{:?}", r.control.faults);
    assert!(r.control.info.is_empty());
}
