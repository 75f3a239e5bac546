//! The IK core's rules: valid task setpoints become joint setpoints (eq 1–5); a refused one
//! holds the last valid position at rest; nothing is published before a valid one; FK of the
//! measurements.

use cpr_cores::ik::{IkCore, IkOutcome, IkParams, SetpointRejection};
use cpr_model::control::TaskSetpoint;
use cpr_model::RobotModel;
use nalgebra::Vector3;

fn setpoint(p: Vector3<f64>, v: Vector3<f64>) -> TaskSetpoint {
    TaskSetpoint {
        position: p,
        velocity: v,
        acceleration: Vector3::zeros(),
    }
}

#[test]
fn a_refused_setpoint_holds_the_last_valid_position_at_rest() {
    let mut ik = IkCore::new(RobotModel::prototype(), IkParams::default());
    let moving = setpoint(Vector3::new(0.0, 0.0, -0.13), Vector3::new(0.0, 0.0, -0.1));
    let IkOutcome::Accepted(valid) = ik.task_setpoint(&moving) else {
        panic!("a reachable setpoint is accepted")
    };
    assert!(valid.rate.norm() > 0.0);
    for bad in [
        setpoint(Vector3::new(f64::NAN, 0.0, -0.12), Vector3::zeros()),
        setpoint(Vector3::new(0.0, 0.0, -0.5), Vector3::zeros()),
        setpoint(Vector3::new(0.0, 0.0, -0.19), Vector3::zeros()),
    ] {
        let IkOutcome::Held(held, why) = ik.task_setpoint(&bad) else {
            panic!("held")
        };
        assert_eq!(held.angle, valid.angle, "the last valid position ({why})");
        assert_eq!(
            (held.rate, held.acceleration),
            (Vector3::zeros(), Vector3::zeros())
        );
    }
    let c = ik.counters();
    assert_eq!((c.accepted, c.rejected), (1, 3));
    assert!(matches!(
        c.last_rejection,
        Some(SetpointRejection::PrismaticLimit { .. })
    ));
}

#[test]
fn before_any_valid_setpoint_nothing_is_published() {
    let mut ik = IkCore::new(RobotModel::prototype(), IkParams::default());
    let outcome = ik.task_setpoint(&setpoint(Vector3::new(0.0, 0.0, -0.5), Vector3::zeros()));
    assert!(matches!(
        outcome,
        IkOutcome::Refused(SetpointRejection::Unreachable { .. })
    ));
    assert!(outcome.motion().is_none());
}

#[test]
fn the_conditioning_threshold_is_a_parameter_changed_at_run_time() {
    let model = RobotModel::prototype();
    let mut ik = IkCore::new(model, IkParams::default());
    let home = setpoint(model.home_position(), Vector3::zeros());
    assert!(matches!(ik.task_setpoint(&home), IkOutcome::Accepted(_)));
    ik.set_params(IkParams {
        min_conditioning_index: 0.999,
    });
    assert!(matches!(
        ik.task_setpoint(&home),
        IkOutcome::Held(_, SetpointRejection::NearSingular { .. })
    ));
}

#[test]
fn the_platform_position_is_the_forward_kinematics_of_the_screw_angles() {
    let model = RobotModel::prototype();
    let mut ik = IkCore::new(model, IkParams::default());
    let p = Vector3::new(0.01, -0.02, -0.13);
    let angles = model.screw_angles(
        &cpr_model::kinematics::inverse_kinematics(&model, &p)
            .unwrap()
            .nut_displacements,
    );
    assert!((ik.platform_position(&angles).unwrap() - p).norm() < 1e-12);
    assert!(ik.platform_position(&Vector3::repeat(1e4)).is_none());
    assert_eq!(ik.counters().fk_failures, 1);
}
