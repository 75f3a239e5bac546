//! The trajectory node's core: the [`Driver`] plus what the node adds around it — the
//! lookahead of the setpoints, the loop-lost rule, the cadence of /cpr/status and
//! /diagnostics, the counting of rejected teleop input and the run-time parameters.
//!
//! [`TrajectoryCore::step`] is one cycle at node time `now`: the setpoint is for
//! `now + lookahead` (the time it is stamped with), the status is due on change and at 10 Hz,
//! the diagnostic on a change of phase or stop reason and at 1 Hz.
//!
//! The loop-lost rule: while compressing (ACTIVE, PAUSED), no fault-free
//! /cpr/controller_state for `loop_timeout` s (the controller or the drive has zeroed the
//! torque) stops the session and its setpoints, latched until `reset`: after an outage the
//! robot never resumes compressing on its own ([`Driver::loop_lost`]).

use super::compression::{
    CompressionSettings, DEPTH_RANGE_M, RATE_RANGE_PER_MIN, VENTILATION_PAUSE_RANGE_S,
};
use super::driver::{ChestProbeConfig, Config, Driver, EventLevel, Status};
use super::phase::Request;
use super::probe::ProbeLimits;
use super::profile::MotionSample;
use crate::vocabulary::{Mode, Phase, MODE_NAMES};
use cpr_model::feasibility::check_position;
use cpr_model::RobotModel;
use cpr_params::{ParamValue, Parameters};
use nalgebra::Vector3;

cpr_params::parameters! {
    /// The trajectory node's parameters (`/cpr/cpr_trajectory`), besides the robot model's.
    pub struct TrajectoryParams {
        /// continuous | 30:2 | 15:2 | paper-trajectory | idle; changeable at run time (next stroke)
        mode: String = "continuous".to_string();
        /// compression rate (1/min); effective at the next stroke
        rate_per_min: f64 = 102.0 => [range(RATE_RANGE_PER_MIN.0, RATE_RANGE_PER_MIN.1)];
        /// compression depth below the start position (m); effective at the next stroke
        depth: f64 = 0.053 => [range(DEPTH_RANGE_M.0, DEPTH_RANGE_M.1)];
        /// ventilation pause of 30:2 / 15:2 (s)
        ventilation_pause: f64 = 3.0 => [range(VENTILATION_PAUSE_RANGE_S.0, VENTILATION_PAUSE_RANGE_S.1)];
        /// ADJUST on its own: descend to contact, lock, start (paper-trajectory: start at once)
        auto_start: bool = false => [read_only];
        /// descent speed of the automatic ADJUST (m/s)
        approach_speed: f64 = 0.01 => [range(0.001, 0.05)];
        /// contact when controller_state.external_force.z exceeds this for 20 ms (N)
        contact_force: f64 = 10.0 => [range(0.5, 200.0)];
        /// the chest probe before the first stroke presses this far below the start position (m; below the 20 mm at which analyses count a stroke); 0: no probe, the set depth is not checked against the chest
        chest_probe_depth: f64 = 0.018 => [range(0.0, 0.019)];
        /// speed of the chest probe's press down, constant (m/s); the return takes depth / speed
        chest_probe_speed: f64 = 0.03 => [range(0.005, 0.1)];
        /// the largest contact force a stroke may need (N): keep it the supervisor's max_force
        max_force: f64 = crate::robot::DEFAULT_MAX_FORCE => [range(1.0, 5000.0)];
        /// the largest screw torque a stroke may need (N·m): keep it the controller's torque_limit
        torque_limit: f64 = crate::robot::PROTOTYPE_TORQUE_LIMIT => [range(1e-4, 100.0)];
        /// a stroke needs this many times the peak force the probe predicts for it (what the fit leaves out: inertia, a chest stiffer deeper than the press)
        probe_force_margin: f64 = 1.1 => [range(1.0, 3.0)];
        /// no fault-free controller_state for this long (s) while compressing → STOPPED, holding, until reset
        loop_timeout: f64 = 0.5 => [range(0.01, 10.0), read_only];
        /// [x, y, z] (m) STOPPED retracts to; empty: the home position
        park_position: Vec<f64> = Vec::new() => [read_only];
        /// strokes below this conditioning index (eq 15) are refused
        min_conditioning_index: f64 = 0.05 => [range(0.0, 1.0)];
        /// setpoint rate (Hz)
        rate_hz: f64 = 1000.0 => [range(1.0, 5000.0), read_only];
        /// setpoints are stamped and evaluated for now + lookahead (s)
        lookahead: f64 = 0.002 => [range(0.0, 0.1), read_only];
    }
}

