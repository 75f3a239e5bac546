//! Every rule of the controller core, each test named after the behaviour it pins. Times are
//! node seconds; the robot is the prototype, at rest at a point of its workspace.

use cpr_cores::controller::{
    ControllerCore, ControllerParams, Fault, JointMeasurement, JointTarget,
};
use cpr_model::dynamics::{dynamics_at_screw_state, load_torque};
use cpr_model::kinematics::inverse_kinematics;
use cpr_model::RobotModel;
use nalgebra::Vector3;

fn model() -> RobotModel {
    RobotModel::prototype()
}

/// Screw angles at the platform position p (m).
fn angles_at(p: Vector3<f64>) -> Vector3<f64> {
    let m = model();
    m.screw_angles(&inverse_kinematics(&m, &p).unwrap().nut_displacements)
}

fn core() -> ControllerCore {
    ControllerCore::new(model(), ControllerParams::default())
}

fn measured(stamp: f64, angle: Vector3<f64>, effort: Option<Vector3<f64>>) -> JointMeasurement {
    JointMeasurement {
        stamp,
        angle,
        rate: Vector3::zeros(),
        effort,
    }
}

fn target(stamp: f64, angle: Vector3<f64>) -> JointTarget {
    JointTarget {
        stamp,
        angle,
        rate: Vector3::zeros(),
        acceleration: Vector3::zeros(),
    }
}

/// The gravity torques at `angle` (what holds the platform at rest).
fn gravity(angle: Vector3<f64>) -> Vector3<f64> {
    dynamics_at_screw_state(&model(), &angle, &Vector3::zeros())
        .unwrap()
        .gravity
}

#[test]
fn at_rest_on_the_setpoint_the_torque_is_the_gravity_torque() {
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let mut c = core();
    c.joint_setpoint(0.0, &target(0.0, a)).unwrap();
    let cycle = c.measurement(0.001, &measured(0.001, a, None));
    assert_eq!(cycle.fault, None);
    assert!(
        (cycle.torque - gravity(a)).norm() < 1e-12,
        "{:?}",
        cycle.torque
    );
    assert!(cycle.output.position_error.norm() < 1e-15);
}

#[test]
fn a_joint_state_older_than_the_limit_by_its_stamp_gives_zero_torque_and_a_fault() {
    // Default: 3 cycles at 1 kHz. The state arrives on time but was sampled 4 ms ago.
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let mut c = core();
    c.joint_setpoint(0.0, &target(0.0, a)).unwrap();
    let ok = c.measurement(0.0105, &measured(0.0085, a, None));
    assert_eq!(ok.fault, None, "2 ms old is fresh");
    let old = c.measurement(0.0110, &measured(0.0070, a, None));
    assert_eq!(old.torque, Vector3::zeros());
    assert!(
        matches!(old.fault, Some(Fault::StaleJointStates { age }) if (age - 0.004).abs() < 1e-12)
    );
    assert!(old.fault_onset);
    let again = c.measurement(0.0111, &measured(0.0071, a, None));
    assert!(!again.fault_onset, "one onset per episode");
    assert_eq!(c.counters().faults, 1);
}

#[test]
fn no_joint_state_for_longer_than_the_limit_commands_zero_torque() {
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let mut c = core();
    assert!(c.watchdog(1.0).is_none(), "nothing before the first state");
    c.measurement(1.0, &measured(1.0, a, None));
    assert!(c.watchdog(1.002).is_none());
    let stale = c.watchdog(1.0035).expect("stale after 3 ms");
    assert_eq!(stale.torque, Vector3::zeros());
    assert!(matches!(stale.fault, Some(Fault::StaleJointStates { .. })));
}

#[test]
fn without_fresh_setpoints_the_measured_position_is_held() {
    // Setpoint timeout 50 ms: then the controller holds where the platform was measured.
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let b = angles_at(Vector3::new(0.0, 0.0, -0.12));
    let mut c = core();
    c.joint_setpoint(0.0, &target(0.0, b)).unwrap();
    let tracking = c.measurement(0.01, &measured(0.01, a, None));
    assert!(
        (tracking.output.position_error - (b - a)).norm() < 1e-12,
        "tracks b while fresh"
    );
    let held = c.measurement(0.0601, &measured(0.0601, a, None));
    assert!(
        held.output.position_error.norm() < 1e-15,
        "holds a: {:?}",
        held.output.position_error
    );
    assert_eq!(c.counters().holds, 1);
    // The hold stays where it began, also when the platform sinks a little.
    let sunk = a + Vector3::repeat(1e-3);
    let still = c.measurement(0.0702, &measured(0.0702, sunk, None));
    assert!((still.output.position_error - (a - sunk)).norm() < 1e-15);
}

