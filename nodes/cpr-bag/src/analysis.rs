//! The CPR review and the control view of a bag, computed by streaming accumulators fed
//! one message at a time ([`Analyzer::feed`]). Memory is O(strokes + pauses + events),
//! not O(messages): each topic decodes only what it needs (joint states, effort commands
//! and joint setpoints are only counted and timed).
//!
//! Time base: seconds since the bag's first message (log time). Signals use their header
//! stamps (log time when a stamp is zero); counts, gaps and latency use log times.

use crate::bridge::{self, BridgeLatency, LoopLatencyReport};
use crate::series::{self, OverlayRecorder, PoseRecorder, RobotDrawing, StrokePose};
use crate::stats::{Envelope, Histogram, LogHistogram, Running, Summary};
use crate::strokes::{Stroke, StrokeTracker, ONSET_BELOW_START};
use cpr_msgs::cdr::from_payload;
use cpr_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use cpr_msgs::geometry_msgs::PointStamped;
use cpr_msgs::rcl_interfaces::Log;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::{ControllerState, CprStatus, TaskSetpoint};
use serde::Serialize;
use std::collections::{HashMap, VecDeque};

/// Guideline rate range (1/min).
pub const RATE_RANGE: (f64, f64) = (100.0, 120.0);
/// Guideline depth range (m).
pub const DEPTH_RANGE: (f64, f64) = (0.050, 0.060);
/// Longest acceptable pause (s).
pub const MAX_PAUSE_S: f64 = 10.0;
/// Shortest hands-off interval counted as a pause (s).
pub const MIN_PAUSE_S: f64 = 1.0;
/// A residual at or below this is full recoil (m).
pub const FULL_RECOIL_M: f64 = 0.001;
/// Window after each start in which the joint errors' settling time is measured (s).
pub const SETTLING_WINDOW_S: f64 = 2.0;
/// Histogram of the recorder-observed lag: 20 µs bins up to 100 ms.
const LATENCY_BIN_S: f64 = 20e-6;
const LATENCY_BINS: usize = 5000;
/// Cap on listed events (faults, warnings) and gaps per topic; beyond it they are counted.
const MAX_EVENTS: usize = 500;
const MAX_GAPS_PER_TOPIC: usize = 200;

/// What a topic is to the analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Status,
    Platform,
    Controller,
    JointStates,
    Effort,
    JointSetpoint,
    TaskSetpoint,
    Diagnostics,
    Rosout,
    Other,
}

impl Role {
    /// From the topic's name and type.
    pub fn of(topic: &str, type_name: &str) -> Role {
        match type_name {
            "cpr_msgs/msg/CprStatus" => Role::Status,
            "cpr_msgs/msg/ControllerState" => Role::Controller,
            "cpr_msgs/msg/JointSetpoint" => Role::JointSetpoint,
            "cpr_msgs/msg/TaskSetpoint" => Role::TaskSetpoint,
            "diagnostic_msgs/msg/DiagnosticArray" => Role::Diagnostics,
            "rcl_interfaces/msg/Log" => Role::Rosout,
            "geometry_msgs/msg/PointStamped" if topic.ends_with("platform_position") => {
                Role::Platform
            }
            "sensor_msgs/msg/JointState" if topic.ends_with("joint_states") => Role::JointStates,
            "std_msgs/msg/Float64MultiArray" if topic.ends_with("effort_command") => Role::Effort,
            _ => Role::Other,
        }
    }

    /// Periodic loop topics, checked for gaps.
    fn is_stream(self) -> bool {
        matches!(
            self,
            Role::Platform
                | Role::Controller
                | Role::JointStates
                | Role::Effort
                | Role::JointSetpoint
                | Role::TaskSetpoint
        )
    }
}

/// Gap detection: the threshold is 5× the median of the first intervals (at least 5 ms).
#[derive(Debug, Clone, Default)]
struct GapDetector {
    first: Vec<(f64, f64)>,
    threshold: Option<f64>,
    gaps: Vec<Gap>,
    more: u64,
}

const GAP_LEARN: usize = 200;

impl GapDetector {
    fn interval(&mut self, topic: &str, t_prev: f64, dt: f64) {
        match self.threshold {
            Some(th) => {
                if dt > th {
                    self.record(topic, t_prev, dt);
                }
            }
            None => {
                self.first.push((t_prev, dt));
                if self.first.len() >= GAP_LEARN {
                    self.learn(topic);
                }
            }
        }
    }

    fn learn(&mut self, topic: &str) {
        let mut d: Vec<f64> = self.first.iter().map(|x| x.1).collect();
        if d.is_empty() {
            return;
        }
        d.sort_by(f64::total_cmp);
        let th = (5.0 * d[d.len() / 2]).max(0.005);
        self.threshold = Some(th);
        for (t, dt) in std::mem::take(&mut self.first) {
            if dt > th {
                self.record(topic, t, dt);
            }
        }
    }

    fn record(&mut self, topic: &str, t: f64, dt: f64) {
        if self.gaps.len() < MAX_GAPS_PER_TOPIC {
            self.gaps.push(Gap {
                topic: topic.to_string(),
                t_s: t,
                duration_s: dt,
            });
        } else {
            self.more += 1;
        }
    }
}

#[derive(Debug, Clone)]
struct TopicState {
    name: String,
    type_name: String,
    role: Role,
    count: u64,
    bytes: u64,
    first: Option<f64>,
    last: Option<f64>,
    decode_errors: u64,
    first_decode_error: Option<String>,
    gaps: GapDetector,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    Setpoint,
    Status,
    Inferred,
}

impl Source {
    fn name(self) -> &'static str {
        match self {
            Source::Setpoint => "task_setpoint",
            Source::Status => "status",
            Source::Inferred => "inferred_recoil",
        }
    }
}

#[derive(Debug, Clone)]
struct SessionState {
    begin: f64,
    source: Source,
    tracker: StrokeTracker,
    /// Last stroke end (for ending inferred sessions).
    last_stroke: f64,
}

/// Sliding maximum of z over a time window (for the inferred start).
#[derive(Debug, Clone, Default)]
struct SlidingMax {
    q: VecDeque<(f64, f64)>,
}

impl SlidingMax {
    const WINDOW: f64 = 0.8;
    fn push(&mut self, t: f64, z: f64) -> f64 {
        while self.q.back().is_some_and(|b| b.1 <= z) {
            self.q.pop_back();
        }
        self.q.push_back((t, z));
        while self.q.front().is_some_and(|f| f.0 < t - Self::WINDOW) {
            self.q.pop_front();
        }
        self.q.front().map(|f| f.1).unwrap_or(z)
    }
}

#[derive(Debug, Clone)]
struct SettlingWindow {
    start: f64,
    samples: Vec<(f64, [f64; 3])>,
}

