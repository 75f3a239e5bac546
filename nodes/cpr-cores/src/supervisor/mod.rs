//! The safety supervisor's pure core: the force estimate and the tracking error
//! through the model ([`estimate`]), the limit checks and the latched trip ([`monitor`]),
//! and the aggregation of /diagnostics into one status per node ([`aggregate`]).
//! The `cpr-supervisor` binary is the thin node around it.

pub mod aggregate;
pub mod estimate;
pub mod monitor;

use crate::controller::JointMeasurement;
use crate::vocabulary::{Mode, Phase};
use aggregate::{Aggregator, Summary};
use cpr_model::RobotModel;
use estimate::{linearise, tracking_error, ForceEstimator, Linearisation};
use monitor::{Cause, Limits, Monitor, Trip, Watched};
use nalgebra::Vector3;

cpr_params::parameters! {
    /// The supervisor's parameters (`/cpr/cpr_supervisor`), besides the robot model's.
    pub struct SupervisorParams {
        /// no /joint_states for this long (s) trips the e-stop (bridge or drive link gone)
        joint_states_timeout: f64 = 0.2 => [range(0.005, 60.0)];
        /// no /controller_state for this long (s) trips the e-stop (controller gone)
        controller_state_timeout: f64 = 0.2 => [range(0.005, 60.0)];
        /// no /platform_position for this long (s) trips the e-stop (IK gone)
        platform_position_timeout: f64 = 0.2 => [range(0.005, 60.0)];
        /// no /status for this long (s) trips the e-stop (trajectory gone)
        status_timeout: f64 = 1.0 => [range(0.005, 60.0)];
        /// force estimate on the platform above this (N) for force_hold trips
        max_force: f64 = crate::robot::DEFAULT_MAX_FORCE => [range(1.0, 5000.0)];
        /// low-pass of the force estimate (rad/s)
        force_filter_bandwidth: f64 = 150.0 => [range(1.0, 5000.0)];
        /// how long the force must stay above max_force (s)
        force_hold: f64 = 0.02 => [range(0.0, 1.0)];
        /// maximum compression depth below the start position (m); guideline 0.060
        max_depth: f64 = 0.060 => [range(0.005, 0.1)];
        /// depth beyond max_depth + depth_margin trips (m)
        depth_margin: f64 = 0.005 => [range(0.0, 0.05)];
        /// tracking error of the platform above this (m) for tracking_error_hold trips
        max_tracking_error: f64 = 0.005 => [range(1e-7, 0.1)];
        /// how long the tracking error must stay above its limit (s)
        tracking_error_hold: f64 = 0.05 => [range(0.0, 5.0)];
        /// a node's ERROR on /diagnostics (other than the e-stop's) trips when it persists
        trip_on_diagnostics: bool = true;
        /// how long a /diagnostics ERROR must persist to trip (s)
        diagnostic_error_hold: f64 = 3.0 => [range(0.0, 600.0)];
        /// a component not reported for this long (s) is STALE; its ERROR no longer counts
        diagnostic_stale: f64 = 10.0 => [range(0.5, 600.0)];
        /// nodes whose diagnostics never trip (WARN at most in /diagnostics_agg)
        non_critical_nodes: Vec<String> = vec!["cpr_recorder".to_string(), "cpr_launch".to_string()] => [read_only];
        /// after an accepted ~/reset also clear the controller's latch and re-enable the drive
        rearm_on_reset: bool = true;
        /// the controller's latch reset (std_srvs/Trigger)
        controller_reset_service: String = "cpr_controller/reset".to_string() => [read_only];
        /// the bridge's drive enable (std_srvs/SetBool)
        bridge_enable_service: String = "cpr_dct0040_bridge/enable".to_string() => [read_only];
        /// rate of the checks (Hz)
        check_rate_hz: f64 = 200.0 => [range(10.0, 2000.0), read_only];
        /// rate of /diagnostics_agg (Hz)
        aggregate_rate_hz: f64 = 1.0 => [range(0.1, 50.0), read_only];
    }
}