/// The status is published at least this often (s).
pub const STATUS_PERIOD: f64 = 0.1;
/// The diagnostic is published at least this often (s).
pub const DIAGNOSTIC_PERIOD: f64 = 1.0;
/// Rejected teleop input is reported (logged) at most this often (s).
pub const REJECTION_REPORT_PERIOD: f64 = 1.0;

/// One setpoint: the motion for the time `stamp` (node time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub stamp: f64,
    pub sample: MotionSample,
    pub seq: u32,
    pub phase: Phase,
}

/// The trajectory's own diagnostic.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryDiagnostic {
    /// 0 OK, 1 WARN, 2 ERROR.
    pub level: u8,
    pub message: String,
    pub status: Status,
    pub teleop_rejected: u64,
}

/// What one step produces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajectoryStep {
    pub setpoint: Option<Setpoint>,
    /// /cpr/status to publish now.
    pub status: Option<Status>,
    /// /diagnostics to publish now.
    pub diagnostic: Option<TrajectoryDiagnostic>,
    /// Log lines since the last step.
    pub events: Vec<(EventLevel, String)>,
}

/// The trajectory node between steps.
pub struct TrajectoryCore {
    driver: Driver,
    params: TrajectoryParams,
    /// The last fault-free controller_state (the control loop is closed), node time.
    loop_ok_at: Option<f64>,
    last_status: Option<(Status, f64)>,
    last_diagnostic: f64,
    teleop_rejections: u64,
    teleop_reported_at: Option<f64>,
    events: Vec<(EventLevel, String)>,
    seq: u32,
}

fn settings_of(params: &TrajectoryParams, mode: Mode) -> CompressionSettings {
    let mut s = CompressionSettings {
        rate_per_min: params.rate_per_min,
        depth: params.depth,
        ventilation_pause: params.ventilation_pause,
        ..CompressionSettings::default()
    };
    if let Mode::Cpr(m) = mode {
        s.mode = m;
    }
    s
}

fn chest_probe_of(params: &TrajectoryParams) -> Option<ChestProbeConfig> {
    (params.chest_probe_depth > 0.0).then_some(ChestProbeConfig {
        depth: params.chest_probe_depth,
        speed: params.chest_probe_speed,
        limits: ProbeLimits {
            max_force: params.max_force,
            torque_limit: params.torque_limit,
            force_margin: params.probe_force_margin,
        },
    })
}

impl TrajectoryCore {
    /// Checks the parameters (mode, park position, guideline ranges); Err names the bad one.
    pub fn new(model: RobotModel, params: TrajectoryParams) -> Result<Self, String> {
        let mode = Mode::parse(&params.mode).ok_or_else(|| {
            format!(
                "parameter 'mode' = '{}': expected one of {}",
                params.mode,
                MODE_NAMES.join(", ")
            )
        })?;
        let park_position = match params.park_position.as_slice() {
            [] => None,
            [x, y, z] => {
                let p = Vector3::new(*x, *y, *z);
                check_position(&model, &p, params.min_conditioning_index).map_err(|e| {
                    format!(
                        "parameter 'park_position' = {:?}: not reachable: {e}",
                        params.park_position
                    )
                })?;
                Some(p)
            }
            other => {
                return Err(format!(
                    "parameter 'park_position' = {other:?}: needs 3 values [x, y, z] (m) or none"
                ))
            }
        };
        let config = Config {
            auto_start: params.auto_start,
            approach_speed: params.approach_speed,
            contact_force: params.contact_force,
            park_position,
            min_conditioning_index: params.min_conditioning_index,
            chest_probe: chest_probe_of(&params),
            ..Config::default()
        };
        let settings = settings_of(&params, mode);
        settings.validate()?;
        Ok(TrajectoryCore {
            driver: Driver::new(model, config, mode, settings),
            params,
            loop_ok_at: None,
            last_status: None,
            last_diagnostic: f64::NEG_INFINITY,
            teleop_rejections: 0,
            teleop_reported_at: None,
            events: Vec::new(),
            seq: 0,
        })
    }