/// Streaming analysis of one bag.
#[derive(Debug, Clone)]
pub struct Analyzer {
    origin_ns: Option<u64>,
    last_log: f64,
    messages: u64,
    topics: Vec<TopicState>,
    index: HashMap<String, usize>,
    // Phases and sessions.
    phase_setpoint: Option<String>,
    phase_status: Option<String>,
    paused_setpoint: Vec<(f64, f64)>,
    paused_status: Vec<(f64, f64)>,
    paused_since: [Option<f64>; 2],
    modes: Vec<(f64, String)>,
    sessions: Vec<SessionInfo>,
    session: Option<SessionState>,
    pending_status_start: Option<f64>,
    last_platform: Option<(f64, f64)>,
    sliding: SlidingMax,
    strokes: Vec<Stroke>,
    starts: Vec<f64>,
    // Status as reported by the trajectory node.
    last_status: Option<CprStatus>,
    estop: bool,
    // Control.
    pos_err: [Running; 3],
    vel_err: [Running; 3],
    joint_names: Vec<String>,
    saturated_s: [f64; 3],
    saturated_any_s: f64,
    last_ctrl_stamp: Option<f64>,
    loop_period: Running,
    recorder_lag: Running,
    recorder_lag_hist: Histogram,
    recorder_lag_log: LogHistogram,
    bridge_latency: BridgeLatency,
    /// Log time of the first bridge `drive` status showing a reply from the drive.
    drive_first_reply: Option<f64>,
    /// Log time of the controller's orderly stop (its "shutting down" /rosout line).
    controller_stop: Option<f64>,
    measurement_age: Running,
    settling: Option<SettlingWindow>,
    settling_results: Vec<Settling>,
    controller_fault: Option<usize>,
    events: Vec<Event>,
    events_dropped: u64,
    diag_levels: HashMap<String, u8>,
    rosout_warnings: u64,
    diag_problems: u64,
    // Plots.
    err_env: Envelope<3>,
    depth_env: Envelope<1>,
    /// Stroke traces and poses, only for `cpr-bag plot` ([`Analyzer::for_plots`]).
    plots: Option<Box<PlotRecorders>>,
}

#[derive(Debug, Clone)]
struct PlotRecorders {
    overlay: OverlayRecorder,
    poses: PoseRecorder,
    /// The robot the figure of the robot is drawn from.
    robot: cpr_model::RobotModel,
}

impl Default for Analyzer {
    fn default() -> Self {
        Analyzer::new()
    }
}

fn rel(origin: u64, ns: i128) -> f64 {
    (ns - origin as i128) as f64 * 1e-9
}

fn stamp_ns(t: &cpr_msgs::builtin_interfaces::Time) -> i128 {
    i128::from(t.sec) * 1_000_000_000 + i128::from(t.nanosec)
}

impl Analyzer {
    pub fn new() -> Self {
        Analyzer {
            origin_ns: None,
            last_log: 0.0,
            messages: 0,
            topics: Vec::new(),
            index: HashMap::new(),
            phase_setpoint: None,
            phase_status: None,
            paused_setpoint: Vec::new(),
            paused_status: Vec::new(),
            paused_since: [None, None],
            modes: Vec::new(),
            sessions: Vec::new(),
            session: None,
            pending_status_start: None,
            last_platform: None,
            sliding: SlidingMax::default(),
            strokes: Vec::new(),
            starts: Vec::new(),
            last_status: None,
            estop: false,
            pos_err: [Running::default(); 3],
            vel_err: [Running::default(); 3],
            joint_names: Vec::new(),
            saturated_s: [0.0; 3],
            saturated_any_s: 0.0,
            last_ctrl_stamp: None,
            loop_period: Running::default(),
            recorder_lag: Running::default(),
            recorder_lag_hist: Histogram::new(0.0, LATENCY_BIN_S, LATENCY_BINS),
            recorder_lag_log: LogHistogram::new(1e-6, 1.0, 20),
            bridge_latency: BridgeLatency::default(),
            drive_first_reply: None,
            controller_stop: None,
            measurement_age: Running::default(),
            settling: None,
            settling_results: Vec::new(),
            controller_fault: None,
            events: Vec::new(),
            events_dropped: 0,
            diag_levels: HashMap::new(),
            rosout_warnings: 0,
            diag_problems: 0,
            err_env: Envelope::new(0.001, 4000),
            depth_env: Envelope::new(0.001, 4000),
            plots: None,
        }
    }

    /// An analyzer that also records what the per-stroke figures need: every stroke's depth
    /// over its cycle and the joint states at its top and bottom (it decodes every joint
    /// state, which the report alone does not).
    pub fn for_plots() -> Self {
        Analyzer::for_plots_of(cpr_model::RobotModel::prototype())
    }

    /// As [`Analyzer::for_plots`], the robot figure drawn from `robot` (a robot whose
    /// geometry differs from the prototype's: `cpr-bag plot --params`).
    pub fn for_plots_of(robot: cpr_model::RobotModel) -> Self {
        Analyzer {
            plots: Some(Box::new(PlotRecorders {
                overlay: OverlayRecorder::default(),
                poses: PoseRecorder::default(),
                robot,
            })),
            ..Analyzer::new()
        }
    }

    /// Messages fed so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Feeds one message: its topic, type, log time (ns) and CDR payload (with header).
    pub fn feed(&mut self, topic: &str, type_name: &str, log_time_ns: u64, data: &[u8]) {
        let origin = *self.origin_ns.get_or_insert(log_time_ns);
        let t_log = rel(origin, log_time_ns as i128);
        self.last_log = self.last_log.max(t_log);
        self.messages += 1;
        let ti = match self.index.get(topic) {
            Some(&i) => i,
            None => {
                self.topics.push(TopicState {
                    name: topic.to_string(),
                    type_name: type_name.to_string(),
                    role: Role::of(topic, type_name),
                    count: 0,
                    bytes: 0,
                    first: None,
                    last: None,
                    decode_errors: 0,
                    first_decode_error: None,
                    gaps: GapDetector::default(),
                });
                self.index.insert(topic.to_string(), self.topics.len() - 1);
                self.topics.len() - 1
            }
        };
        let role = {
            let ts = &mut self.topics[ti];
            ts.count += 1;
            ts.bytes += data.len() as u64;
            if ts.first.is_none() {
                ts.first = Some(t_log);
            }
            if let Some(prev) = ts.last {
                if ts.role.is_stream() {
                    ts.gaps.interval(&ts.name, prev, t_log - prev);
                }
            }
            ts.last = Some(t_log);
            ts.role
        };
        let result = match role {
            Role::Status => {
                from_payload::<CprStatus>(data).map(|m| self.on_status(origin, t_log, m))
            }
            Role::Platform => from_payload::<PointStamped>(data).map(|m| {
                let t = self.signal_time(origin, &m.header.stamp, t_log);
                self.on_platform(t, m.point.z)
            }),
            Role::TaskSetpoint => from_payload::<TaskSetpoint>(data).map(|m| {
                let t = self.signal_time(origin, &m.header.stamp, t_log);
                self.on_phase(Source::Setpoint, t, &m.phase, Some(m.position.z));
            }),
            Role::Controller => from_payload::<ControllerState>(data)
                .map(|m| self.on_controller(origin, t_log, log_time_ns, m)),
            Role::Diagnostics => {
                from_payload::<DiagnosticArray>(data).map(|m| self.on_diagnostics(t_log, m))
            }
            Role::Rosout => from_payload::<Log>(data).map(|m| self.on_rosout(t_log, m)),
            // Joint states only for the joint names (the first message) and the figures' poses;
            // the rest is timing.
            Role::JointStates if self.joint_names.is_empty() || self.plots.is_some() => {
                from_payload::<JointState>(data).map(|m| {
                    let t = self.signal_time(origin, &m.header.stamp, t_log);
                    if let (Some(p), [a, b, c, ..]) = (self.plots.as_mut(), m.position.as_slice()) {
                        p.poses.push(t, [*a, *b, *c]);
                    }
                    if self.joint_names.is_empty() {
                        self.joint_names = m.name;
                    }
                })
            }
            Role::JointStates | Role::Effort | Role::JointSetpoint | Role::Other => Ok(()),
        };
        if let Err(e) = result {
            let ts = &mut self.topics[ti];
            ts.decode_errors += 1;
            if ts.first_decode_error.is_none() {
                ts.first_decode_error = Some(format!("at t = {t_log:.3} s: {e}"));
            }
        }
    }

