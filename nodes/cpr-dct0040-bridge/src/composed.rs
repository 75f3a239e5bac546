//! The composed form (`controller: composed`): the computed-torque controller
//! (`cpr_cores::controller::ControllerCore`) runs in the bridge's serial thread, so the torque
//! path has no DDS hop.
//!
//! Each cycle the serial thread (`cycle.rs`):
//! 1. at the cycle start, gives the core the e-stop (a latching e-stop zeroes the torque in
//!    this cycle) and the newest joint setpoint from its slot ([`ComposedController::begin_cycle`]);
//! 2. sends `SetTorques` with the torque the core computed from the previous State reply;
//! 3. right after decoding this cycle's State reply, runs the core on it
//!    ([`ComposedController::state`]): that torque is the next `SetTorques`, one period after
//!    the drive sampled the state, the shortest one request/reply per period allows (the
//!    separate form gets there only when the controller's answer crosses DDS twice before the
//!    next cycle starts, else a late torque goes out);
//! 4. without a reply, runs the core's watchdog ([`ComposedController::no_state`]).
//!
//! No allocation, no lock, no system call from the reply to the torque: the core is pure,
//! the inputs are atomics and [`SeqSlot`]s. What the cycle computed goes to the DDS side
//! through a slot of its own ([`Published`]); the node `/cpr/cpr_controller`, served from the
//! bridge process (`controller_node.rs`), publishes it as /cpr/effort_command and
//! /cpr/controller_state with `cpr_cores::messages`, as `cpr-controller` does.
//!
//! Rules as in the separate form, from the same core: stale joint states (by stamp) → zero
//! torque; no fresh setpoint for `setpoint_timeout` → hold the measured position; e-stop →
//! zero torque, latched until `~/reset`. The bridge's stale-effort-command rule
//! (`command_timeout_cycles`) does not apply: there are no effort commands to go stale (the
//! torque is computed in the thread that sends it; a missing reply is the core's stale joint
//! state, a dead process is the drive watchdog).

use crate::session::CommandInput;
use crate::slots::{f, w, SeqSlot, Words};
use cpr_cores::controller::{
    BadMeasurement, ControlCycle, ControllerCore, ControllerParams, Fault, JointMeasurement,
    JointTarget, SetpointRejection,
};
use cpr_model::control::ControlOutput;
use nalgebra::Vector3;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use tokio::sync::Notify;

/// Words of a [`SetpointInput`].
pub const SETPOINT_WORDS: usize = 11;
/// Words of a [`Published`].
pub const PUBLISHED_WORDS: usize = 35;

/// A joint setpoint as the DDS side received it (node time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetpointInput {
    pub target: JointTarget,
    /// When it arrived, s (node time): the core's freshness of setpoints counts from here.
    pub arrived: f64,
}

fn v3(words: &[u64]) -> Vector3<f64> {
    Vector3::new(f(words[0]), f(words[1]), f(words[2]))
}

fn put(out: &mut [u64], v: &Vector3<f64>) {
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = w(*x);
    }
}