    pub fn params(&self) -> &TrajectoryParams {
        &self.params
    }

    pub fn driver(&self) -> &Driver {
        &self.driver
    }

    /// The time the driver works at: now + lookahead.
    fn t(&self, now: f64) -> f64 {
        now + self.params.lookahead
    }

    /// A measured platform position (FK of the measured joints) with its stamp (node time).
    pub fn platform_position(&mut self, stamp: f64, p: Vector3<f64>) {
        self.driver.platform_position(stamp, p);
    }

    /// A controller state: its contact-force estimate (N, +z) and whether it reports a fault.
    pub fn controller_state(&mut self, now: f64, force_z: f64, fault: bool) {
        self.driver.force(self.t(now), force_z);
        if !fault {
            self.loop_ok_at = Some(now);
        }
    }

    /// The e-stop as all its publishers say it now.
    pub fn estop(&mut self, now: f64, asserted: bool) {
        self.driver.estop(self.t(now), asserted);
    }

    /// A service request (Trigger services): Ok(message) or Err(refusal).
    pub fn request(&mut self, now: f64, request: Request) -> Result<String, String> {
        self.driver.request(self.t(now), request)
    }

    /// `set_mode`.
    pub fn set_mode(&mut self, now: f64, name: &str) -> Result<String, String> {
        self.driver.set_mode(self.t(now), name)
    }

    /// The settings of one run (the `Compress` action's goal): a CPR mode, and a rate and
    /// depth where given, from the next stroke, as `set_mode` and the parameters would set
    /// them (the chest probe's verdict still bounds the depth). The node's parameters keep
    /// their values. Err: nothing changed, and why.
    pub fn run_settings(
        &mut self,
        now: f64,
        mode: Option<&str>,
        rate_per_min: Option<f64>,
        depth: Option<f64>,
    ) -> Result<(), String> {
        let t = self.t(now);
        let before_mode = self.driver.mode().name();
        let settings = self.driver.settings();
        let wanted = CompressionSettings {
            rate_per_min: rate_per_min.unwrap_or(settings.rate_per_min),
            depth: depth.unwrap_or(settings.depth),
            ..settings
        };
        wanted.validate()?;
        if let Some(name) = mode {
            match Mode::parse(name) {
                Some(Mode::Cpr(_)) => {}
                _ => {
                    return Err(format!(
                        "mode '{name}': the Compress action runs continuous, 30:2 or 15:2"
                    ))
                }
            }
            self.driver.set_mode(t, name)?;
        }
        if wanted != settings {
            if let Err(e) = self.driver.set_settings(wanted) {
                let _ = self.driver.set_mode(t, before_mode);
                return Err(e);
            }
        }
        Ok(())
    }

    /// Puts back a mode and settings [`TrajectoryCore::run_settings`] replaced (a goal that
    /// was then refused).
    pub fn restore_settings(&mut self, now: f64, mode: Mode, settings: CompressionSettings) {
        let t = self.t(now);
        let _ = self.driver.set_mode(t, mode.name());
        let _ = self.driver.set_settings(settings);
    }

    fn rejected(&mut self, now: f64, why: &str) {
        self.teleop_rejections += 1;
        // At most one line a second: a flood of bad input must not starve the loop.
        if self
            .teleop_reported_at
            .is_none_or(|at| now - at >= REJECTION_REPORT_PERIOD)
        {
            self.teleop_reported_at = Some(now);
            self.events.push((
                EventLevel::Warn,
                format!(
                    "{why} ({} teleop inputs rejected so far)",
                    self.teleop_rejections
                ),
            ));
        }
    }

    /// /cpr/teleop/target; Ok(clamped into the usable cylinder).
    pub fn teleop_target(&mut self, now: f64, target: Vector3<f64>) -> Result<bool, String> {
        let result = self.driver.teleop_target(self.t(now), target);
        match &result {
            Ok(true) => self.events.push((
                EventLevel::Info,
                "teleop target clamped into the usable cylinder".into(),
            )),
            Ok(false) => {}
            Err(e) => self.rejected(now, &e.clone()),
        }
        result
    }