impl SupervisorParams {
    /// The limits of the checks.
    pub fn limits(&self) -> Limits {
        Limits {
            freshness: [
                self.joint_states_timeout,
                self.controller_state_timeout,
                self.platform_position_timeout,
                self.status_timeout,
            ],
            max_force: self.max_force,
            force_hold: self.force_hold,
            max_depth: self.max_depth,
            depth_margin: self.depth_margin,
            max_tracking_error: self.max_tracking_error,
            tracking_error_hold: self.tracking_error_hold,
            diagnostic_error_hold: self
                .trip_on_diagnostics
                .then_some(self.diagnostic_error_hold),
            diagnostic_stale: self.diagnostic_stale,
        }
    }

    /// The freshness limit of a watched topic (s).
    pub fn timeout(&self, topic: Watched) -> f64 {
        self.limits().freshness[topic as usize]
    }
}

/// What the supervisor decides about an e-stop sample heard on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstopReaction {
    Nothing,
    /// Released by another node while the supervisor is tripped: assert it again.
    Reassert,
}

/// An accepted reset.
#[derive(Debug, Clone, PartialEq)]
pub struct ResetAccepted {
    pub message: String,
    /// Clear the controller's latch and re-enable the drive (`rearm_on_reset`).
    pub rearm: bool,
}

/// The supervisor's report: its own status and the aggregate of /diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct SupervisorReport {
    /// diagnostic level 0..3 and message of the supervisor itself.
    pub level: u8,
    pub message: String,
    pub tripped: bool,
    pub causes_now: Vec<String>,
    pub force: Option<f64>,
    pub force_peak: Option<f64>,
    pub tracking_error: f64,
    pub tracking_error_peak: f64,
    pub depth: Option<f64>,
    /// Age of each watched topic (s), in [`Watched::ALL`] order.
    pub ages: [Option<f64>; 4],
    pub aggregate: Summary,
}

/// The supervisor between inputs (see the module docs).
#[derive(Debug, Clone)]
pub struct SupervisorCore {
    model: RobotModel,
    params: SupervisorParams,
    own_node: String,
    monitor: Monitor,
    aggregator: Aggregator,
    force: ForceEstimator,
    linearisation: Option<Linearisation>,
    estop_on_bus: bool,
}

impl SupervisorCore {
    /// `own_node`: the supervisor's node name (its own diagnostics are not inputs).
    pub fn new(model: RobotModel, params: SupervisorParams, own_node: &str) -> Self {
        let limits = params.limits();
        let expected: Vec<String> = Watched::ALL.iter().map(|w| w.node().to_string()).collect();
        SupervisorCore {
            monitor: Monitor::new(limits, own_node, params.non_critical_nodes.clone()),
            aggregator: Aggregator::new(
                limits.diagnostic_stale,
                expected,
                params.non_critical_nodes.clone(),
            ),
            force: ForceEstimator::new(params.force_filter_bandwidth),
            model,
            params,
            own_node: own_node.to_string(),
            linearisation: None,
            estop_on_bus: false,
        }
    }

    pub fn params(&self) -> &SupervisorParams {
        &self.params
    }

    /// Run-time parameter changes.
    pub fn set_params(&mut self, params: SupervisorParams) {
        self.monitor.limits = params.limits();
        self.aggregator.stale_after = params.diagnostic_stale;
        self.force.set_bandwidth(params.force_filter_bandwidth);
        self.params = params;
    }

    /// A joint state at `now`: liveness of the bridge, the force estimate, the linearisation
    /// for the tracking error.
    pub fn joint_state(&mut self, now: f64, m: &JointMeasurement) {
        self.monitor.seen(Watched::JointStates, now);
        self.linearisation = linearise(&self.model, &m.angle, None);
        let f = self
            .force
            .update(&self.model, m.stamp, &m.angle, &m.rate, m.effort.as_ref());
        self.monitor.force(now, f.map(|f| f.norm()));
    }