impl Words<SETPOINT_WORDS> for SetpointInput {
    fn encode(&self) -> [u64; SETPOINT_WORDS] {
        let t = &self.target;
        let mut o = [0u64; SETPOINT_WORDS];
        o[0] = w(t.stamp);
        put(&mut o[1..4], &t.angle);
        put(&mut o[4..7], &t.rate);
        put(&mut o[7..10], &t.acceleration);
        o[10] = w(self.arrived);
        o
    }
    fn decode(o: &[u64; SETPOINT_WORDS]) -> Self {
        SetpointInput {
            target: JointTarget {
                stamp: f(o[0]),
                angle: v3(&o[1..4]),
                rate: v3(&o[4..7]),
                acceleration: v3(&o[7..10]),
            },
            arrived: f(o[10]),
        }
    }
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

fn fault_words(fault: Option<Fault>) -> (u64, f64) {
    match fault {
        None => (0, 0.0),
        Some(Fault::EStop) => (1, 0.0),
        Some(Fault::StaleJointStates { age }) => (2, age),
        Some(Fault::BadMeasurement(BadMeasurement::NotFinite)) => (3, 0.0),
        Some(Fault::BadMeasurement(BadMeasurement::OutsideTheModel)) => (4, 0.0),
    }
}

fn fault_of(code: u64, age: f64) -> Option<Fault> {
    match code {
        1 => Some(Fault::EStop),
        2 => Some(Fault::StaleJointStates { age }),
        3 => Some(Fault::BadMeasurement(BadMeasurement::NotFinite)),
        4 => Some(Fault::BadMeasurement(BadMeasurement::OutsideTheModel)),
        _ => None,
    }
}

impl Words<PUBLISHED_WORDS> for Published {
    fn encode(&self) -> [u64; PUBLISHED_WORDS] {
        let c = &self.cycle;
        let o_ = &c.output;
        let mut o = [0u64; PUBLISHED_WORDS];
        o[0] = match self.kind {
            PublishedKind::Measurement => 0,
            PublishedKind::Watchdog => 1,
            PublishedKind::Estop => 2,
        };
        put(&mut o[1..4], &c.torque);
        put(&mut o[4..7], &o_.torque);
        put(&mut o[7..10], &o_.position_error);
        put(&mut o[10..13], &o_.velocity_error);
        put(&mut o[13..16], &o_.feedforward);
        put(&mut o[16..19], &o_.feedback);
        o[19] = o_
            .saturated
            .iter()
            .enumerate()
            .map(|(i, s)| u64::from(*s) << i)
            .sum();
        let (code, age) = fault_words(c.fault);
        o[20] = code;
        o[21] = w(age);
        o[22] = u64::from(c.fault_onset);
        o[23] = w(c.measurement_age);
        put(&mut o[24..27], &c.load);
        put(&mut o[27..30], &c.external_force);
        o[30] = w(c.stamp);
        o[31] = self.faults;
        o[32] = self.rejected_setpoints;
        o[34] = w(c.feedforward_force);
        o[33] = match self.last_rejection {
            None => 0,
            Some(SetpointRejection::NotFinite) => 1,
            Some(SetpointRejection::BeyondPrismaticLimit) => 2,
        };
        o
    }
    fn decode(o: &[u64; PUBLISHED_WORDS]) -> Self {
        Published {
            kind: match o[0] {
                1 => PublishedKind::Watchdog,
                2 => PublishedKind::Estop,
                _ => PublishedKind::Measurement,
            },
            cycle: ControlCycle {
                torque: v3(&o[1..4]),
                output: ControlOutput {
                    torque: v3(&o[4..7]),
                    position_error: v3(&o[7..10]),
                    velocity_error: v3(&o[10..13]),
                    feedforward: v3(&o[13..16]),
                    feedback: v3(&o[16..19]),
                    saturated: [0, 1, 2].map(|i| (o[19] >> i) & 1 == 1),
                },
                fault: fault_of(o[20], f(o[21])),
                fault_onset: o[22] != 0,
                measurement_age: f(o[23]),
                load: v3(&o[24..27]),
                external_force: v3(&o[27..30]),
                feedforward_force: f(o[34]),
                stamp: f(o[30]),
            },
            faults: o[31],
            rejected_setpoints: o[32],
            last_rejection: match o[33] {
                1 => Some(SetpointRejection::NotFinite),
                2 => Some(SetpointRejection::BeyondPrismaticLimit),
                _ => None,
            },
        }
    }
}

/// The answer of the serial thread to the `~/reset` request number `request`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ResetAnswer {
    pub request: u64,
    /// The core's answer (`ControllerCore::reset`).
    pub result: Result<&'static str, &'static str>,
}

/// What the serial thread and the controller's DDS side share in the composed form.
///
/// Per cycle: the setpoint slot (DDS → serial) and the publication slot (serial → DDS),
/// lock-free; the e-stop is the bridge's own atomic (`Shared::control`). Rare events go
/// through mailboxes the serial thread only ever `try_lock`s (it never waits; a busy mailbox
/// is tried again next cycle): parameter changes, `~/reset` answers, and the core's state for
/// the 1 Hz diagnostics.
#[derive(Debug, Default)]
pub struct ComposedShared {
    pub setpoint: SeqSlot<SETPOINT_WORDS>,
    pub published: SeqSlot<PUBLISHED_WORDS>,
    /// Signalled after each write of `published`.
    pub published_ready: Notify,
    /// Bumped by each `~/reset` call.
    pub reset_requests: AtomicU64,
    pub reset_answer: Mutex<Option<ResetAnswer>>,
    /// Bumped after each write of `params`.
    pub params_version: AtomicU64,
    pub params: Mutex<Option<ControllerParams>>,
    /// The core as of the last housekeeping (for `messages::controller_status`).
    pub snapshot: Mutex<Option<ControllerCore>>,
}

