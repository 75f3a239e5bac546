//! The controller's core: computed torque with PD feedback (eq 28–31) at the rate joint
//! states arrive, torque saturation, the load observer, and the safety rules that concern it:
//!
//! - a joint state older than `joint_state_timeout_cycles` cycles (judged by its stamp, the
//!   time the drive sampled it) → zero torque and a fault; no joint state at all for that long
//!   ([`ControllerCore::watchdog`]) → the same;
//! - no fresh setpoint for `setpoint_timeout` s → hold the measured position;
//! - e-stop → zero torque in the same cycle, latched until [`ControllerCore::reset`] with the
//!   e-stop released;
//! - joint setpoints beyond the prismatic limit are rejected, whoever sends them;
//! - a screw at exactly zero torque is locked: the observer restarts ([`crate::observer`]).
//!
//! The load is fed forward in two parts ([`crate::load_model`]): the chest force the
//! identified chest model predicts at the setpoint, and the observer's estimate of what that
//! model does not explain. The chest model is forgotten with an e-stop and `~/reset`.
//!
//! Each setpoint carries the time it is for; it is evaluated at the measurement's own stamp
//! ([`setpoints::SetpointBuffer`]), so transport delay does not become tracking lag. Times
//! are seconds on the node's clock. Nothing on this path allocates.

pub mod setpoints;

use crate::load_model::ChestForceModel;
use crate::observer::LoadObserver;
use cpr_model::control::{computed_torque_at, ControlOutput, PdGains, ScrewSetpoint, ScrewState};
use cpr_model::dynamics::{dynamics_at, dynamics_at_screw_state, external_force, load_torque};
use cpr_model::kinematics::forward_kinematics_from_screw_angles;
use cpr_model::RobotModel;
use nalgebra::Vector3;
use setpoints::{SetpointBuffer, TimedSetpoint};
use std::fmt;

cpr_params::parameters! {
    /// The controller's parameters (`/cpr/cpr_controller`), besides the robot model's.
    pub struct ControllerParams {
        /// K_P of eq 31 (1/s²), the paper's 625
        kp: f64 = 625.0 => [range(0.0, 1e7)];
        /// K_D of eq 31 (1/s), the paper's 50
        kd: f64 = 50.0 => [range(0.0, 1e5)];
        /// per-axis torque saturation (N·m)
        torque_limit: f64 = crate::robot::PROTOTYPE_TORQUE_LIMIT => [range(1e-4, 100.0)];
        /// nominal control rate (Hz): the joint-state rate
        rate_hz: f64 = 1000.0 => [range(10.0, 20000.0), read_only];
        /// a joint state older than this many cycles (by its stamp) → zero torque and a fault
        joint_state_timeout_cycles: f64 = 3.0 => [range(1.0, 1000.0)];
        /// no setpoint for this long (s) → hold the current position
        setpoint_timeout: f64 = 0.05 => [range(0.001, 10.0)];
        /// add the load observer's estimate to the feed-forward
        load_compensation: bool = true;
        /// load observer bandwidth (rad/s)
        observer_bandwidth: f64 = 150.0 => [range(1.0, 5000.0)];
        /// feed forward the chest force identified on line, predicted at the setpoint (with load_compensation)
        load_feedforward: bool = true;
        /// how far ahead of the measurement the chest force is predicted, in cycles (the loop's transport delay)
        load_feedforward_lead_cycles: f64 = 1.0 => [range(0.0, 10.0)];
        /// forgetting factor per joint state of the chest model's recursive least squares
        chest_model_forgetting: f64 = 0.999 => [range(0.9, 1.0)];
    }
}

impl ControllerParams {
    /// The measurement age beyond which joint states are stale (s).
    pub fn joint_state_timeout(&self) -> f64 {
        self.joint_state_timeout_cycles / self.rate_hz
    }
}

/// One joint state: screw angles θ (rad), rates (rad/s), measured torques (N·m, when the
/// drive reports them), stamped with the time the drive sampled it (s, node clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMeasurement {
    pub stamp: f64,
    pub angle: Vector3<f64>,
    pub rate: Vector3<f64>,
    pub effort: Option<Vector3<f64>>,
}