    fn signal_time(
        &self,
        origin: u64,
        stamp: &cpr_msgs::builtin_interfaces::Time,
        t_log: f64,
    ) -> f64 {
        let ns = stamp_ns(stamp);
        if ns == 0 {
            t_log
        } else {
            rel(origin, ns)
        }
    }

    fn event(&mut self, t: f64, source: &str, level: &str, message: String) -> Option<usize> {
        if self.events.len() >= MAX_EVENTS {
            self.events_dropped += 1;
            return None;
        }
        // The start-up wait for the drive and the stale commands after the controller's
        // orderly stop are how a run begins and ends, not faults (see `bridge`).
        let startup = level != "WARN"
            && self.drive_first_reply.is_none()
            && bridge::is_startup_wait(&message);
        let stop = level != "WARN"
            && self.controller_stop.is_some()
            && bridge::is_stale_after_stop(&message);
        let (level, note) = if stop {
            (
                "INFO",
                Some("after the controller's orderly stop".to_string()),
            )
        } else {
            (level, None)
        };
        self.events.push(Event {
            t_s: t,
            source: source.to_string(),
            level: level.to_string(),
            message,
            duration_s: None,
            note,
            startup_wait: startup,
        });
        Some(self.events.len() - 1)
    }

    fn on_status(&mut self, origin: u64, t_log: f64, m: CprStatus) {
        let t = self.signal_time(origin, &m.header.stamp, t_log);
        if self.modes.last().map(|x| x.1.as_str()) != Some(m.mode.as_str()) {
            self.modes.push((t, m.mode.clone()));
        }
        if m.estop && !self.estop {
            self.event(t, "status", "ERROR", "e-stop latched".into());
        }
        self.estop = m.estop;
        if m.phase == CprStatus::PHASE_STOPPED && self.phase_status.as_deref() != Some("STOPPED") {
            self.event(t, "status", "WARN", "phase STOPPED".into());
        }
        self.on_phase(Source::Status, t, &m.phase, None);
        self.last_status = Some(m);
    }

    /// A phase seen on /cpr/task_setpoint or /cpr/status.
    fn on_phase(&mut self, source: Source, t: f64, phase: &str, z: Option<f64>) {
        let slot = match source {
            Source::Setpoint => &mut self.phase_setpoint,
            _ => &mut self.phase_status,
        };
        if slot.as_deref() == Some(phase) {
            return;
        }
        let old = slot.replace(phase.to_string());
        let running = |p: Option<&str>| matches!(p, Some("ACTIVE") | Some("PAUSED"));
        // PAUSED intervals.
        let k = usize::from(source != Source::Setpoint);
        if phase == "PAUSED" {
            self.paused_since[k] = Some(t);
        } else if let Some(t0) = self.paused_since[k].take() {
            let list = if k == 0 {
                &mut self.paused_setpoint
            } else {
                &mut self.paused_status
            };
            list.push((t0, t));
        }
        let was_running = running(old.as_deref());
        if phase == "ACTIVE" && !was_running {
            if self.starts.last().is_none_or(|&s| (t - s).abs() > 0.5) {
                self.starts.push(t);
                self.begin_settling(t);
            }
            match source {
                Source::Setpoint => {
                    let z = z.expect("setpoint carries z");
                    let replace = match &self.session {
                        Some(s) => {
                            s.source != Source::Setpoint
                                && t - s.begin < 0.5
                                && s.tracker.strokes() == 0
                        }
                        None => false,
                    };
                    if replace {
                        let s = self.session.as_mut().expect("checked");
                        s.tracker = StrokeTracker::new(z, self.sessions.len() - 1);
                        s.source = Source::Setpoint;
                        let info = self.sessions.last_mut().expect("session");
                        info.start_z_m = z;
                        info.start_source = Source::Setpoint.name().into();
                    } else if self
                        .session
                        .as_ref()
                        .is_none_or(|s| t - s.begin >= 0.5 || s.source == Source::Inferred)
                    {
                        self.begin_session(t, z, Source::Setpoint);
                    }
                }
                _ => {
                    let recent = self
                        .session
                        .as_ref()
                        .is_some_and(|s| (t - s.begin).abs() < 0.5);
                    if !recent {
                        match self.last_platform {
                            Some((_, z)) => self.begin_session(t, z, Source::Status),
                            None => self.pending_status_start = Some(t),
                        }
                    }
                }
            }
        } else if was_running && !running(Some(phase)) {
            // Only the preferred source ends a session.
            if source == Source::Setpoint || self.phase_setpoint.is_none() {
                self.end_session(t);
            }
        }
    }

    fn begin_session(&mut self, t: f64, z: f64, source: Source) {
        self.end_session(t);
        self.sessions.push(SessionInfo {
            t_s: t,
            end_t_s: None,
            start_z_m: z,
            start_source: source.name().into(),
            compressions: 0,
        });
        self.session = Some(SessionState {
            begin: t,
            source,
            tracker: StrokeTracker::new(z, self.sessions.len() - 1),
            last_stroke: t,
        });
    }