#[test]
fn setpoints_are_met_at_the_measurements_own_time() {
    // θ_d(t) = 10 t (rad) on all screws, setpoints 1 ms apart; a measurement stamped between
    // them is compared with θ_d at its stamp, not with the newest setpoint.
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let mut c = core();
    for k in 0..5 {
        let t = k as f64 * 1e-3;
        let mut sp = target(t, a + Vector3::repeat(10.0 * t));
        sp.rate = Vector3::repeat(10.0);
        c.joint_setpoint(t + 0.003, &sp).unwrap();
    }
    let cycle = c.measurement(0.0072, &measured(0.0025, a, None));
    let expected = Vector3::repeat(10.0 * 0.0025);
    assert!(
        (cycle.output.position_error - expected).norm() < 1e-12,
        "{:?}",
        cycle.output.position_error
    );
}

#[test]
fn an_estop_gives_zero_torque_at_once_and_latches_until_reset_after_release() {
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let mut c = core();
    c.joint_setpoint(0.0, &target(0.0, a)).unwrap();
    assert!(c.estop(true), "latched now");
    assert!(!c.estop(true), "already latched");
    let cycle = c.measurement(0.001, &measured(0.001, a, None));
    assert_eq!(
        (cycle.torque, cycle.fault),
        (Vector3::zeros(), Some(Fault::EStop))
    );
    assert_eq!(c.reset(), Err("e-stop is still active"));
    c.estop(false);
    let still = c.measurement(0.002, &measured(0.002, a, None));
    assert_eq!(still.fault, Some(Fault::EStop), "released but latched");
    assert!(c.reset().is_ok());
    let after = c.measurement(0.003, &measured(0.003, a, None));
    assert_eq!(after.fault, None);
    assert!(
        after.output.position_error.norm() < 1e-15,
        "holds the measured position after a reset"
    );
}

#[test]
fn torques_beyond_the_limit_are_saturated_and_counted() {
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let far = angles_at(Vector3::new(0.0, 0.0, -0.10));
    let mut c = ControllerCore::new(
        model(),
        ControllerParams {
            kp: 1e6,
            ..ControllerParams::default()
        },
    );
    c.joint_setpoint(0.0, &target(0.0, far)).unwrap();
    let cycle = c.measurement(0.001, &measured(0.001, a, None));
    assert!(
        cycle.torque.iter().all(|t| t.abs() <= 0.5 + 1e-15),
        "{:?}",
        cycle.torque
    );
    assert!(cycle.output.saturated.iter().any(|s| *s));
    assert_eq!(c.counters().saturated_cycles, 1);
}

#[test]
fn the_observer_estimates_a_chest_force_and_compensation_can_be_turned_off() {
    // 300 N up on the platform held at rest: the measured torques carry it; the observer's
    // estimate through Jᵀ is the force, and with compensation on the feed-forward carries it.
    let p = Vector3::new(0.0, 0.0, -0.13);
    let a = angles_at(p);
    let d = dynamics_at_screw_state(&model(), &a, &Vector3::zeros()).unwrap();
    let force = Vector3::new(0.0, 0.0, 300.0);
    let effort = d.gravity + load_torque(&model(), &d, &force).unwrap();
    for (compensation, expect_load) in [(true, true), (false, false)] {
        let mut c = ControllerCore::new(
            model(),
            ControllerParams {
                load_compensation: compensation,
                torque_limit: 5.0,
                ..ControllerParams::default()
            },
        );
        c.joint_setpoint(0.0, &target(0.0, a)).unwrap();
        let mut last = None;
        for k in 1..200 {
            let t = k as f64 * 1e-3;
            c.joint_setpoint(t, &target(t, a)).unwrap();
            last = Some(c.measurement(t, &measured(t, a, Some(effort))));
        }
        let cycle = last.unwrap();
        assert!(
            (cycle.external_force - force).norm() < 1e-6,
            "{:?}",
            cycle.external_force
        );
        let carried = (cycle.torque - d.gravity).norm() > 1e-3;
        assert_eq!(
            carried, expect_load,
            "compensation {compensation}: {:?}",
            cycle.torque
        );
    }
}

