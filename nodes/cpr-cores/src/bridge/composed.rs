//! The composed form's controller (`controller: composed` of the bridge): the computed-torque
//! core run inside the bridge's cycle, one State reply in, the next `SetTorques` out, with no
//! transport between them. Pure (times in, torques out; no clock, no I/O, no allocation):
//! the bridge's serial thread runs it (`nodes/cpr-dct0040-bridge/src/composed.rs`, which
//! also has the lock-free slots to its DDS side), and so does the lock-step simulation
//! (`cpr-sim run --controller composed`).
//!
//! Each cycle:
//! 1. at the cycle start, the e-stop (a latching e-stop zeroes the torque in this cycle) and
//!    the newest joint setpoint ([`ComposedController::begin_cycle`]);
//! 2. the session sends `SetTorques` with [`ComposedController::command`], the torque
//!    computed from the previous State reply;
//! 3. right after this cycle's State reply is decoded, the core runs on it
//!    ([`ComposedController::state`]): that torque is the next `SetTorques`;
//! 4. without a reply, the core's watchdog ([`ComposedController::no_state`]).
//!
//! The rules are the core's (`crate::controller`): stale joint states → zero torque; no
//! fresh setpoint for `setpoint_timeout` → hold; e-stop → zero torque, latched until
//! `~/reset`. The session's stale-effort-command rule does not apply: the torque is computed
//! where it is sent.

use super::CommandInput;
use crate::controller::{
    ControlCycle, ControllerCore, ControllerParams, JointMeasurement, JointTarget,
    SetpointRejection,
};
use nalgebra::Vector3;

/// A joint setpoint as the DDS side received it (node time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetpointInput {
    pub target: JointTarget,
    /// When it arrived, s (node time): the core's freshness of setpoints counts from here.
    pub arrived: f64,
}

/// Which output a publication is, as `cpr-controller` publishes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PublishedKind {
    /// A cycle on a joint state: /cpr/effort_command and /cpr/controller_state.
    Measurement,
    /// The core's watchdog (joint states stale): /cpr/effort_command (zero) only.
    Watchdog,
    /// An e-stop that latched at a cycle start: /cpr/effort_command (zero) only.
    Estop,
}

/// What one cycle of the composed controller hands to the DDS side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Published {
    pub kind: PublishedKind,
    pub cycle: ControlCycle,
    /// The core's fault onsets so far (the DDS side logs each new one).
    pub faults: u64,
    /// Setpoints the core refused so far, and why the last one was.
    pub rejected_setpoints: u64,
    pub last_rejection: Option<SetpointRejection>,
}

/// The controller core as the serial thread runs it: pure (times in, torques out).
#[derive(Debug, Clone)]
pub struct ComposedController {
    core: ControllerCore,
    /// The torque the next `SetTorques` carries (N·m); `None` before the first state.
    torque: Option<Vector3<f64>>,
    last_rejection: Option<SetpointRejection>,
}

impl ComposedController {
    pub fn new(core: ControllerCore) -> Self {
        ComposedController {
            core,
            torque: None,
            last_rejection: None,
        }
    }

    pub fn core(&self) -> &ControllerCore {
        &self.core
    }

    fn published(&self, kind: PublishedKind, cycle: ControlCycle) -> Published {
        Published {
            kind,
            cycle,
            faults: self.core.counters().faults,
            rejected_setpoints: self.core.counters().rejected_setpoints,
            last_rejection: self.last_rejection,
        }
    }

    /// The start of a cycle at `now` (node time, s): the e-stop as all its writers say it,
    /// and a setpoint that arrived since the last cycle. An e-stop that latches now zeroes
    /// the torque of this very cycle; the returned publication is its zero effort command.
    pub fn begin_cycle(
        &mut self,
        now: f64,
        estop: bool,
        setpoint: Option<&SetpointInput>,
    ) -> Option<Published> {
        if let Some(s) = setpoint {
            if let Err(why) = self.core.joint_setpoint(s.arrived, &s.target) {
                self.last_rejection = Some(why);
            }
        }
        if !self.core.estop(estop) {
            return None;
        }
        self.torque = Some(Vector3::zeros());
        let cycle = self.core.estop_cycle(now);
        Some(self.published(PublishedKind::Estop, cycle))
    }