    fn end_session(&mut self, t: f64) {
        self.pending_status_start = None;
        if let Some(p) = self.plots.as_mut() {
            p.overlay.end_session();
        }
        if let Some(mut s) = self.session.take() {
            s.tracker.finish(&mut self.strokes);
            if let Some(info) = self.sessions.last_mut() {
                info.end_t_s = Some(t);
                info.compressions = s.tracker.strokes();
            }
        }
    }

    fn on_platform(&mut self, t: f64, z: f64) {
        if !(t.is_finite() && z.is_finite()) {
            return;
        }
        self.last_platform = Some((t, z));
        if self.pending_status_start.take().is_some() {
            self.begin_session(t, z, Source::Status);
        }
        let window_max = self.sliding.push(t, z);
        if self.phase_setpoint.is_none() && self.phase_status.is_none() {
            // No phase information: infer the start as the recoil position of the strokes.
            let stale = self
                .session
                .as_ref()
                .is_some_and(|s| s.source == Source::Inferred && t - s.last_stroke > 5.0);
            if stale {
                self.end_session(t);
            }
            if self.session.is_none() && z < window_max - ONSET_BELOW_START {
                self.begin_session(t, window_max, Source::Inferred);
            }
        }
        if let Some(s) = self.session.as_mut() {
            let before = self.strokes.len();
            let depth = s.tracker.start_z() - z;
            if let Some(p) = self.plots.as_mut() {
                p.overlay.push(t, depth);
            }
            s.tracker.update(t, z, &mut self.strokes);
            if self.strokes.len() > before {
                s.last_stroke = t;
                if let Some(p) = self.plots.as_mut() {
                    for i in before..self.strokes.len() {
                        let k = self.strokes[i];
                        p.overlay.stroke_found(i, &k);
                        if let Some(tr) = p.overlay.traces().last().filter(|tr| tr.stroke == i) {
                            p.poses.stroke_found(i, tr.t0, k.bottom);
                        }
                    }
                }
            }
            self.depth_env.push(t, [depth]);
        }
    }

    fn begin_settling(&mut self, t: f64) {
        self.finish_settling();
        self.settling = Some(SettlingWindow {
            start: t,
            samples: Vec::new(),
        });
    }

    fn finish_settling(&mut self) {
        let Some(w) = self.settling.take() else {
            return;
        };
        let span = w.samples.last().map(|s| s.0 - w.start).unwrap_or(0.0);
        let mut out = Settling {
            t_s: w.start,
            window_s: span.max(0.0),
            settling_time_s: [None; 3],
            band_rad: [None; 3],
        };
        if span >= SETTLING_WINDOW_S * 0.5 {
            let mid = w.start + span / 2.0;
            for j in 0..3 {
                let steady = w
                    .samples
                    .iter()
                    .filter(|s| s.0 >= mid)
                    .map(|s| s.1[j].abs())
                    .fold(0.0, f64::max);
                let band = (1.2 * steady).max(1e-4);
                let last_out = w
                    .samples
                    .iter()
                    .rfind(|s| s.0 < mid && s.1[j].abs() > band)
                    .map(|s| s.0);
                out.band_rad[j] = Some(band);
                out.settling_time_s[j] =
                    Some(last_out.map(|t| t - w.start).unwrap_or(0.0).max(0.0));
            }
        }
        self.settling_results.push(out);
    }

    fn on_controller(&mut self, origin: u64, t_log: f64, log_ns: u64, m: ControllerState) {
        let t = self.signal_time(origin, &m.header.stamp, t_log);
        let stamp = stamp_ns(&m.header.stamp);
        if stamp != 0 {
            let lat = (log_ns as i128 - stamp) as f64 * 1e-9;
            self.recorder_lag.push(lat);
            self.recorder_lag_hist.push(lat);
            self.recorder_lag_log.push(lat);
        }
        // A controller answering again after its stop is running again.
        if self.controller_stop.is_some_and(|s| t_log > s + 0.5) {
            self.controller_stop = None;
        }
        self.measurement_age.push(m.measurement_age);
        let dt = self.last_ctrl_stamp.map(|p| t - p);
        self.last_ctrl_stamp = Some(t);
        if let Some(dt) = dt {
            if dt > 0.0 {
                self.loop_period.push(dt);
            }
        }
        let mut e = [f64::NAN; 3];
        for (j, ej) in e.iter_mut().enumerate() {
            if let Some(&x) = m.position_error.get(j) {
                self.pos_err[j].push(x);
                *ej = x;
            }
            if let Some(&x) = m.velocity_error.get(j) {
                self.vel_err[j].push(x);
            }
        }
        self.err_env.push(t, e);
        if let Some(dt) = dt.filter(|d| *d > 0.0) {
            let dt = dt.min(0.01);
            let mut any = false;
            for (j, s) in m.saturated.iter().take(3).enumerate() {
                if *s {
                    self.saturated_s[j] += dt;
                    any = true;
                }
            }
            if any {
                self.saturated_any_s += dt;
            }
        }
        if m.fault {
            if self.controller_fault.is_none() {
                let reason = if m.fault_reason.is_empty() {
                    "fault".to_string()
                } else {
                    m.fault_reason.clone()
                };
                self.controller_fault = self
                    .event(t, "controller_state", "ERROR", reason)
                    .or(Some(usize::MAX));
            }
        } else if let Some(i) = self.controller_fault.take() {
            if let Some(ev) = self.events.get_mut(i) {
                ev.duration_s = Some(t - ev.t_s);
            }
        }
        if let Some(w) = self.settling.as_mut() {
            if t > w.start + SETTLING_WINDOW_S {
                self.finish_settling();
            } else if t >= w.start {
                w.samples.push((t, e));
            }
        }
    }

    fn on_diagnostics(&mut self, t: f64, m: DiagnosticArray) {
        for s in m.status {
            self.bridge_latency.on_status(&s);
            if self.drive_first_reply.is_none() && bridge::drive_replied(&s) {
                self.drive_first_reply = Some(t);
            }
            let prev = self.diag_levels.insert(s.name.clone(), s.level);
            if s.level >= DiagnosticStatus::WARN {
                self.diag_problems += 1;
            }
            if s.level >= DiagnosticStatus::WARN && prev != Some(s.level) {
                let level = level_name(s.level);
                self.event(
                    t,
                    "diagnostics",
                    level,
                    format!("{}: {}", s.name, s.message),
                );
            }
        }
    }

    fn on_rosout(&mut self, t: f64, m: Log) {
        self.bridge_latency.on_log(&m.msg);
        if bridge::is_controller_stop(&m.name, &m.msg) {
            self.controller_stop = Some(t);
        }
        if m.level >= Log::WARN {
            self.rosout_warnings += 1;
            let level = match m.level {
                Log::WARN => "WARN",
                Log::ERROR => "ERROR",
                _ => "FATAL",
            };
            self.event(t, "rosout", level, format!("[{}] {}", m.name, m.msg));
        }
    }

