//! Criterion benchmarks of the control-path computations (issue: IK < 100 ns, full cycle < 1 µs).
//! `cargo bench -p cpr-model --bench model`

use cpr_model::control::{computed_torque_for_task_setpoint, PdGains, ScrewState, TaskSetpoint};
use cpr_model::dynamics::dynamics_at_screw_state;
use cpr_model::jacobian::{velocity_jacobian, velocity_jacobian_derivative};
use cpr_model::singularity::{conditioning_index, homogeneous_overall_jacobian};
use cpr_model::{forward_kinematics, inverse_kinematics, RobotModel};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let model = RobotModel::prototype();
    let p = Vector3::new(0.012, -0.021, -0.118);
    let v = Vector3::new(0.05, -0.03, 0.2);
    let config = inverse_kinematics(&model, &p).unwrap();
    let d = config.nut_displacements;
    let theta = model.screw_angles(&d);
    let theta_dot = Vector3::new(20.0, -10.0, 5.0);

    c.bench_function("ik", |b| {
        b.iter(|| inverse_kinematics(&model, black_box(&p)))
    });
    c.bench_function("fk", |b| {
        b.iter(|| forward_kinematics(&model, black_box(&d)))
    });
    c.bench_function("jacobian_and_derivative", |b| {
        b.iter(|| {
            let j = velocity_jacobian(&model, black_box(&config)).unwrap();
            velocity_jacobian_derivative(&model, &config, &j, black_box(&v))
        })
    });
    c.bench_function("overall_jacobian_and_mu", |b| {
        b.iter(|| {
            let joh = homogeneous_overall_jacobian(&model, black_box(&config));
            (joh, conditioning_index(&model, black_box(&config)))
        })
    });
    c.bench_function("dynamics_m_c_g", |b| {
        b.iter(|| dynamics_at_screw_state(&model, black_box(&theta), black_box(&theta_dot)))
    });
    let setpoint = TaskSetpoint {
        position: p,
        velocity: v,
        acceleration: Vector3::new(0.5, 0.1, -1.0),
    };
    let measured = ScrewState {
        angle: theta + Vector3::repeat(0.01),
        rate: theta_dot,
    };
    let gains = PdGains::paper();
    let limit = Vector3::repeat(1.0);
    c.bench_function("full_computed_torque_cycle", |b| {
        b.iter(|| {
            computed_torque_for_task_setpoint(
                &model,
                black_box(&measured),
                black_box(&setpoint),
                &gains,
                &limit,
            )
        })
    });
}

criterion_group!(model_benches, benches);
criterion_main!(model_benches);