    /// This cycle's State reply, decoded at `now`: the torque of the next `SetTorques`.
    pub fn state(&mut self, now: f64, m: &JointMeasurement) -> Published {
        let cycle = self.core.measurement(now, m);
        self.torque = Some(cycle.torque);
        self.published(PublishedKind::Measurement, cycle)
    }

    /// A cycle without a State reply: the core's watchdog (zero torque once the newest
    /// state is older than `joint_state_timeout_cycles`).
    pub fn no_state(&mut self, now: f64) -> Option<Published> {
        let cycle = self.core.watchdog(now)?;
        self.torque = Some(cycle.torque);
        Some(self.published(PublishedKind::Watchdog, cycle))
    }

    /// The command the drive session sends this cycle (`now`: the session's time): the
    /// core's torque, always fresh (the session's staleness rule does not apply, see the
    /// module docs); none before the first state (zero torque).
    pub fn command(&self, now: f64) -> CommandInput {
        match self.torque {
            Some(t) => CommandInput {
                torques: [t.x, t.y, t.z],
                received_at: Some(now),
                rejected: false,
            },
            None => CommandInput::default(),
        }
    }

    /// `~/reset`: the core's rule (refused while the e-stop is active).
    pub fn reset(&mut self) -> Result<&'static str, &'static str> {
        self.core.reset()
    }