    /// Ends open sessions and windows; call once after the last message.
    pub fn finish(&mut self) {
        let t = self.last_log;
        self.end_session(t);
        self.finish_settling();
        for k in 0..2 {
            if let Some(t0) = self.paused_since[k].take() {
                if k == 0 {
                    self.paused_setpoint.push((t0, t));
                } else {
                    self.paused_status.push((t0, t));
                }
            }
        }
        for ts in &mut self.topics {
            if ts.gaps.threshold.is_none() {
                let name = ts.name.clone();
                ts.gaps.learn(&name);
            }
        }
        if let Some(i) = self.controller_fault {
            if let Some(ev) = self.events.get_mut(i) {
                ev.duration_s = Some(t - ev.t_s);
            }
        }
    }

    /// The strokes found so far.
    pub fn strokes(&self) -> &[Stroke] {
        &self.strokes
    }

    /// Data for the figures.
    pub fn plot_data(&self) -> PlotData {
        let loop_latency = self.bridge_latency.report();
        let (traces, robot) = match &self.plots {
            Some(p) => (
                p.overlay.traces().to_vec(),
                self.robot_figure(&p.robot, p.poses.poses(), p.overlay.traces()),
            ),
            None => (Vec::new(), Err("not recorded".into())),
        };
        PlotData {
            depth_per_stroke: series::depth_per_stroke(&self.strokes),
            rate_per_stroke: series::rate_per_stroke(&self.strokes),
            traces,
            recorder_lag_markers: series::LatencyMarkers {
                p50: self.recorder_lag_hist.quantile(0.5),
                p99: self.recorder_lag_hist.quantile(0.99),
            },
            loop_latency_markers: series::LatencyMarkers {
                p50: loop_latency.p50,
                p99: loop_latency.p99,
            },
            robot,
            tracking_error: self.err_env.points(),
            depth: self.depth_env.points(),
            strokes: self.strokes.clone(),
            latency: self.recorder_lag_hist.clone(),
            latency_log: self.recorder_lag_log.clone(),
            sessions: self.sessions.clone(),
        }
    }

    /// The report (after [`Analyzer::finish`]).
    pub fn report(&self) -> Report {
        Report {
            duration_s: self.last_log,
            messages: self.messages,
            topics: self
                .topics
                .iter()
                .map(|t| TopicReport {
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    count: t.count,
                    bytes: t.bytes,
                    rate_hz: match (t.first, t.last) {
                        (Some(a), Some(b)) if b > a && t.count > 1 => {
                            Some((t.count - 1) as f64 / (b - a))
                        }
                        _ => None,
                    },
                    decode_errors: t.decode_errors,
                    first_decode_error: t.first_decode_error.clone(),
                })
                .collect(),
            cpr: self.cpr_report(),
            control: self.control_report(),
        }
    }

    fn mode_at(&self, t: f64) -> Option<&str> {
        self.modes
            .iter()
            .rev()
            .find(|m| m.0 <= t)
            .or(self.modes.first())
            .map(|m| m.1.as_str())
    }

    fn cpr_report(&self) -> CprReport {
        let s = &self.strokes;
        let mut rate = Running::default();
        let mut rate_in = 0u64;
        let mut depth = Running::default();
        let mut depth_in = 0u64;
        let mut duty = Running::default();
        let mut recoil = Running::default();
        let mut full_recoil = 0u64;
        let mut period = Running::default();
        for k in s {
            depth.push(k.depth);
            if k.depth >= DEPTH_RANGE.0 - 1e-9 && k.depth <= DEPTH_RANGE.1 + 1e-9 {
                depth_in += 1;
            }
            if let Some(p) = k.period {
                let r = 60.0 / p;
                period.push(p);
                rate.push(r);
                if (RATE_RANGE.0..=RATE_RANGE.1).contains(&r) {
                    rate_in += 1;
                }
            }
            if let Some(d) = k.duty_cycle {
                duty.push(d);
            }
            if let Some(r) = k.recoil_residual {
                recoil.push(r);
                if r <= FULL_RECOIL_M {
                    full_recoil += 1;
                }
            }
        }
        let mean_period = period.mean().unwrap_or(60.0 / 110.0);
        let paused = if self.phase_setpoint.is_some() || !self.paused_setpoint.is_empty() {
            &self.paused_setpoint
        } else {
            &self.paused_status
        };
        let mut pauses = Vec::new();
        let mut cycle = 0u32;
        for (i, w) in s.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            if b.session != a.session {
                cycle = 0;
            }
            cycle += 1;
            let t_ref = a.period.unwrap_or(mean_period);
            // The stroke is seen from 10 mm below the start; for a stroke symmetric in time
            // the onset lags its true start as much as the lift leads its true end.
            let lag = |k: &Stroke, period: f64| {
                k.lift
                    .map(|l| ((period - (l - k.onset)) / 2.0).clamp(0.0, period / 2.0))
                    .unwrap_or(0.0)
            };
            let begin = a.onset - lag(&a, t_ref) + t_ref;
            let end = b.onset - lag(&b, b.period.unwrap_or(mean_period));
            let len = end - begin;
            if len < MIN_PAUSE_S {
                continue;
            }
            let was_paused = paused.iter().any(|&(p0, p1)| p0 < end && p1 > begin);
            let per_cycle = match self.mode_at(begin) {
                Some("30:2") => Some(30),
                Some("15:2") => Some(15),
                Some(_) => None,
                None => [30, 15].into_iter().find(|&n| cycle == n),
            };
            let kind = if b.session != a.session {
                "stopped"
            } else if per_cycle == Some(cycle) {
                cycle = 0;
                "ventilation"
            } else if was_paused {
                "paused"
            } else {
                "interruption"
            };
            pauses.push(Pause {
                t_s: begin,
                duration_s: len,
                after_compression: i as u64 + 1,
                kind: kind.into(),
            });
        }
        let (cpr_time, ccf, delivered) = match (s.first(), s.last()) {
            (Some(f), Some(l)) => {
                let total = l.onset - f.onset + l.period.unwrap_or(mean_period);
                let hands_off: f64 = pauses.iter().map(|p| p.duration_s).sum();
                let ccf = if total > 0.0 {
                    Some(((total - hands_off) / total).clamp(0.0, 1.0))
                } else {
                    None
                };
                (
                    Some(total),
                    ccf,
                    (total > 0.0).then(|| s.len() as f64 / total * 60.0),
                )
            }
            _ => (None, None, None),
        };
        let vent: Vec<&Pause> = pauses.iter().filter(|p| p.kind == "ventilation").collect();
        let mut vent_stats = Running::default();
        for p in &vent {
            vent_stats.push(p.duration_s);
        }
        let pct = |n: u64, d: u64| (d > 0).then(|| 100.0 * n as f64 / d as f64);
        CprReport {
            compressions: s.len() as u64,
            sessions: self.sessions.clone(),
            rate_per_min: RateReport {
                mean: rate.mean(),
                sd: rate.sd(),
                min: rate.min(),
                max: rate.max(),
                strokes_with_rate: rate.count(),
                in_guideline_percent: pct(rate_in, rate.count()),
                delivered_per_min: delivered,
            },
            depth_m: DepthReport {
                mean: depth.mean(),
                sd: depth.sd(),
                min: depth.min(),
                max: depth.max(),
                in_guideline_percent: pct(depth_in, depth.count()),
            },
            duty_cycle: duty.summary(),
            recoil: RecoilReport {
                mean_residual_m: recoil.mean(),
                max_residual_m: recoil.max(),
                full_recoil_percent: pct(full_recoil, recoil.count()),
                strokes_measured: recoil.count(),
            },
            cpr_time_s: cpr_time,
            chest_compression_fraction: ccf,
            pauses_over_10s: pauses
                .iter()
                .filter(|p| p.duration_s > MAX_PAUSE_S)
                .cloned()
                .collect(),
            ventilation_pauses: VentilationReport {
                count: vent.len() as u64,
                mean_s: vent_stats.mean(),
                max_s: vent_stats.max(),
            },
            pauses,
            last_status: self.last_status.as_ref().map(|m| StatusReport {
                mode: m.mode.clone(),
                phase: m.phase.clone(),
                compressions_done: m.compressions_done,
                rate_per_min: m.rate_per_min,
                depth_m: m.depth_m,
                set_rate_per_min: m.set_rate_per_min,
                set_depth_m: m.set_depth_m,
            }),
        }
    }

    fn control_report(&self) -> ControlReport {
        let default_names = ["screw_1", "screw_2", "screw_3"];
        let joints = (0..3)
            .filter(|&j| self.pos_err[j].count() > 0)
            .map(|j| JointReport {
                name: self
                    .joint_names
                    .get(j)
                    .cloned()
                    .unwrap_or_else(|| default_names[j].into()),
                rms_error_rad: self.pos_err[j].rms(),
                max_abs_error_rad: match (self.pos_err[j].min(), self.pos_err[j].max()) {
                    (Some(a), Some(b)) => Some(a.abs().max(b.abs())),
                    _ => None,
                },
                rms_velocity_error_rad_s: self.vel_err[j].rms(),
                saturation_time_s: self.saturated_s[j],
            })
            .collect();
        let mut gaps = Vec::new();
        let mut gaps_more = 0;
        for t in &self.topics {
            gaps.extend(t.gaps.gaps.iter().cloned());
            gaps_more += t.gaps.more;
        }
        gaps.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        let resolved: Vec<Event> = self.events.iter().map(|e| self.resolve(e)).collect();
        let events = |class: &str| -> Vec<Event> {
            resolved
                .iter()
                .filter(|e| match class {
                    "ERROR" => e.level != "WARN" && e.level != "INFO",
                    c => e.level == c,
                })
                .cloned()
                .collect()
        };
        ControlReport {
            controller_cycles: self.pos_err[0].count(),
            loop_rate_hz: self
                .loop_period
                .mean()
                .filter(|p| *p > 0.0)
                .map(|p| 1.0 / p),
            joints,
            settling: self.settling_results.clone(),
            saturation_time_s: self.saturated_any_s,
            loop_latency_s: self.bridge_latency.report(),
            recorder_lag_s: self.recorder_lag_report(),
            measurement_age_s: self.measurement_age.summary(),
            gaps,
            gaps_not_listed: gaps_more,
            faults: events("ERROR"),
            warnings: events("WARN"),
            info: events("INFO"),
            events_not_listed: self.events_dropped,
            diagnostics_problem_statuses: self.diag_problems,
            rosout_warnings: self.rosout_warnings,
        }
    }
}

