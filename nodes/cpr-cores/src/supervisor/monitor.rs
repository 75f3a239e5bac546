//! The supervisor's checks and its latch, as a pure state machine: the node shell feeds it
//! time-stamped inputs (seconds on any monotonic clock) and asks [`Monitor::step`] whether to
//! trip. A trip latches until [`Monitor::reset`], which is refused while any cause persists.

use crate::vocabulary::{Mode, Phase};
use std::collections::BTreeMap;

/// The topics whose freshness is watched, and what their loss means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Watched {
    JointStates,
    ControllerState,
    PlatformPosition,
    Status,
}

impl Watched {
    pub const ALL: [Watched; 4] = [
        Watched::JointStates,
        Watched::ControllerState,
        Watched::PlatformPosition,
        Watched::Status,
    ];

    /// Topic name relative to the namespace.
    pub fn topic(self) -> &'static str {
        match self {
            Watched::JointStates => "joint_states",
            Watched::ControllerState => "controller_state",
            Watched::PlatformPosition => "platform_position",
            Watched::Status => "status",
        }
    }

    /// The node that publishes it (default node names).
    pub fn node(self) -> &'static str {
        match self {
            Watched::JointStates => "cpr_dct0040_bridge",
            Watched::ControllerState => "cpr_controller",
            Watched::PlatformPosition => "cpr_ik",
            Watched::Status => "cpr_trajectory",
        }
    }

    /// What its loss means.
    pub fn meaning(self) -> &'static str {
        match self {
            Watched::JointStates => "bridge or drive link gone",
            Watched::ControllerState => "controller gone",
            Watched::PlatformPosition => "IK gone",
            Watched::Status => "trajectory gone",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Limits; every one is a node parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Freshness limit per watched topic (s), in [`Watched::ALL`] order.
    pub freshness: [f64; 4],
    /// |F| of the force estimate above this (N) ...
    pub max_force: f64,
    /// ... for this long (s) trips.
    pub force_hold: f64,
    /// Compression depth below the start position above `max_depth + depth_margin` (m) trips.
    pub max_depth: f64,
    pub depth_margin: f64,
    /// Tracking error in platform space above this (m) ...
    pub max_tracking_error: f64,
    /// ... for this long (s) trips.
    pub tracking_error_hold: f64,
    /// A node's ERROR on /diagnostics (not an e-stop consequence) for this long (s) trips;
    /// `None`: /diagnostics never trips.
    pub diagnostic_error_hold: Option<f64>,
    /// A /diagnostics ERROR not repeated for this long (s) no longer counts.
    pub diagnostic_stale: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            freshness: [0.2, 0.2, 0.2, 1.0],
            max_force: crate::robot::DEFAULT_MAX_FORCE,
            force_hold: 0.02,
            max_depth: 0.060,
            depth_margin: 0.005,
            max_tracking_error: 0.005,
            tracking_error_hold: 0.05,
            diagnostic_error_hold: Some(3.0),
            diagnostic_stale: 10.0,
        }
    }
}

/// Why the supervisor trips (or refuses a reset).
#[derive(Debug, Clone, PartialEq)]
pub enum Cause {
    Lost {
        topic: Watched,
        age: f64,
    },
    Force {
        newtons: f64,
        limit: f64,
    },
    Depth {
        depth: f64,
        limit: f64,
    },
    Tracking {
        error: f64,
        limit: f64,
    },
    Diagnostic {
        name: String,
        message: String,
        for_s: f64,
    },
}

impl Cause {
    /// One line for the log and /diagnostics.
    pub fn reason(&self) -> String {
        match self {
            Cause::Lost { topic, age } => format!(
                "no /{} for {:.0} ms ({})",
                topic.topic(),
                age * 1e3,
                topic.meaning()
            ),
            Cause::Force { newtons, limit } => {
                format!("force estimate {newtons:.0} N above the limit {limit:.0} N")
            }
            Cause::Depth { depth, limit } => format!(
                "depth {:.2} mm beyond the maximum {:.2} mm (incl. margin)",
                depth * 1e3,
                limit * 1e3
            ),
            Cause::Tracking { error, limit } => format!(
                "tracking error {:.3} mm above the limit {:.3} mm",
                error * 1e3,
                limit * 1e3
            ),
            Cause::Diagnostic {
                name,
                message,
                for_s,
            } => format!("{name}: ERROR for {for_s:.1} s: {message}"),
        }
    }