    /// A controller state at `now` with its joint position errors θ_d − θ (rad).
    pub fn controller_state(&mut self, now: f64, position_error: Option<Vector3<f64>>) {
        self.monitor.seen(Watched::ControllerState, now);
        if let (Some(l), Some(e)) = (self.linearisation, position_error) {
            if e.iter().all(|x| x.is_finite()) {
                self.monitor.tracking_error(now, tracking_error(&l, &e));
            }
        }
    }

    /// The measured platform position (FK, from the IK node).
    pub fn platform_position(&mut self, now: f64, z: f64) {
        self.monitor.seen(Watched::PlatformPosition, now);
        if z.is_finite() {
            self.monitor.platform_z(now, z);
        }
    }

    /// The trajectory's /cpr/status.
    pub fn status(&mut self, now: f64, phase: Option<Phase>, mode: Option<Mode>) {
        self.monitor.seen(Watched::Status, now);
        self.monitor.status(now, phase, mode);
    }

    /// One status of /diagnostics.
    pub fn diagnostic(&mut self, now: f64, name: &str, level: u8, message: &str) {
        self.aggregator.update(now, name, level, message);
        self.monitor.diagnostic(now, name, level, message);
    }

    /// The e-stop as heard from all its publishers (`asserted`) after a sample of
    /// `sample_asserted`.
    pub fn estop_heard(&mut self, asserted: bool, sample_asserted: bool) -> EstopReaction {
        self.estop_on_bus = asserted;
        if !sample_asserted && self.monitor.trip().is_some() {
            EstopReaction::Reassert
        } else {
            EstopReaction::Nothing
        }
    }

    /// Checks at `now`; the trip when it happens now (publish the e-stop true).
    pub fn step(&mut self, now: f64) -> Option<Trip> {
        self.monitor.step(now)
    }

    /// The latched trip.
    pub fn trip(&self) -> Option<&Trip> {
        self.monitor.trip()
    }

    /// `~/reset`: refused with the reasons while a cause persists; accepted: publish the
    /// e-stop false (and re-arm when asked).
    pub fn reset(&mut self, now: f64) -> Result<ResetAccepted, String> {
        let message = self.monitor.reset(now)?;
        Ok(ResetAccepted {
            message,
            rearm: self.params.rearm_on_reset,
        })
    }

    /// The report at `now` (the supervisor's own status and /diagnostics_agg).
    pub fn report(&mut self, now: f64) -> SupervisorReport {
        let causes = self.monitor.causes(now);
        let (force, tracking, depth) = self.monitor.readings();
        let (force_peak, tracking_peak) = self.monitor.take_peaks();
        let (level, message) = match self.monitor.trip() {
            Some(trip) => (
                aggregate::ERROR,
                format!("e-stop tripped: {}", trip.reason()),
            ),
            None if self.estop_on_bus => (
                aggregate::ERROR,
                "e-stop asserted by another node".to_string(),
            ),
            None if !causes.is_empty() => (aggregate::WARN, "cause present".to_string()),
            None => (aggregate::OK, "supervising".to_string()),
        };
        let ages = Watched::ALL.map(|w| self.monitor.age(w, now));
        // The supervisor's own findings per node: lost topics, the causes, its own state.
        let mut extra: Vec<(String, u8, String)> = Vec::new();
        for w in Watched::ALL {
            match self.monitor.age(w, now) {
                None => extra.push((
                    w.node().into(),
                    aggregate::WARN,
                    format!("waiting for /{}", w.topic()),
                )),
                Some(age) if age > self.monitor.limits.freshness[w as usize] => extra.push((
                    w.node().into(),
                    aggregate::ERROR,
                    Cause::Lost { topic: w, age }.reason(),
                )),
                _ => {}
            }
        }
        for c in &causes {
            if let Some(n) = c.node() {
                extra.push((n, aggregate::ERROR, c.reason()));
            }
        }
        extra.push((self.own_node.clone(), level, message.clone()));
        SupervisorReport {
            level,
            message,
            tripped: self.monitor.trip().is_some(),
            causes_now: causes.iter().map(Cause::reason).collect(),
            force,
            force_peak,
            tracking_error: tracking,
            tracking_error_peak: tracking_peak,
            depth,
            ages,
            aggregate: self.aggregator.summary(now, &extra),
        }
    }
}