/// One joint setpoint: θ_d, θ̇_d, θ̈_d for the time `stamp` (s, node clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTarget {
    pub stamp: f64,
    pub angle: Vector3<f64>,
    pub rate: Vector3<f64>,
    pub acceleration: Vector3<f64>,
}

/// Why the controller commands zero torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    EStop,
    /// The newest joint state is older than the limit (s).
    StaleJointStates {
        age: f64,
    },
    /// Non-finite values, or a state the model cannot evaluate.
    BadMeasurement(BadMeasurement),
}

/// What was wrong with a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BadMeasurement {
    NotFinite,
    /// FK, the Jacobian or the dynamics failed at the measured state (unreachable, singular).
    OutsideTheModel,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::EStop => f.write_str("e-stop"),
            Fault::StaleJointStates { age } => {
                write!(f, "joint states stale ({:.1} ms)", age * 1e3)
            }
            Fault::BadMeasurement(BadMeasurement::NotFinite) => {
                f.write_str("bad measurement: not finite")
            }
            Fault::BadMeasurement(BadMeasurement::OutsideTheModel) => {
                f.write_str("bad measurement: outside the model (unreachable or singular)")
            }
        }
    }
}

/// A joint setpoint the controller refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetpointRejection {
    NotFinite,
    /// A nut beyond the prismatic limit ±S.
    BeyondPrismaticLimit,
}

impl fmt::Display for SetpointRejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SetpointRejection::NotFinite => "rejected a joint setpoint: not finite",
            SetpointRejection::BeyondPrismaticLimit => {
                "rejected a joint setpoint: beyond the prismatic limit"
            }
        })
    }
}

/// The controller's rule for a joint setpoint, on its own (the composed form's DDS side
/// applies it before the setpoint slot, so that refused setpoints never displace valid
/// ones): every value and the stamp finite, every nut within the prismatic limit |d| ≤ S.
pub fn check_joint_setpoint(
    model: &RobotModel,
    target: &JointTarget,
) -> Result<(), SetpointRejection> {
    let finite = [target.angle, target.rate, target.acceleration]
        .iter()
        .all(|v| v.iter().all(|c| c.is_finite()))
        && target.stamp.is_finite();
    if !finite {
        return Err(SetpointRejection::NotFinite);
    }
    let stroke = model.geometry().half_stroke;
    let within = model
        .nut_displacements(&target.angle)
        .iter()
        .all(|d| d.abs() <= stroke + 1e-9);
    if within {
        Ok(())
    } else {
        Err(SetpointRejection::BeyondPrismaticLimit)
    }
}

/// What one cycle commands and reports (the fields of /cpr/effort_command and
/// /cpr/controller_state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlCycle {
    /// The torques to command (N·m); zero under a fault.
    pub torque: Vector3<f64>,
    pub output: ControlOutput,
    pub fault: Option<Fault>,
    /// True when this cycle starts a fault (none in the cycle before).
    pub fault_onset: bool,
    /// Age of the measurement when it was used (s).
    pub measurement_age: f64,
    /// The load observer's estimate τ_d (N·m), zero while unavailable.
    pub load: Vector3<f64>,
    /// The force on the platform that τ_d means (N, +z up).
    pub external_force: Vector3<f64>,
    /// The chest force fed forward at the setpoint (N, +z up), zero while not identified.
    pub feedforward_force: f64,
    /// The measurement's stamp.
    pub stamp: f64,
}

/// Counters for /diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ControllerCounters {
    pub cycles: u64,
    pub faults: u64,
    pub saturated_cycles: u64,
    pub holds: u64,
    pub rejected_setpoints: u64,
}

/// The controller between cycles.
#[derive(Debug, Clone)]
pub struct ControllerCore {
    model: RobotModel,
    params: ControllerParams,
    gains: PdGains,
    torque_limit: Vector3<f64>,
    setpoints: SetpointBuffer,
    last_setpoint_arrival: Option<f64>,
    hold: Option<ScrewSetpoint>,
    observer: LoadObserver,
    chest: ChestForceModel,
    estop_active: bool,
    estop_latched: bool,
    newest_stamp: Option<f64>,
    last_fault: Option<Fault>,
    last_force: Vector3<f64>,
    counters: ControllerCounters,
}