    /// /cpr/teleop/cmd_vel (linear velocity, m/s).
    pub fn teleop_velocity(&mut self, now: f64, velocity: Vector3<f64>) -> Result<(), String> {
        let result = self.driver.teleop_velocity(self.t(now), velocity);
        if let Err(e) = &result {
            self.rejected(now, &e.clone());
        }
        result
    }

    /// A run-time parameter change (already range-checked by the parameter store): Ok(what
    /// it did) or Err(why the generator keeps its previous value).
    pub fn parameter(
        &mut self,
        now: f64,
        name: &str,
        value: &ParamValue,
    ) -> Result<String, String> {
        let before = self.params.clone();
        if !self.params.apply(name, value)? {
            return Err(format!("unknown parameter '{name}'"));
        }
        let t = self.t(now);
        let p = self.params.clone();
        let result = match name {
            "mode" => self.driver.set_mode(t, &p.mode),
            "rate_per_min" | "depth" | "ventilation_pause" => {
                // Only a change of `depth` changes the depth: the one compressed at may be
                // the chest probe's reduced one.
                let depth = if name == "depth" {
                    p.depth
                } else {
                    self.driver.settings().depth
                };
                self.driver.set_settings(CompressionSettings {
                    rate_per_min: p.rate_per_min,
                    depth,
                    ventilation_pause: p.ventilation_pause,
                    ..self.driver.settings()
                })
            }
            "approach_speed" | "contact_force" => {
                self.driver.set_approach(p.approach_speed, p.contact_force);
                Ok("set".into())
            }
            "chest_probe_depth" | "chest_probe_speed" | "max_force" | "torque_limit"
            | "probe_force_margin" => {
                self.driver.set_chest_probe(chest_probe_of(&p));
                Ok("set (the chest probe of the next start)".into())
            }
            "min_conditioning_index" => {
                self.driver
                    .set_min_conditioning_index(p.min_conditioning_index);
                Ok("set".into())
            }
            _ => Ok("set (applies at the next start)".into()),
        };
        if result.is_err() {
            self.params = before;
        }
        result
    }

    /// One cycle at node time `now`.
    pub fn step(&mut self, now: f64) -> TrajectoryStep {
        let t = self.t(now);
        if self.driver.phase().is_running() {
            let reason = match self.loop_ok_at {
                None => Some("control loop lost (no fault-free controller_state yet)".to_string()),
                Some(at) if now - at > self.params.loop_timeout => Some(format!(
                    "control loop lost (no fault-free controller_state for {:.0} ms)",
                    (now - at) * 1e3
                )),
                Some(_) => None,
            };
            if let Some(reason) = reason {
                self.driver.loop_lost(t, &reason);
            }
        }
        let setpoint = self.driver.tick(t).map(|sample| {
            let seq = self.seq;
            self.seq = self.seq.wrapping_add(1);
            Setpoint {
                stamp: t,
                sample,
                seq,
                phase: self.driver.reported_phase(),
            }
        });
        let mut events = std::mem::take(&mut self.events);
        events.extend(self.driver.take_events());
        let status = self.driver.status();
        let due = match &self.last_status {
            None => true,
            Some((previous, at)) => status.differs(previous) || now - at >= STATUS_PERIOD,
        };
        let mut step = TrajectoryStep {
            setpoint,
            events,
            ..TrajectoryStep::default()
        };
        if due {
            let changed = match &self.last_status {
                None => true,
                Some((p, _)) => p.phase != status.phase || p.stop_reason != status.stop_reason,
            };
            if changed || now - self.last_diagnostic >= DIAGNOSTIC_PERIOD {
                self.last_diagnostic = now;
                step.diagnostic = Some(self.diagnostic(&status));
            }
            step.status = Some(status.clone());
            self.last_status = Some((status, now));
        }
        step
    }

    fn diagnostic(&self, s: &Status) -> TrajectoryDiagnostic {
        let (level, message) = match (&s.stop_reason, s.estop) {
            (_, true) => (2, "e-stop latched".to_string()),
            (Some(reason), false) if s.phase == Phase::Stopped.name() => {
                (1, format!("stopped: {reason}"))
            }
            _ => (0, s.phase.to_string()),
        };
        TrajectoryDiagnostic {
            level,
            message,
            status: s.clone(),
            teleop_rejected: self.teleop_rejections,
        }
    }
}