    /// The node the cause belongs to (for the aggregate), if any.
    pub fn node(&self) -> Option<String> {
        match self {
            Cause::Lost { topic, .. } => Some(topic.node().into()),
            Cause::Tracking { .. } => Some(Watched::ControllerState.node().into()),
            Cause::Diagnostic { name, .. } => Some(super::aggregate::node_of(name).into()),
            Cause::Force { .. } | Cause::Depth { .. } => None,
        }
    }
}

/// A latched trip.
#[derive(Debug, Clone, PartialEq)]
pub struct Trip {
    pub at: f64,
    pub causes: Vec<Cause>,
}

impl Trip {
    pub fn reason(&self) -> String {
        self.causes
            .iter()
            .map(Cause::reason)
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// A gap between two checks longer than this (s) means the supervisor itself stalled.
pub const SELF_STALL: f64 = 0.05;

/// Phases of the trajectory in which compressions run (depth is checked there only).
fn compressing(phase: Option<Phase>, mode: Option<Mode>) -> bool {
    phase.is_some_and(Phase::is_running) && matches!(mode, Some(Mode::Cpr(_)))
}

/// A value above its limit since some time.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Excess {
    value: f64,
    since: Option<f64>,
}

impl Excess {
    fn update(&mut self, t: f64, value: f64, limit: f64) {
        self.value = value;
        if value > limit {
            self.since.get_or_insert(t);
        } else {
            self.since = None;
        }
    }

    fn clear(&mut self) {
        self.since = None;
    }

    fn held(&self, t: f64, hold: f64) -> bool {
        self.since.is_some_and(|s| t - s >= hold)
    }
}

#[derive(Debug, Clone, PartialEq)]
struct DiagnosticError {
    since: f64,
    last: f64,
    message: String,
}

/// Inputs, limits and the latch.
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor {
    pub limits: Limits,
    own_node: String,
    non_critical: Vec<String>,
    last_seen: [Option<f64>; 4],
    force: Excess,
    force_value: Option<f64>,
    tracking: Excess,
    phase: Option<Phase>,
    mode: Option<Mode>,
    platform_z: Option<f64>,
    start_z: Option<f64>,
    depth: Option<f64>,
    diagnostic_errors: BTreeMap<String, DiagnosticError>,
    trip: Option<Trip>,
    peaks: (Option<f64>, f64),
    last_step: Option<f64>,
}

impl Monitor {
    /// `own_node`: the supervisor's node name (its own diagnostics are not inputs);
    /// `non_critical`: nodes whose diagnostics never trip (the recorder).
    pub fn new(limits: Limits, own_node: &str, non_critical: Vec<String>) -> Monitor {
        Monitor {
            limits,
            own_node: own_node.into(),
            non_critical,
            last_seen: [None; 4],
            force: Excess::default(),
            force_value: None,
            tracking: Excess::default(),
            phase: None,
            mode: None,
            platform_z: None,
            start_z: None,
            depth: None,
            diagnostic_errors: BTreeMap::new(),
            trip: None,
            peaks: (None, 0.0),
            last_step: None,
        }
    }

    /// A message arrived on a watched topic.
    pub fn seen(&mut self, topic: Watched, t: f64) {
        self.last_seen[topic.index()] = Some(t);
    }

    /// Age of the newest message of a topic (None: never seen).
    pub fn age(&self, topic: Watched, t: f64) -> Option<f64> {
        self.last_seen[topic.index()].map(|s| t - s)
    }

    /// A force estimate (N); None while it is not available (locked screws).
    pub fn force(&mut self, t: f64, force: Option<f64>) {
        self.force_value = force;
        if let Some(f) = force {
            self.peaks.0 = Some(self.peaks.0.map_or(f, |p: f64| p.max(f)));
        }
        match force {
            Some(f) => self.force.update(t, f, self.limits.max_force),
            None => self.force.clear(),
        }
    }

    /// The tracking error (m).
    pub fn tracking_error(&mut self, t: f64, error: f64) {
        self.tracking
            .update(t, error, self.limits.max_tracking_error);
        self.peaks.1 = self.peaks.1.max(error);
    }

    /// The measured platform height (m).
    pub fn platform_z(&mut self, _t: f64, z: f64) {
        self.platform_z = Some(z);
        self.depth = match self.start_z {
            Some(s) if compressing(self.phase, self.mode) => Some(s - z),
            _ => None,
        };
    }

