//! The whole control path of the controller core touches no heap: setpoints in, measurements
//! in (observer, setpoint evaluation, dynamics, computed torque with the load, external force),
//! the watchdog, the e-stop — zero allocations over thousands of cycles, counted by a global
//! allocator. (This is what runs inside the bridge's real-time thread when composed.)

use cpr_cores::controller::{ControllerCore, ControllerParams, JointMeasurement, JointTarget};
use cpr_model::kinematics::inverse_kinematics;
use cpr_model::RobotModel;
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
fn the_controller_core_allocates_nothing_per_cycle() {
    let model = RobotModel::prototype();
    let mut c = ControllerCore::new(model, ControllerParams::default());
    let angle_at = |z: f64| {
        model.screw_angles(
            &inverse_kinematics(&model, &Vector3::new(0.0, 0.0, z))
                .unwrap()
                .nut_displacements,
        )
    };
    let mut checksum = 0.0;
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for k in 0..5000 {
        let t = k as f64 * 1e-3;
        let a = angle_at(-0.125 - 0.01 * (t * 3.0).sin());
        let _ = c.joint_setpoint(
            t,
            &JointTarget {
                stamp: t + 0.002,
                angle: a,
                rate: Vector3::repeat(0.3),
                acceleration: Vector3::repeat(-0.2),
            },
        );
        let cycle = c.measurement(
            t + 0.0005,
            &JointMeasurement {
                stamp: t,
                angle: a + Vector3::repeat(1e-3),
                rate: Vector3::repeat(0.29),
                // Torques that push the nuts down against a load: a chest pushing up, which
                // the chest model identifies (the feed-forward path runs too).
                effort: Some(Vector3::repeat(-0.1 - 0.05 * (t * 3.0).sin())),
            },
        );
        checksum += cycle.torque.sum() + cycle.external_force.z;
        if let Some(w) = c.watchdog(t + 0.0009) {
            checksum += w.torque.sum();
        }
        if k == 4000 {
            assert!(c.chest_model().identified(), "the chest model never ran");
            c.estop(true);
        }
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(checksum.is_finite());
    assert_eq!(after - before, 0, "allocations on the control path");
}