impl ControllerCore {
    pub fn new(model: RobotModel, params: ControllerParams) -> Self {
        let mut core = ControllerCore {
            model,
            params: params.clone(),
            gains: PdGains::paper(),
            torque_limit: Vector3::zeros(),
            setpoints: SetpointBuffer::default(),
            last_setpoint_arrival: None,
            hold: None,
            observer: LoadObserver::new(params.observer_bandwidth),
            chest: ChestForceModel::new(params.chest_model_forgetting),
            estop_active: false,
            estop_latched: false,
            newest_stamp: None,
            last_fault: None,
            last_force: Vector3::zeros(),
            counters: ControllerCounters::default(),
        };
        core.set_params(params);
        core
    }

    /// New parameter values (run-time changes): effective from the next cycle.
    pub fn set_params(&mut self, params: ControllerParams) {
        self.gains = PdGains {
            kp: Vector3::repeat(params.kp),
            kd: Vector3::repeat(params.kd),
        };
        self.torque_limit = Vector3::repeat(params.torque_limit);
        self.observer.bandwidth = params.observer_bandwidth;
        self.chest.set_forgetting(params.chest_model_forgetting);
        self.params = params;
    }

    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    pub fn counters(&self) -> ControllerCounters {
        self.counters
    }

    /// Joint setpoints refused by [`check_joint_setpoint`] before they reached this core
    /// (the composed form's DDS side), counted with the core's own `rejected_setpoints`.
    pub fn add_rejected_setpoints(&mut self, refused: u64) {
        self.counters.rejected_setpoints += refused;
    }

    pub fn estop_latched(&self) -> bool {
        self.estop_latched
    }

