//! The control path does not touch the heap: a counting global allocator sees zero
//! allocations during IK, FK, J, J̇, J_o with μ, dynamics and full computed-torque cycles.

use cpr_model::control::{computed_torque_for_task_setpoint, PdGains, ScrewState, TaskSetpoint};
use cpr_model::dynamics::dynamics_at_screw_state;
use cpr_model::jacobian::{velocity_jacobian, velocity_jacobian_derivative};
use cpr_model::singularity::classify;
use cpr_model::{forward_kinematics, inverse_kinematics, RobotModel};
use nalgebra::Vector3;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn control_path_allocates_nothing() {
    let model = RobotModel::prototype();
    let gains = PdGains::paper();
    let limit = Vector3::repeat(1.0);
    let measured = ScrewState {
        angle: Vector3::new(1.0, -2.0, 0.5),
        rate: Vector3::new(10.0, 5.0, -3.0),
    };
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut checksum = 0.0;
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        let setpoint = TaskSetpoint {
            position: Vector3::new(0.01 * t.sin(), 0.01 * t.cos(), -0.12),
            velocity: Vector3::new(0.01, -0.02, 0.05),
            acceleration: Vector3::new(0.1, 0.2, -0.3),
        };
        let c = inverse_kinematics(&model, &setpoint.position).unwrap();
        let fk = forward_kinematics(&model, &c.nut_displacements).unwrap();
        let j = velocity_jacobian(&model, &fk).unwrap();
        let jdot = velocity_jacobian_derivative(&model, &fk, &j, &setpoint.velocity);
        let report = classify(&model, &fk, 1e-6);
        let dynamics = dynamics_at_screw_state(&model, &measured.angle, &measured.rate).unwrap();
        let out = computed_torque_for_task_setpoint(&model, &measured, &setpoint, &gains, &limit)
            .unwrap();
        checksum +=
            out.torque.sum() + jdot.norm() + report.conditioning_index + dynamics.mass[(0, 0)];
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(checksum.is_finite());
    assert_eq!(after - before, 0, "heap allocations on the control path");
}