impl Analyzer {
    /// The robot at the top and the bottom of the stroke of median depth, drawn from the
    /// plots' robot model (the prototype, paper Tables I–II, unless `--params`) at the
    /// measured joints.
    fn robot_figure(
        &self,
        model: &cpr_model::RobotModel,
        poses: &[StrokePose],
        traces: &[series::StrokeTrace],
    ) -> Result<RobotFigure, String> {
        let pose = series::typical_pose(poses, &self.strokes)
            .ok_or_else(|| "no stroke with joint states".to_string())?;
        let stroke = self.strokes[pose.stroke];
        let start_z = self
            .sessions
            .get(stroke.session)
            .map(|s| s.start_z_m)
            .unwrap_or(f64::NAN);
        let depth0 = traces
            .iter()
            .find(|t| t.stroke == pose.stroke)
            .map(|t| t.depth0)
            .unwrap_or(0.0);
        Ok(RobotFigure {
            pose,
            top: series::robot_drawing(model, &pose.top.1)?,
            bottom: series::robot_drawing(model, &pose.bottom.1)?,
            measured_z: (start_z - depth0, start_z - stroke.depth),
        })
    }

    /// An event as the report lists it: a start-up wait for the drive is INFO once the drive
    /// did reply (a drive that never answers stays a fault).
    fn resolve(&self, e: &Event) -> Event {
        let mut e = e.clone();
        if e.startup_wait && self.drive_first_reply.is_some() {
            e.level = "INFO".into();
            e.note = Some("start-up: before the drive's first reply".into());
        }
        e
    }

    /// `recorder_lag_s`: bag log time of /cpr/controller_state − its header stamp.
    fn recorder_lag_report(&self) -> RecorderLagReport {
        RecorderLagReport {
            source: RECORDER_LAG_SOURCE.into(),
            count: self.recorder_lag.count(),
            mean: self.recorder_lag.mean(),
            p50: self.recorder_lag_hist.quantile(0.5),
            p99: self.recorder_lag_hist.quantile(0.99),
            max: self.recorder_lag.max(),
            min: self.recorder_lag.min(),
        }
    }
}

/// What `recorder_lag_s` measures.
pub const RECORDER_LAG_SOURCE: &str = "recorder-observed lag: joint state stamp -> the controller's answer (/cpr/controller_state, published with the effort command) arriving at the recorder (bag log time - header stamp)";

fn level_name(level: u8) -> &'static str {
    match level {
        DiagnosticStatus::OK => "OK",
        DiagnosticStatus::WARN => "WARN",
        DiagnosticStatus::ERROR => "ERROR",
        _ => "STALE",
    }
}

/// The robot figure's data: the typical stroke's measured joints, the drawings FK gives for
/// them, and the platform heights measured at the same times (/cpr/platform_position).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotFigure {
    pub pose: StrokePose,
    pub top: RobotDrawing,
    pub bottom: RobotDrawing,
    /// Measured platform z at the top and at the bottom (m).
    pub measured_z: (f64, f64),
}