impl ComposedShared {
    /// New run-time parameters for the core (DDS side).
    pub fn set_params(&self, params: ControllerParams) {
        *crate::shared::lock(&self.params) = Some(params);
        self.params_version.fetch_add(1, Ordering::AcqRel);
    }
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

/// The command line of the controller node served beside the bridge: the bridge's, without
/// the rules meant for the bridge. A `-p name:=value` without a node prefix and
/// `-r __node:=…` are the bridge's (rcl would hand them to every node of the process; here
/// an undeclared parameter is an error, and two nodes must not share a name); set the
/// controller's parameters in its block of the parameter file or with
/// `-p cpr_controller:name:=value`. Everything else (files, remaps, `__ns`, log level) is
/// kept.
pub fn controller_argv(argv: &[String]) -> Vec<String> {
    let mut out = Vec::with_capacity(argv.len());
    let mut in_ros_args = false;
    let mut i = 0;
    while let Some(arg) = argv.get(i) {
        if i == 0 {
            out.push(arg.clone());
            i += 1;
            continue;
        }
        if arg == "--ros-args" {
            in_ros_args = true;
        } else if arg == "--" && in_ros_args {
            in_ros_args = false;
        } else if in_ros_args {
            if let Some(rule) = argv.get(i + 1) {
                let lhs = rule.split(":=").next().unwrap_or_default();
                let unprefixed = !lhs.contains(':');
                let drop = match arg.as_str() {
                    "-p" | "--param" => unprefixed,
                    "-r" | "--remap" => unprefixed && lhs == "__node",
                    _ => false,
                };
                if drop {
                    i += 2;
                    continue;
                }
            }
        }
        out.push(arg.clone());
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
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

    #[test]
    fn publications_cross_the_slot_unchanged() {
        let home = angles_at(Vector3::new(0.0, 0.0, -0.13));
        let below = angles_at(Vector3::new(0.01, -0.005, -0.14));
        let mut c = controller();
        c.begin_cycle(0.0, false, Some(&setpoint(0.0, below)));
        let mut p = c.state(0.0004, &at(0.0001, home));
        p.cycle.output.saturated = [true, false, true];
        p.cycle.fault = Some(Fault::StaleJointStates { age: 0.0042 });
        p.last_rejection = Some(SetpointRejection::BeyondPrismaticLimit);
        let slot = SeqSlot::<PUBLISHED_WORDS>::new();
        slot.write(&p);
        assert_eq!(slot.read::<Published>().unwrap().value, p);
        let s = setpoint(0.25, below);
        let slot = SeqSlot::<SETPOINT_WORDS>::new();
        slot.write(&s);
        assert_eq!(slot.read::<SetpointInput>().unwrap().value, s);
    }

    #[test]
    fn the_controller_node_gets_the_command_line_without_the_bridges_rules() {
        let argv: Vec<String> = [
            "cpr-dct0040-bridge",
            "--ros-args",
            "--params-file",
            "sim.yaml",
            "-p",
            "port:=/tmp/x",
            "--param",
            "controller:=composed",
            "-p",
            "cpr_controller:kp:=10000.0",
            "-r",
            "__node:=my_bridge",
            "-r",
            "__ns:=/robot",
            "-r",
            "estop:=/safety/estop",
            "--log-level",
            "debug",
        ]
        .map(String::from)
        .to_vec();
        let kept = controller_argv(&argv);
        assert_eq!(
            kept,
            [
                "cpr-dct0040-bridge",
                "--ros-args",
                "--params-file",
                "sim.yaml",
                "-p",
                "cpr_controller:kp:=10000.0",
                "-r",
                "__ns:=/robot",
                "-r",
                "estop:=/safety/estop",
                "--log-level",
                "debug",
            ]
        );
    }
}
