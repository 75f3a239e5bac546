//! The composed form (`controller: composed`) in the bridge process: the controller of
//! `cpr_cores::bridge::composed` ([`ComposedController`]: what each cycle does, and why the
//! torque is the one computed from the previous State reply) runs in the bridge's serial
//! thread (`cycle.rs`), so the torque path has no DDS hop.
//!
//! No allocation, no lock, no system call from the reply to the torque: the core is pure,
//! the inputs are atomics and [`SeqSlot`]s. What the cycle computed goes to the DDS side
//! through a slot of its own ([`Published`]); the node `/cpr/cpr_controller`, served from the
//! bridge process (`controller_node.rs`), publishes it as /cpr/effort_command and
//! /cpr/controller_state with `cpr_cores::messages`, as `cpr-controller` does. A dead
//! process is the drive watchdog's.

use crate::slots::{f, w, SeqSlot, Words};
pub use cpr_cores::bridge::composed::{
    ComposedController, Published, PublishedKind, SetpointInput,
};
use cpr_cores::controller::{
    BadMeasurement, ControlCycle, ControllerCore, ControllerParams, Fault, JointTarget,
    SetpointRejection,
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
    use cpr_cores::controller::JointMeasurement;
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