/// Figures' data.
#[derive(Debug, Clone)]
pub struct PlotData {
    pub depth_per_stroke: Vec<series::StrokePoint>,
    pub rate_per_stroke: Vec<series::StrokePoint>,
    pub traces: Vec<series::StrokeTrace>,
    /// p50, p99 of the recorder-observed lag (the report's `recorder_lag_s`).
    pub recorder_lag_markers: series::LatencyMarkers,
    /// p50, p99 of the bridge's loop latency (the report's `loop_latency_s`).
    pub loop_latency_markers: series::LatencyMarkers,
    /// The robot at a typical stroke's top and bottom, or why there is none.
    pub robot: Result<RobotFigure, String>,
    pub tracking_error: Vec<(f64, [(f64, f64); 3])>,
    pub depth: Vec<(f64, [(f64, f64); 1])>,
    pub strokes: Vec<Stroke>,
    /// Recorder-observed lag, linear bins (the `latency` figure).
    pub latency: Histogram,
    /// The same lag in logarithmic bins (the `latency_log` figure).
    pub latency_log: LogHistogram,
    pub sessions: Vec<SessionInfo>,
}

/// `cpr-bag report --json` (see the crate documentation for the keys).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub duration_s: f64,
    pub messages: u64,
    pub topics: Vec<TopicReport>,
    pub cpr: CprReport,
    pub control: ControlReport,
}