    /// Run-time parameter changes.
    pub fn set_params(&mut self, params: ControllerParams) {
        self.core.set_params(params);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Fault;
    use cpr_model::kinematics::inverse_kinematics;
    use cpr_model::RobotModel;

    fn angles_at(p: Vector3<f64>) -> Vector3<f64> {
        let m = RobotModel::prototype();
        m.screw_angles(&inverse_kinematics(&m, &p).unwrap().nut_displacements)
    }

    fn controller() -> ComposedController {
        ComposedController::new(ControllerCore::new(
            RobotModel::prototype(),
            ControllerParams::default(),
        ))
    }

    fn at(stamp: f64, angle: Vector3<f64>) -> JointMeasurement {
        JointMeasurement {
            stamp,
            angle,
            rate: Vector3::zeros(),
            effort: None,
        }
    }

    fn setpoint(stamp: f64, angle: Vector3<f64>) -> SetpointInput {
        SetpointInput {
            target: JointTarget {
                stamp,
                angle,
                rate: Vector3::zeros(),
                acceleration: Vector3::zeros(),
            },
            arrived: stamp,
        }
    }

    fn torque(c: &ComposedController) -> [f64; 3] {
        c.command(0.0).torques
    }

    #[test]
    fn the_torque_sent_is_the_one_computed_from_the_last_state_reply() {
        let home = angles_at(Vector3::new(0.0, 0.0, -0.13));
        let below = angles_at(Vector3::new(0.0, 0.0, -0.135));
        let mut c = controller();
        // Before any state: no command, the session sends zero torque.
        assert_eq!(c.command(0.0).received_at, None);
        c.begin_cycle(0.000, false, Some(&setpoint(0.0, below)));
        let p = c.state(0.0004, &at(0.0001, home));
        assert_eq!(p.kind, PublishedKind::Measurement);
        assert_eq!(p.cycle.fault, None);
        // The command of the next cycle is exactly that torque, and always fresh.
        let next = c.command(0.001);
        assert_eq!(
            next.torques,
            [p.cycle.torque.x, p.cycle.torque.y, p.cycle.torque.z]
        );
        assert_eq!(next.received_at, Some(0.001));
        // Toward the setpoint below: the position error is the setpoint minus the state.
        assert!((p.cycle.output.position_error - (below - home)).norm() < 1e-12);
        assert!(p.cycle.torque.norm() > 0.0);
    }

    #[test]
    fn an_estop_zeroes_the_torque_of_the_same_cycle_and_latches_until_reset() {
        let home = angles_at(Vector3::new(0.0, 0.0, -0.13));
        let below = angles_at(Vector3::new(0.0, 0.0, -0.135));
        let mut c = controller();
        c.begin_cycle(0.000, false, Some(&setpoint(0.0, below)));
        c.state(0.0004, &at(0.0001, home));
        assert!(torque(&c).iter().any(|t| *t != 0.0));
        let p = c
            .begin_cycle(0.001, true, None)
            .expect("a zero effort command");
        assert_eq!(p.kind, PublishedKind::Estop);
        assert_eq!(p.cycle.fault, Some(Fault::EStop));
        assert_eq!(torque(&c), [0.0; 3], "this cycle's SetTorques");
        // Held at zero while latched, also after the e-stop is released ...
        let q = c.state(0.0014, &at(0.0011, home));
        assert_eq!(q.cycle.torque, Vector3::zeros());
        assert_eq!(c.begin_cycle(0.002, false, None), None);
        let q = c.state(0.0024, &at(0.0021, home));
        assert_eq!(q.cycle.fault, Some(Fault::EStop));
        // ... until the reset; refused while it is still asserted.
        c.begin_cycle(0.003, true, None);
        assert!(c.reset().is_err());
        c.begin_cycle(0.004, false, None);
        assert!(c.reset().is_ok());
        let r = c.state(0.0044, &at(0.0041, home));
        assert_eq!(r.cycle.fault, None);
    }

    #[test]
    fn without_fresh_setpoints_the_measured_position_is_held() {
        let home = angles_at(Vector3::new(0.0, 0.0, -0.13));
        let below = angles_at(Vector3::new(0.0, 0.0, -0.135));
        let mut c = controller();
        c.begin_cycle(0.0, false, Some(&setpoint(0.0, below)));
        // 60 ms later, past the default 50 ms setpoint timeout: hold where it is.
        let p = c.state(0.0604, &at(0.0601, home));
        assert!(p.cycle.output.position_error.norm() < 1e-12);
        assert_eq!(c.core().counters().holds, 1);
    }

    #[test]
    fn missing_replies_end_in_zero_torque_by_the_cores_watchdog() {
        let home = angles_at(Vector3::new(0.0, 0.0, -0.13));
        let mut c = controller();
        c.begin_cycle(0.0, false, Some(&setpoint(0.0, home)));
        c.state(0.0004, &at(0.0001, home));
        assert!(torque(&c).iter().any(|t| *t != 0.0), "gravity torque");
        // Default: 3 cycles. Within them the last torque stands, after them zero.
        assert_eq!(c.no_state(0.0025), None);
        assert!(torque(&c).iter().any(|t| *t != 0.0));
        let p = c.no_state(0.0035).expect("watchdog");
        assert_eq!(p.kind, PublishedKind::Watchdog);
        assert!(matches!(
            p.cycle.fault,
            Some(Fault::StaleJointStates { .. })
        ));
        assert_eq!(torque(&c), [0.0; 3]);
    }

    #[test]
    fn refused_setpoints_are_counted_with_their_reason() {
        let home = angles_at(Vector3::new(0.0, 0.0, -0.13));
        let mut c = controller();
        let mut bad = setpoint(0.0, home);
        bad.target.angle.x = f64::NAN;
        c.begin_cycle(0.0, false, Some(&bad));
        let p = c.state(0.0004, &at(0.0001, home));
        assert_eq!(p.rejected_setpoints, 1);
        assert_eq!(p.last_rejection, Some(SetpointRejection::NotFinite));
    }
}