#[test]
fn an_identified_chest_is_fed_forward_at_the_setpoint_and_an_estop_or_reset_forgets_it() {
    // 300 N up on the platform held at rest for 2.5 s: the chest model (crate::load_model)
    // identifies it, fades it in, and the feed-forward carries it, the observer the rest.
    let p = Vector3::new(0.0, 0.0, -0.13);
    let a = angles_at(p);
    let d = dynamics_at_screw_state(&model(), &a, &Vector3::zeros()).unwrap();
    let force = Vector3::new(0.0, 0.0, 300.0);
    let effort = d.gravity + load_torque(&model(), &d, &force).unwrap();
    let hold = |c: &mut ControllerCore, from: usize, to: usize| {
        let mut last = None;
        for k in from..to {
            let t = k as f64 * 1e-3;
            c.joint_setpoint(t, &target(t, a)).unwrap();
            last = Some(c.measurement(t, &measured(t, a, Some(effort))));
        }
        last.unwrap()
    };
    for feedforward in [true, false] {
        let mut c = ControllerCore::new(
            model(),
            ControllerParams {
                load_feedforward: feedforward,
                torque_limit: 5.0,
                ..ControllerParams::default()
            },
        );
        let cycle = hold(&mut c, 1, 2500);
        let expected = if feedforward { 300.0 } else { 0.0 };
        assert!(
            (cycle.feedforward_force - expected).abs() < 1.0,
            "feedforward {feedforward}: {} N",
            cycle.feedforward_force
        );
        assert!(
            (cycle.external_force - force).norm() < 1e-3,
            "{:?}",
            cycle.external_force
        );
        let carried = d.gravity + load_torque(&model(), &d, &force).unwrap();
        assert!((cycle.torque - carried).norm() < 1e-6, "{:?}", cycle.torque);
        assert!(c.chest_model().identified(), "identified either way");
    }
    let mut c = core();
    hold(&mut c, 1, 2500);
    assert!(c.chest_model().identified());
    c.estop(true);
    assert!(!c.chest_model().identified(), "an e-stop forgets the chest");
    c.estop(false);
    c.reset().unwrap();
    hold(&mut c, 2500, 5000);
    assert!(c.chest_model().identified());
    c.reset().unwrap();
    assert!(!c.chest_model().identified(), "~/reset forgets the chest");
}

#[test]
fn a_screw_at_exactly_zero_torque_is_locked_and_the_observer_restarts() {
    let a = angles_at(Vector3::new(0.0, 0.0, -0.13));
    let mut c = core();
    c.joint_setpoint(0.0, &target(0.0, a)).unwrap();
    let g = gravity(a);
    c.measurement(0.001, &measured(0.001, a, Some(g * 2.0)));
    let loaded = c.measurement(0.002, &measured(0.002, a, Some(g * 2.0)));
    assert!(loaded.load.norm() > 0.0);
    let locked = c.measurement(
        0.003,
        &measured(0.003, a, Some(Vector3::new(g.x, 0.0, g.z))),
    );
    assert_eq!(
        locked.load,
        Vector3::zeros(),
        "no estimate while a screw is locked"
    );
    assert_eq!(locked.external_force, Vector3::zeros());
}

#[test]
fn joint_setpoints_beyond_the_prismatic_limit_or_not_finite_are_refused_and_counted() {
    let mut c = core();
    // ±S = 50 mm of nut travel is ±105 rad of screw angle at the 3 mm lead.
    assert!(c
        .joint_setpoint(0.0, &target(0.0, Vector3::repeat(200.0)))
        .is_err());
    assert!(c
        .joint_setpoint(0.0, &target(0.0, Vector3::new(f64::NAN, 0.0, 0.0)))
        .is_err());
    assert!(c
        .joint_setpoint(0.0, &target(0.0, Vector3::repeat(100.0)))
        .is_ok());
    assert_eq!(c.counters().rejected_setpoints, 2);
}

#[test]
fn a_measurement_that_is_not_finite_is_a_fault_with_zero_torque() {
    let mut c = core();
    let cycle = c.measurement(0.0, &measured(0.0, Vector3::new(f64::NAN, 0.0, 0.0), None));
    assert_eq!(cycle.torque, Vector3::zeros());
    assert!(matches!(cycle.fault, Some(Fault::BadMeasurement(_))));
}