    /// The fault of the last cycle, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.last_fault
    }

    /// The contact-force estimate of the last cycle (N).
    pub fn external_force(&self) -> Vector3<f64> {
        self.last_force
    }

    /// The identified chest.
    pub fn chest_model(&self) -> &ChestForceModel {
        &self.chest
    }

    /// Whether a measurement has been seen.
    pub fn has_measurements(&self) -> bool {
        self.newest_stamp.is_some()
    }

    /// A joint setpoint arrived at `now`. Setpoints beyond the prismatic limit |d| ≤ S or
    /// not finite are refused and counted.
    pub fn joint_setpoint(
        &mut self,
        now: f64,
        target: &JointTarget,
    ) -> Result<(), SetpointRejection> {
        if let Err(why) = check_joint_setpoint(&self.model, target) {
            self.counters.rejected_setpoints += 1;
            return Err(why);
        }
        self.setpoints.push(TimedSetpoint {
            time: target.stamp,
            setpoint: ScrewSetpoint {
                angle: target.angle,
                rate: target.rate,
                acceleration: target.acceleration,
            },
        });
        self.last_setpoint_arrival = Some(now);
        Ok(())
    }

    /// The e-stop as all its publishers say it now; true latches. Returns true when this call
    /// latched it (the shell then commands zero torque at once).
    pub fn estop(&mut self, asserted: bool) -> bool {
        self.estop_active = asserted;
        if asserted && !self.estop_latched {
            self.estop_latched = true;
            self.observer.reset();
            self.chest.reset();
            return true;
        }
        false
    }

    /// `~/reset`: clears the e-stop latch once the e-stop is released; the setpoints of before
    /// are dropped (the next cycle holds the measured position until new ones arrive).
    pub fn reset(&mut self) -> Result<&'static str, &'static str> {
        if self.estop_active {
            return Err("e-stop is still active");
        }
        self.estop_latched = false;
        self.setpoints.clear();
        self.hold = None;
        self.chest.reset();
        Ok("e-stop latch cleared")
    }

    /// The cycle of an e-stop acted on at `stamp` outside a measurement (the composed form
    /// zeroes the torque the moment the e-stop arrives): zero torque, fault EStop at its onset.
    pub fn estop_cycle(&self, stamp: f64) -> ControlCycle {
        ControlCycle {
            fault: Some(Fault::EStop),
            fault_onset: true,
            ..self.zero_cycle(stamp, 0.0, ControlOutput::zero())
        }
    }

    fn zero_cycle(&self, stamp: f64, age: f64, output: ControlOutput) -> ControlCycle {
        ControlCycle {
            torque: Vector3::zeros(),
            output: ControlOutput {
                torque: Vector3::zeros(),
                feedforward: Vector3::zeros(),
                feedback: Vector3::zeros(),
                saturated: [false; 3],
                ..output
            },
            fault: None,
            fault_onset: false,
            measurement_age: age,
            load: Vector3::zeros(),
            external_force: Vector3::zeros(),
            feedforward_force: 0.0,
            stamp,
        }
    }

    fn finish(&mut self, mut cycle: ControlCycle, fault: Option<Fault>) -> ControlCycle {
        let onset = match (fault, self.last_fault) {
            (Some(now), Some(before)) => {
                std::mem::discriminant(&now) != std::mem::discriminant(&before)
            }
            (Some(_), None) => true,
            _ => false,
        };
        if onset {
            self.counters.faults += 1;
        }
        if fault.is_some() {
            self.observer.reset();
        }
        self.last_fault = fault;
        cycle.fault = fault;
        cycle.fault_onset = onset;
        self.last_force = cycle.external_force;
        cycle
    }

    /// One cycle for one joint state received at `now`.
    pub fn measurement(&mut self, now: f64, m: &JointMeasurement) -> ControlCycle {
        self.counters.cycles += 1;
        self.newest_stamp = Some(self.newest_stamp.map_or(m.stamp, |s| s.max(m.stamp)));
        let age = now - m.stamp;
        let empty = ControlOutput::zero();
        let finite = [m.angle, m.rate, m.effort.unwrap_or_default()]
            .iter()
            .all(|v| v.iter().all(|c| c.is_finite()))
            && m.stamp.is_finite();
        if !finite {
            let cycle = self.zero_cycle(m.stamp, age, empty);
            return self.finish(
                cycle,
                Some(Fault::BadMeasurement(BadMeasurement::NotFinite)),
            );
        }
        let screw = ScrewState {
            angle: m.angle,
            rate: m.rate,
        };
        // Fresh setpoints are evaluated at the measurement time; otherwise hold the position.
        let fresh = self
            .last_setpoint_arrival
            .is_some_and(|t| now - t <= self.params.setpoint_timeout);
        let setpoint = match (fresh, self.setpoints.evaluate_at(m.stamp)) {
            (true, Some(s)) => {
                self.hold = None;
                s
            }
            _ => {
                if self.hold.is_none() {
                    self.counters.holds += 1;
                }
                *self.hold.get_or_insert(ScrewSetpoint {
                    angle: screw.angle,
                    rate: Vector3::zeros(),
                    acceleration: Vector3::zeros(),
                })
            }
        };
        let errors = ControlOutput {
            position_error: setpoint.angle - screw.angle,
            velocity_error: setpoint.rate - screw.rate,
            ..empty
        };
        if self.estop_latched {
            let cycle = self.zero_cycle(m.stamp, age, errors);
            return self.finish(cycle, Some(Fault::EStop));
        }
        let timeout = self.params.joint_state_timeout();
        if age > timeout {
            let cycle = self.zero_cycle(m.stamp, age, errors);
            return self.finish(cycle, Some(Fault::StaleJointStates { age }));
        }
        let Ok(dynamics) = dynamics_at_screw_state(&self.model, &screw.angle, &screw.rate) else {
            let cycle = self.zero_cycle(m.stamp, age, errors);
            return self.finish(
                cycle,
                Some(Fault::BadMeasurement(BadMeasurement::OutsideTheModel)),
            );
        };
        let limit = self.torque_limit;
        let clamp = |t: Vector3<f64>| Vector3::from_fn(|i, _| t[i].clamp(-limit[i], limit[i]));
        let feedforward = self.params.load_compensation && self.params.load_feedforward;
        let (z, vz) = (
            dynamics.configuration.platform_position.z,
            dynamics.platform_velocity.z,
        );
        // The part of the load the chest model explains at the measured state (eq 23's τ_d).
        let known = if feedforward {
            self.chest_load(&dynamics, z, vz).0
        } else {
            Vector3::zeros()
        };
        let unexplained = m.effort.and_then(|effort| {
            self.observer
                .update_with_known(m.stamp, &screw.rate, &effort, &dynamics, &known)
        });
        if m.effort.is_none() {
            self.observer.reset();
        }
        if let Some(residual) = self.observer.residual() {
            if let Some(f) = external_force(&self.model, &dynamics, &residual) {
                self.chest.observe(z, vz, f.z);
            }
        }
        let load = unexplained.map(|e| clamp(e + known)).unwrap_or_default();
        let (compensation, feedforward_force) = match (self.params.load_compensation, unexplained) {
            (true, Some(e)) if feedforward => {
                // The torque from a state sampled now acts from about one cycle later (the
                // loop's transport delay): the chest force is predicted for then.
                let lead = self.params.load_feedforward_lead_cycles / self.params.rate_hz;
                let ahead = self
                    .setpoints
                    .evaluate_at(m.stamp + lead)
                    .filter(|_| fresh)
                    .unwrap_or(setpoint);
                let (at_setpoint, force) = self.chest_load_at(&ahead);
                (clamp(clamp(e) + at_setpoint), force)
            }
            (true, Some(_)) => (load, 0.0),
            _ => (Vector3::zeros(), 0.0),
        };
        let force = external_force(&self.model, &dynamics, &load).unwrap_or_default();
        let output = computed_torque_at(
            &dynamics,
            &screw,
            &setpoint,
            &self.gains,
            &self.torque_limit,
            &compensation,
        );
        if output.saturated.iter().any(|s| *s) {
            self.counters.saturated_cycles += 1;
        }
        let cycle = ControlCycle {
            torque: output.torque,
            output,
            fault: None,
            fault_onset: false,
            measurement_age: age,
            load,
            external_force: force,
            feedforward_force,
            stamp: m.stamp,
        };
        self.finish(cycle, None)
    }

    /// τ_d of the chest model's force at platform height `z`, speed `vz`, with the terms at
    /// that state, and the force (N) (zero while the model is not identified).
    fn chest_load(
        &self,
        dynamics: &cpr_model::dynamics::JointSpaceDynamics,
        z: f64,
        vz: f64,
    ) -> (Vector3<f64>, f64) {
        let force = self.chest.predict(z, vz);
        if force == 0.0 {
            return (Vector3::zeros(), 0.0);
        }
        let load =
            load_torque(&self.model, dynamics, &Vector3::new(0.0, 0.0, force)).unwrap_or_default();
        (load, force)
    }

    /// The chest model's load at the setpoint's state (FK of θ_d, ṗ_d = J⁻¹ k θ̇_d), and its
    /// force (N).
    fn chest_load_at(&self, setpoint: &ScrewSetpoint) -> (Vector3<f64>, f64) {
        if !self.chest.identified() {
            return (Vector3::zeros(), 0.0);
        }
        let Ok(configuration) = forward_kinematics_from_screw_angles(&self.model, &setpoint.angle)
        else {
            return (Vector3::zeros(), 0.0);
        };
        let Ok(desired) = dynamics_at(&self.model, &configuration, &setpoint.rate) else {
            return (Vector3::zeros(), 0.0);
        };
        let (z, vz) = (
            desired.configuration.platform_position.z,
            desired.platform_velocity.z,
        );
        self.chest_load(&desired, z, vz)
    }

    /// Called every control period: when the newest joint state is older than the limit, the
    /// cycle of zero torque to command now (a fault); None while states are fresh or none was
    /// ever seen (the drive holds zero torque until the first command anyway).
    pub fn watchdog(&mut self, now: f64) -> Option<ControlCycle> {
        let newest = self.newest_stamp?;
        let age = now - newest;
        if age <= self.params.joint_state_timeout() {
            return None;
        }
        let empty = ControlOutput::zero();
        let fault = if self.estop_latched {
            Fault::EStop
        } else {
            Fault::StaleJointStates { age }
        };
        let cycle = self.zero_cycle(newest, age, empty);
        Some(self.finish(cycle, Some(fault)))
    }
}