#[derive(Debug, Clone, Serialize)]
pub struct TopicReport {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub count: u64,
    pub bytes: u64,
    pub rate_hz: Option<f64>,
    pub decode_errors: u64,
    pub first_decode_error: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SessionInfo {
    pub t_s: f64,
    pub end_t_s: Option<f64>,
    pub start_z_m: f64,
    pub start_source: String,
    pub compressions: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CprReport {
    pub compressions: u64,
    pub sessions: Vec<SessionInfo>,
    pub rate_per_min: RateReport,
    pub depth_m: DepthReport,
    pub duty_cycle: Summary,
    pub recoil: RecoilReport,
    pub cpr_time_s: Option<f64>,
    pub chest_compression_fraction: Option<f64>,
    pub pauses: Vec<Pause>,
    pub pauses_over_10s: Vec<Pause>,
    pub ventilation_pauses: VentilationReport,
    pub last_status: Option<StatusReport>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RateReport {
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub strokes_with_rate: u64,
    pub in_guideline_percent: Option<f64>,
    pub delivered_per_min: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct DepthReport {
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub in_guideline_percent: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RecoilReport {
    pub mean_residual_m: Option<f64>,
    pub max_residual_m: Option<f64>,
    pub full_recoil_percent: Option<f64>,
    pub strokes_measured: u64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Pause {
    pub t_s: f64,
    pub duration_s: f64,
    pub after_compression: u64,
    pub kind: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct VentilationReport {
    pub count: u64,
    pub mean_s: Option<f64>,
    pub max_s: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct StatusReport {
    pub mode: String,
    pub phase: String,
    pub compressions_done: u32,
    pub rate_per_min: f64,
    pub depth_m: f64,
    pub set_rate_per_min: f64,
    pub set_depth_m: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ControlReport {
    pub controller_cycles: u64,
    pub loop_rate_hz: Option<f64>,
    pub joints: Vec<JointReport>,
    pub settling: Vec<Settling>,
    pub saturation_time_s: f64,
    /// The bridge's loop latency (see [`crate::bridge`]).
    pub loop_latency_s: LoopLatencyReport,
    pub recorder_lag_s: RecorderLagReport,
    pub measurement_age_s: Summary,
    pub gaps: Vec<Gap>,
    pub gaps_not_listed: u64,
    pub faults: Vec<Event>,
    pub warnings: Vec<Event>,
    /// Bridge errors that are the normal start or end of a run (see [`crate::bridge`]).
    pub info: Vec<Event>,
    pub events_not_listed: u64,
    pub diagnostics_problem_statuses: u64,
    pub rosout_warnings: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct JointReport {
    pub name: String,
    pub rms_error_rad: Option<f64>,
    pub max_abs_error_rad: Option<f64>,
    pub rms_velocity_error_rad_s: Option<f64>,
    pub saturation_time_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Settling {
    pub t_s: f64,
    pub window_s: f64,
    pub settling_time_s: [Option<f64>; 3],
    pub band_rad: [Option<f64>; 3],
}

#[derive(Debug, Clone, Serialize)]
pub struct RecorderLagReport {
    pub source: String,
    pub count: u64,
    pub mean: Option<f64>,
    pub p50: Option<f64>,
    pub p99: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Gap {
    pub topic: String,
    pub t_s: f64,
    pub duration_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Event {
    pub t_s: f64,
    pub source: String,
    pub level: String,
    pub message: String,
    pub duration_s: Option<f64>,
    /// Why an event is INFO (`null` otherwise).
    pub note: Option<String>,
    #[serde(skip)]
    pub startup_wait: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{generate, topics, Profile};

    fn analyse(p: &Profile) -> (Report, crate::synth::Truth) {
        let topics = topics();
        let mut a = Analyzer::new();
        let truth = generate(p, |m| {
            let (name, ty, _) = &topics[m.topic];
            a.feed(name, ty, m.log_time_ns, &m.data);
        });
        a.finish();
        (a.report(), truth)
    }

    #[test]
    fn thirty_two_with_a_long_pause_matches_the_truth() {
        let p = Profile {
            duration_s: 70.0,
            manual_pause: Some((30.0, 12.0)),
            gap: Some((35.0, 35.2)),
            ..Profile::default()
        };
        let (r, truth) = analyse(&p);
        let c = &r.cpr;

        assert_eq!(c.compressions, truth.compressions);
        assert!((c.rate_per_min.mean.unwrap() - 102.0).abs() < 0.5);
        assert_eq!(c.rate_per_min.in_guideline_percent, Some(100.0));
        assert!((c.depth_m.mean.unwrap() - 0.053).abs() < 0.0002);
        assert!(c.depth_m.sd.unwrap() < 1e-4);
        assert!((c.duty_cycle.mean.unwrap() - 0.5).abs() < 0.01);
        assert!(c.recoil.max_residual_m.unwrap().abs() < 1e-4);
        assert_eq!(
            c.pauses.len(),
            truth.pauses.len(),
            "{:?} vs {:?}",
            c.pauses,
            truth.pauses
        );
        for (got, want) in c.pauses.iter().zip(&truth.pauses) {
            assert!((got.t_s - want.0).abs() < 0.01, "{got:?} vs {want:?}");
            assert!(
                (got.duration_s - want.1).abs() < 0.01,
                "{got:?} vs {want:?}"
            );
        }
        assert_eq!(c.pauses_over_10s.len(), 1);
        assert!((c.pauses_over_10s[0].duration_s - 12.0).abs() < 0.6);
        assert_eq!(c.pauses_over_10s[0].kind, "paused");
        assert!(c.ventilation_pauses.count >= 1);
        assert!((c.ventilation_pauses.mean_s.unwrap() - 3.0).abs() < 0.01);
        assert!((c.cpr_time_s.unwrap() - truth.cpr_time_s).abs() < 0.01);
        assert!((c.chest_compression_fraction.unwrap() - truth.ccf()).abs() < 0.002);
        assert_eq!(c.sessions.len(), 1);
        assert_eq!(c.sessions[0].start_source, "task_setpoint");
        assert!((c.sessions[0].start_z_m - p.start_z).abs() < 1e-6);

        let k = &r.control;
        assert_eq!(k.joints.len(), 3);
        // Steady sinusoid of amplitude a: RMS a/√2 (the decaying offset adds little).
        let a = p.error_amplitude_rad;
        for j in &k.joints {
            assert!(
                (j.rms_error_rad.unwrap() - a / 2f64.sqrt()).abs() < 0.03 * a,
                "{j:?}"
            );
            let max = j.max_abs_error_rad.unwrap();
            assert!(max >= p.error_offset_rad - a && max <= p.error_offset_rad + a + 1e-12);
        }
        assert!((k.joints[0].saturation_time_s - p.saturated_s).abs() < 0.002);
        assert_eq!(k.joints[1].saturation_time_s, 0.0);
        assert!((k.recorder_lag_s.mean.unwrap() - p.latency_s).abs() < 1e-6);
        assert!((k.recorder_lag_s.p50.unwrap() - p.latency_s).abs() < 2.0 * LATENCY_BIN_S);
        assert!((k.loop_rate_hz.unwrap() - 1000.0).abs() < 5.0);
        // Settling: offset·e^(−t/τ) falls inside 1.2 × the sinusoid's envelope at about
        // τ·ln(offset / (0.2 a)) = 0.14 s.
        assert_eq!(k.settling.len(), 1);
        for s in k.settling[0].settling_time_s {
            let s = s.unwrap();
            assert!(s > 0.05 && s < 0.2, "{s}");
        }
        // The 200 ms gap on every loop topic (during the hold: no stroke is lost).
        let loop_gaps: Vec<_> = k
            .gaps
            .iter()
            .filter(|g| g.topic == "/cpr/joint_states")
            .collect();
        assert_eq!(loop_gaps.len(), 1, "{:?}", k.gaps);
        assert!((loop_gaps[0].duration_s - 0.201).abs() < 0.002);
        assert!((loop_gaps[0].t_s - 34.999).abs() < 0.002);
        assert!(k.faults.is_empty());
    }

    #[test]
    fn start_is_inferred_without_phase_topics() {
        let p = Profile {
            duration_s: 30.0,
            settings: cpr_cores::trajectory::CompressionSettings {
                rate_per_min: 115.0,
                depth: 0.058,
                mode: cpr_cores::trajectory::CompressionMode::Continuous,
                ventilation_pause: 0.0,
            },
            ..Profile::default()
        };
        let topics = topics();
        let mut a = Analyzer::new();
        let truth = generate(&p, |m| {
            let (name, ty, _) = &topics[m.topic];
            if !name.ends_with("status") && !name.ends_with("task_setpoint") {
                a.feed(name, ty, m.log_time_ns, &m.data);
            }
        });
        a.finish();
        let r = a.report();
        // The first stroke is seen only once it is 10 mm deep, so it still counts.
        assert_eq!(r.cpr.compressions, truth.compressions);
        assert_eq!(r.cpr.sessions[0].start_source, "inferred_recoil");
        assert!((r.cpr.rate_per_min.mean.unwrap() - 115.0).abs() < 0.5);
        assert!((r.cpr.depth_m.mean.unwrap() - 0.058).abs() < 0.0002);
        assert!(r.cpr.pauses.is_empty());
        assert!((r.cpr.chest_compression_fraction.unwrap() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn start_from_status_when_setpoints_are_not_recorded() {
        let p = Profile {
            duration_s: 30.0,
            ..Profile::default()
        };
        let topics = topics();
        let mut a = Analyzer::new();
        let truth = generate(&p, |m| {
            let (name, ty, _) = &topics[m.topic];
            if !name.ends_with("task_setpoint") {
                a.feed(name, ty, m.log_time_ns, &m.data);
            }
        });
        a.finish();
        let r = a.report();
        assert_eq!(r.cpr.sessions.len(), 1);
        assert_eq!(r.cpr.sessions[0].start_source, "status");
        assert!((r.cpr.sessions[0].start_z_m - p.start_z).abs() < 1e-6);
        assert_eq!(r.cpr.compressions, truth.compressions);
        assert!((r.cpr.depth_m.mean.unwrap() - 0.053).abs() < 0.0002);
        assert_eq!(r.cpr.ventilation_pauses.count, truth.pauses.len() as u64);
        assert!((r.cpr.chest_compression_fraction.unwrap() - truth.ccf()).abs() < 0.002);
    }

    #[test]
    fn faults_and_warnings_are_listed() {
        let mut a = Analyzer::new();
        let t0 = 1_000_000_000_000u64;
        let mut cs = ControllerState {
            position_error: vec![0.0; 3],
            saturated: vec![false; 3],
            ..Default::default()
        };
        for i in 0..100u64 {
            cs.fault = (40..60).contains(&i);
            cs.fault_reason = if cs.fault {
                "joint states stale".into()
            } else {
                String::new()
            };
            let data = cpr_msgs::cdr::to_payload(&cs).unwrap();
            a.feed(
                "/cpr/controller_state",
                "cpr_msgs/msg/ControllerState",
                t0 + i * 1_000_000,
                &data,
            );
        }
        let log = Log {
            level: Log::ERROR,
            name: "cpr_controller".into(),
            msg: "boom".into(),
            ..Default::default()
        };
        a.feed(
            "/rosout",
            "rcl_interfaces/msg/Log",
            t0 + 200_000_000,
            &cpr_msgs::cdr::to_payload(&log).unwrap(),
        );
        a.feed(
            "/cpr/controller_state",
            "cpr_msgs/msg/ControllerState",
            t0 + 300_000_000,
            &[0, 1, 0, 0, 1],
        );
        a.finish();
        let r = a.report();
        let f = &r.control.faults;
        assert_eq!(f.len(), 2, "{f:?}");
        assert_eq!(f[0].message, "joint states stale");
        assert!((f[0].t_s - 0.040).abs() < 1e-9);
        assert!((f[0].duration_s.unwrap() - 0.020).abs() < 1e-9);
        assert_eq!(f[1].source, "rosout");
        assert_eq!(r.topics[0].decode_errors, 1);
        assert!(r.topics[0]
            .first_decode_error
            .as_ref()
            .unwrap()
            .contains("t = 0.300"));
    }
}