    /// The trajectory's phase and mode (/cpr/status). Entering ACTIVE from a phase other
    /// than PAUSED locks the start position: where the platform is at that moment (at rest on
    /// the locked start position of the trajectory).
    pub fn status(&mut self, _t: f64, phase: Option<Phase>, mode: Option<Mode>) {
        let was = compressing(self.phase, self.mode);
        self.phase = phase;
        self.mode = mode;
        let now = compressing(phase, mode);
        if now && !was {
            self.start_z = self.platform_z;
        } else if !now {
            self.start_z = None;
            self.depth = None;
        }
    }

    /// The start height the depth is measured from (m), while compressions run.
    pub fn start_z(&self) -> Option<f64> {
        self.start_z
    }

    /// One status of /diagnostics.
    pub fn diagnostic(&mut self, t: f64, name: &str, level: u8, message: &str) {
        let node = super::aggregate::node_of(name);
        if node == self.own_node || self.non_critical.iter().any(|n| n == node) {
            return;
        }
        // ERROR because of the e-stop is the e-stop's consequence, not a new cause.
        let counts = level == 2 && !message.to_ascii_lowercase().contains("e-stop");
        if counts {
            let entry = self
                .diagnostic_errors
                .entry(name.to_string())
                .or_insert(DiagnosticError {
                    since: t,
                    last: t,
                    message: message.into(),
                });
            entry.last = t;
            entry.message = message.into();
        } else {
            self.diagnostic_errors.remove(name);
        }
    }

    /// Every cause present at time t.
    pub fn causes(&self, t: f64) -> Vec<Cause> {
        let l = &self.limits;
        let mut out = Vec::new();
        for topic in Watched::ALL {
            if let Some(age) = self.age(topic, t) {
                if age > l.freshness[topic.index()] {
                    out.push(Cause::Lost { topic, age });
                }
            }
        }
        if self.force.held(t, l.force_hold) {
            out.push(Cause::Force {
                newtons: self.force.value,
                limit: l.max_force,
            });
        }
        if let Some(depth) = self.depth {
            let limit = l.max_depth + l.depth_margin;
            if depth > limit {
                out.push(Cause::Depth { depth, limit });
            }
        }
        if self.tracking.held(t, l.tracking_error_hold) {
            out.push(Cause::Tracking {
                error: self.tracking.value,
                limit: l.max_tracking_error,
            });
        }
        if let Some(hold) = l.diagnostic_error_hold {
            for (name, e) in &self.diagnostic_errors {
                if t - e.since >= hold && t - e.last <= l.diagnostic_stale {
                    out.push(Cause::Diagnostic {
                        name: name.clone(),
                        message: e.message.clone(),
                        for_s: t - e.since,
                    });
                }
            }
        }
        out
    }

    /// Checks at time t; returns the trip when it happens now (once: it is latched).
    ///
    /// When the checks themselves were late by more than [`SELF_STALL`] (this process was not
    /// scheduled), lost topics are not judged on this step: what arrived meanwhile may not
    /// have been taken in yet. The next step judges them.
    pub fn step(&mut self, t: f64) -> Option<Trip> {
        let stalled = self.last_step.is_some_and(|s| t - s > SELF_STALL);
        self.last_step = Some(t);
        if self.trip.is_some() {
            return None;
        }
        let mut causes = self.causes(t);
        if stalled {
            causes.retain(|c| !matches!(c, Cause::Lost { .. }));
        }
        if causes.is_empty() {
            return None;
        }
        let trip = Trip { at: t, causes };
        self.trip = Some(trip.clone());
        Some(trip)
    }

    /// The latched trip, if any.
    pub fn trip(&self) -> Option<&Trip> {
        self.trip.as_ref()
    }

    /// Reset request: refused with the reasons while any cause persists.
    pub fn reset(&mut self, t: f64) -> Result<String, String> {
        let causes = self.causes(t);
        if !causes.is_empty() {
            let reasons: Vec<String> = causes.iter().map(Cause::reason).collect();
            return Err(format!(
                "reset refused: the cause persists: {}",
                reasons.join("; ")
            ));
        }
        Ok(match self.trip.take() {
            Some(trip) => format!("e-stop released (tripped by: {})", trip.reason()),
            None => "no trip latched; e-stop released".into(),
        })
    }

    /// Peak force (N) and tracking error (m) since the last call.
    pub fn take_peaks(&mut self) -> (Option<f64>, f64) {
        std::mem::replace(&mut self.peaks, (None, 0.0))
    }

    /// Latest values for the status report: force (N), tracking error (m), depth (m).
    pub fn readings(&self) -> (Option<f64>, f64, Option<f64>) {
        (self.force_value, self.tracking.value, self.depth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor() -> Monitor {
        Monitor::new(
            Limits {
                freshness: [0.1, 0.1, 0.1, 1.0],
                ..Limits::default()
            },
            "cpr_supervisor",
            vec!["cpr_recorder".into()],
        )
    }

    fn feed_all(m: &mut Monitor, t: f64) {
        for w in Watched::ALL {
            m.seen(w, t);
        }
    }

    #[test]
    fn a_lost_topic_trips_once_and_latches_until_a_reset_after_it_is_back() {
        let mut m = monitor();
        // Never seen: not a cause (the node may not be up yet).
        assert!(m.step(0.0).is_none());
        feed_all(&mut m, 0.0);
        for k in 1..=10 {
            let t = k as f64 * 0.01;
            m.seen(Watched::JointStates, t);
            m.seen(Watched::PlatformPosition, t);
            m.seen(Watched::Status, t);
            if k < 10 {
                assert!(m.step(t).is_none(), "at {t}");
            }
        }
        // The controller's stream stopped at 0: at 0.1 s it is not yet older than the
        // limit, a little later it is.
        let trip = m.step(0.105).expect("trip");
        assert_eq!(trip.causes.len(), 1);
        assert!(
            trip.reason().contains("controller gone"),
            "{}",
            trip.reason()
        );
        assert!(m.step(0.2).is_none(), "latched: reported once");
        assert!(m.trip().is_some());
        let refused = m.reset(0.2).unwrap_err();
        assert!(refused.contains("controller_state"), "{refused}");
        feed_all(&mut m, 0.3);
        let ok = m.reset(0.3).unwrap();
        assert!(ok.contains("controller gone"), "{ok}");
        assert!(m.trip().is_none());
    }

    #[test]
    fn a_stall_of_the_supervisor_itself_is_not_a_lost_topic() {
        let mut m = monitor();
        feed_all(&mut m, 0.0);
        assert!(m.step(0.005).is_none());
        // Not scheduled for 0.3 s: the topics look old, but the messages may be queued.
        assert!(m.step(0.305).is_none());
        feed_all(&mut m, 0.306);
        assert!(m.step(0.31).is_none());
        // Really gone: judged at the next timely check.
        assert!(m.step(0.5).is_none(), "stalled again (0.19 s gap)");
        let trip = m.step(0.505).expect("lost");
        // Joint states, controller state, platform position; /status may be 1 s old.
        assert_eq!(trip.causes.len(), 3, "{trip:?}");
    }

    #[test]
    fn force_and_tracking_error_trip_only_when_held_above_the_limit() {
        let mut m = monitor();
        m.force(0.0, Some(1200.0));
        assert!(m.step(0.01).is_none(), "20 ms hold");
        m.force(0.015, Some(900.0));
        assert!(m.step(0.05).is_none(), "dropped below: restart the hold");
        m.force(0.06, Some(1001.0));
        m.force(0.07, None); // screws locked: no estimate, no cause
        assert!(m.step(0.1).is_none());
        m.force(0.2, Some(1500.0));
        let trip = m.step(0.225).expect("force trip");
        assert!(matches!(trip.causes[0], Cause::Force { .. }), "{trip:?}");
        // Tracking error.
        let mut m = monitor();
        m.tracking_error(0.0, 0.006);
        assert!(m.step(0.04).is_none());
        m.tracking_error(0.045, 0.007);
        let trip = m.step(0.05).expect("tracking trip");
        assert!(trip.reason().contains("7.000 mm"), "{}", trip.reason());
        // Error back below the limit: the cause is gone, reset accepted.
        m.tracking_error(0.06, 0.001);
        assert!(m.reset(0.06).is_ok());
    }

    #[test]
    fn depth_is_measured_from_where_compressions_started() {
        let mut m = monitor();
        m.platform_z(0.0, -0.1245);
        m.status(0.0, Phase::parse("ADJUST"), Mode::parse("continuous"));
        m.platform_z(0.1, -0.128);
        assert_eq!(m.start_z(), None);
        m.status(0.2, Phase::parse("ACTIVE"), Mode::parse("continuous"));
        assert_eq!(m.start_z(), Some(-0.128));
        m.platform_z(0.3, -0.128 - 0.064);
        assert!(m.step(0.3).is_none(), "64 mm < 60 + 5 mm");
        // A ventilation pause keeps the start position.
        m.status(0.35, Phase::parse("PAUSED"), Mode::parse("30:2"));
        m.status(0.36, Phase::parse("ACTIVE"), Mode::parse("30:2"));
        assert_eq!(m.start_z(), Some(-0.128));
        m.platform_z(0.4, -0.128 - 0.0655);
        let trip = m.step(0.4).expect("depth trip");
        assert!(
            trip.reason()
                .contains("depth 65.50 mm beyond the maximum 65.00 mm"),
            "{}",
            trip.reason()
        );
        // STOPPED (the e-stop's consequence): no compressions, no depth cause.
        m.status(0.5, Phase::parse("STOPPED"), Mode::parse("continuous"));
        assert!(m.reset(0.5).is_ok());
        // The paper trajectory is not a compression: no depth check.
        m.status(0.6, Phase::parse("ACTIVE"), Mode::parse("paper-trajectory"));
        m.platform_z(0.7, -0.3);
        assert!(m.causes(0.7).is_empty());
    }

    #[test]
    fn diagnostics_errors_trip_when_they_persist_except_e_stop_and_non_critical_nodes() {
        let mut m = monitor();
        m.diagnostic(0.0, "cpr_dct0040_bridge: serial link", 2, "port vanished");
        m.diagnostic(0.0, "cpr_controller: control", 2, "e-stop");
        m.diagnostic(0.0, "cpr_recorder: bag", 2, "disk full");
        m.diagnostic(0.0, "cpr_supervisor: supervisor", 2, "tripped");
        assert!(m.step(2.0).is_none());
        // A transient ERROR that clears within the hold does not trip.
        m.diagnostic(1.0, "cpr_dct0040_bridge: serial link", 0, "ok");
        assert!(m.step(3.5).is_none());
        m.diagnostic(4.0, "cpr_dct0040_bridge: serial link", 2, "port vanished");
        m.diagnostic(6.0, "cpr_dct0040_bridge: serial link", 2, "port vanished");
        assert!(m.step(6.5).is_none());
        m.diagnostic(7.0, "cpr_dct0040_bridge: serial link", 2, "port vanished");
        let trip = m.step(7.0).expect("diagnostics trip");
        assert_eq!(trip.causes.len(), 1, "{trip:?}");
        assert!(trip.reason().contains("port vanished"));
        assert_eq!(trip.causes[0].node().as_deref(), Some("cpr_dct0040_bridge"));
        // Gone silent for longer than diagnostic_stale: no longer a cause.
        assert!(m.reset(8.0).is_err());
        assert!(m.reset(17.5).is_ok());
    }

    /// The first time (s) the monitor trips while the bridge reports its drive link at
    /// `level(t)` every 0.1 s (its events) and the monitor steps every 10 ms.
    fn trip_time(level: impl Fn(f64) -> u8) -> Option<f64> {
        let mut m = monitor();
        for k in 0..2000 {
            let t = k as f64 * 0.01;
            if k % 10 == 0 {
                m.diagnostic(t, "cpr_dct0040_bridge: serial link", level(t), "no reply");
            }
            if m.step(t).is_some() {
                return Some(t);
            }
        }
        None
    }

    #[test]
    fn the_bridge_start_up_grace_delays_a_trip_for_a_silent_drive_by_the_grace_only() {
        use crate::bridge::report::{waiting_for_drive, STARTUP_GRACE_S};
        let hold = Limits::default().diagnostic_error_hold.unwrap();
        let level = |waiting: bool| if waiting { 0 } else { 2 };
        // A drive that never answers: INFO (OK) within the grace, ERROR after it, and the
        // persistent ERROR trips `hold` later: grace + hold after the start, not later.
        let never = trip_time(|t| level(waiting_for_drive(t, STARTUP_GRACE_S, false, false)))
            .expect("a drive that never answers trips");
        assert!(
            (never - (STARTUP_GRACE_S + hold)).abs() < 0.02,
            "tripped at {never} s"
        );
        // One that answered and went silent at 0.5 s, within the grace: ERROR at once, the
        // trip `hold` after that.
        let silent = trip_time(|t| {
            let answered = t >= 0.2;
            let status_known = (0.2..0.5).contains(&t);
            level(waiting_for_drive(
                t,
                STARTUP_GRACE_S,
                answered,
                status_known,
            ))
        })
        .expect("a drive that went silent trips");
        assert!(
            (silent - (0.5 + hold)).abs() < 0.02,
            "tripped at {silent} s"
        );
    }
}
