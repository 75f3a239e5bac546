//! The cores' inputs and outputs as the ROS messages of the /cpr topics, for the node shells
//! and the lock-step simulation alike (so both publish, and record, the same messages).
//! Times: node time in seconds on the core side; the caller converts message stamps
//! (`builtin_interfaces/Time`) with its clock.
//!
//! The robot's joints on /cpr/joint_states are `screw_1`, `screw_2`, `screw_3`: the screw
//! angles θ_i of eq 2, in limb order.

use crate::controller::{ControlCycle, ControllerCore, JointMeasurement, JointTarget};
use crate::ik::IkCore;
use crate::supervisor::aggregate::level_name;
use crate::supervisor::SupervisorReport;
use crate::trajectory::core::TrajectoryDiagnostic;
use crate::trajectory::Setpoint;
use cpr_model::jacobian::ScrewMotion;
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use cpr_msgs::diagnostics::{Level, Status};
use cpr_msgs::geometry_msgs::{Point, PointStamped, Vector3 as MsgVector3};
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use cpr_msgs::std_srvs::TriggerResponse;
use cpr_msgs::{ControllerState, CprStatus, JointSetpoint, TaskSetpoint};
use nalgebra::Vector3;

/// The frame of every task-space message.
pub const BASE_FRAME: &str = "cpr_base";

/// Joint names of the three screws, in limb order i = 0, 1, 2.
pub const SCREW_JOINTS: [&str; 3] = ["screw_1", "screw_2", "screw_3"];

/// One array of `state` (`values` is its position, velocity or effort; `what` names it in
/// errors) in screw_1..3 order: by name when the message names as many joints as the array
/// has values, else by index. Errors say which joint is missing, how many entries there
/// are, or that a value is not finite.
pub fn screw_values(state: &JointState, values: &[f64], what: &str) -> Result<[f64; 3], String> {
    let by_name = state.name.len() == values.len();
    let mut out = [0.0; 3];
    for (i, wanted) in SCREW_JOINTS.iter().enumerate() {
        let index = if by_name {
            state
                .name
                .iter()
                .position(|n| n == wanted)
                .ok_or_else(|| format!("joint state has no joint {wanted}"))?
        } else {
            i
        };
        out[i] = *values
            .get(index)
            .ok_or_else(|| format!("joint state {what} has {} entries", values.len()))?;
    }
    if out.iter().all(|v| v.is_finite()) {
        Ok(out)
    } else {
        Err(format!("joint state {what} is not finite"))
    }
}

fn v3(v: &Vector3<f64>) -> Vec<f64> {
    v.iter().copied().collect()
}

fn three(values: &[f64]) -> Option<Vector3<f64>> {
    (values.len() == 3).then(|| Vector3::new(values[0], values[1], values[2]))
}

/// A /cpr/joint_states message as the controller's input; `stamp` is its header stamp in node
/// time. Errors name the missing joint or the wrong array.
pub fn joint_measurement(state: &JointState, stamp: f64) -> Result<JointMeasurement, String> {
    let pick = |values: &[f64], what: &str| screw_values(state, values, what).map(Vector3::from);
    Ok(JointMeasurement {
        stamp,
        angle: pick(&state.position, "position")?,
        rate: pick(&state.velocity, "velocity")?,
        effort: if state.effort.len() >= 3 {
            Some(pick(&state.effort, "effort")?)
        } else {
            None
        },
    })
}

/// A /cpr/joint_states message from a drive sample (angles rad, rates rad/s, torques N·m).
pub fn joint_state(
    stamp: Time,
    position: &[f64; 3],
    velocity: &[f64; 3],
    effort: &[f64; 3],
) -> JointState {
    JointState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        name: SCREW_JOINTS.iter().map(|n| n.to_string()).collect(),
        position: position.to_vec(),
        velocity: velocity.to_vec(),
        effort: effort.to_vec(),
    }
}

/// /cpr/effort_command: three torques (N·m), as ros2_control's effort controllers publish.
pub fn effort_command(torque: &Vector3<f64>) -> Float64MultiArray {
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: "screw".into(),
                size: 3,
                stride: 3,
            }],
            data_offset: 0,
        },
        data: v3(torque),
    }
}

/// /cpr/controller_state of one cycle, stamped with the measurement's stamp.
pub fn controller_state(cycle: &ControlCycle, stamp: Time) -> ControllerState {
    let o = &cycle.output;
    ControllerState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        position_error: v3(&o.position_error),
        velocity_error: v3(&o.velocity_error),
        feedforward_effort: v3(&o.feedforward),
        feedback_effort: v3(&o.feedback),
        commanded_effort: v3(&cycle.torque),
        saturated: o.saturated.to_vec(),
        fault: cycle.fault.is_some(),
        fault_reason: cycle.fault.map(|f| f.to_string()).unwrap_or_default(),
        measurement_age: cycle.measurement_age,
        disturbance_effort: v3(&cycle.load),
        external_force: MsgVector3 {
            x: cycle.external_force.x,
            y: cycle.external_force.y,
            z: cycle.external_force.z,
        },
    }
}

/// The position errors θ_d − θ of a /cpr/controller_state (for the supervisor).
pub fn position_error(state: &ControllerState) -> Option<Vector3<f64>> {
    three(&state.position_error)
}

/// A /cpr/joint_setpoint as the controller's input (`stamp`: its header stamp in node time);
/// None when an array does not have three values.
pub fn joint_target(setpoint: &JointSetpoint, stamp: f64) -> Option<JointTarget> {
    Some(JointTarget {
        stamp,
        angle: three(&setpoint.position)?,
        rate: three(&setpoint.velocity)?,
        acceleration: three(&setpoint.acceleration)?,
    })
}

/// /cpr/joint_setpoint of a joint motion, keeping the task setpoint's header.
pub fn joint_setpoint(header: Header, motion: &ScrewMotion) -> JointSetpoint {
    JointSetpoint {
        header,
        name: SCREW_JOINTS.iter().map(|s| s.to_string()).collect(),
        position: v3(&motion.angle),
        velocity: v3(&motion.rate),
        acceleration: v3(&motion.acceleration),
    }
}

/// /cpr/task_setpoint of a trajectory setpoint, stamped with the time it is for.
pub fn task_setpoint(setpoint: &Setpoint, stamp: Time) -> TaskSetpoint {
    let s = &setpoint.sample;
    TaskSetpoint {
        header: Header {
            stamp,
            frame_id: BASE_FRAME.into(),
        },
        position: Point::new(s.position.x, s.position.y, s.position.z),
        velocity: MsgVector3::new(s.velocity.x, s.velocity.y, s.velocity.z),
        acceleration: MsgVector3::new(s.acceleration.x, s.acceleration.y, s.acceleration.z),
        seq: setpoint.seq,
        phase: setpoint.phase.name().into(),
    }
}

/// A /cpr/task_setpoint as the IK's input.
pub fn task_target(message: &TaskSetpoint) -> cpr_model::control::TaskSetpoint {
    let (p, v, a) = (&message.position, &message.velocity, &message.acceleration);
    cpr_model::control::TaskSetpoint {
        position: Vector3::new(p.x, p.y, p.z),
        velocity: Vector3::new(v.x, v.y, v.z),
        acceleration: Vector3::new(a.x, a.y, a.z),
    }
}

/// /cpr/platform_position (FK of the measured joints, the measurement's stamp).
pub fn platform_position(p: &Vector3<f64>, stamp: Time) -> PointStamped {
    PointStamped {
        header: Header {
            stamp,
            frame_id: BASE_FRAME.into(),
        },
        point: Point {
            x: p.x,
            y: p.y,
            z: p.z,
        },
    }
}

/// /cpr/status.
pub fn cpr_status(s: &crate::trajectory::Status, stamp: Time) -> CprStatus {
    CprStatus {
        header: Header {
            stamp,
            frame_id: BASE_FRAME.into(),
        },
        mode: s.mode.clone(),
        phase: s.phase.into(),
        compressions_done: s.compressions_done,
        rate_per_min: s.rate_per_min,
        depth_m: s.depth_m,
        set_rate_per_min: s.set_rate_per_min,
        set_depth_m: s.set_depth_m,
        next_pause_in_s: s.next_pause_in_s,
        compressions_until_pause: s.compressions_until_pause,
        estop: s.estop,
    }
}

/// The controller's `control` status on /diagnostics.
pub fn controller_status(core: &ControllerCore) -> Status {
    let (level, message) = match core.fault() {
        Some(f) => (Level::Error, f.to_string()),
        None if !core.has_measurements() => (Level::Warn, "waiting for joint states".into()),
        None => (Level::Ok, "tracking".into()),
    };
    let c = core.counters();
    let status = Status::new("control", level, message)
        .value("cycles", c.cycles)
        .value("faults", c.faults)
        .value("saturated_cycles", c.saturated_cycles)
        .value("holds", c.holds)
        .value("rejected_setpoints", c.rejected_setpoints)
        .value("estop_latched", core.estop_latched())
        .value(
            "external_force_z",
            format!("{:.1}", core.external_force().z),
        );
    // The identified chest (crate::load_model), recorded with /diagnostics.
    let chest = core.chest_model();
    let status = status.value("chest_model_identified", chest.identified());
    match chest.estimate() {
        Some(e) => status
            .value("chest_contact_samples", e.samples)
            .value("chest_contact_top_z", format!("{:.4}", e.contact_top_z))
            .value(
                "chest_contact_bottom_z",
                format!("{:.4}", e.contact_bottom_z),
            )
            .value("chest_force_at_bottom", format!("{:.1}", e.force_at_bottom))
            .value(
                "chest_stiffness_at_bottom",
                format!("{:.0}", e.stiffness_at_bottom),
            )
            .value(
                "chest_prediction_error_rms",
                format!("{:.2}", e.prediction_error_rms),
            ),
        None => status,
    }
}

/// The IK's `setpoints` status on /diagnostics.
pub fn ik_status(core: &IkCore) -> Status {
    let c = core.counters();
    let level = if c.rejected > 0 || c.fk_failures > 0 {
        Level::Warn
    } else {
        Level::Ok
    };
    let message = c
        .last_rejection
        .map_or_else(|| "setpoints accepted".to_string(), |r| r.to_string());
    Status::new("setpoints", level, message)
        .value("accepted", c.accepted)
        .value("rejected", c.rejected)
        .value("fk_failures", c.fk_failures)
        .value(
            "min_conditioning_index_seen",
            format!("{:.4}", c.min_conditioning_seen),
        )
        .value(
            "min_conditioning_index",
            core.params().min_conditioning_index,
        )
}

/// The trajectory's `trajectory` status on /diagnostics.
pub fn trajectory_status(d: &TrajectoryDiagnostic) -> Status {
    let s = &d.status;
    Status::new("trajectory", Level::from_byte(d.level), d.message.clone())
        .value("phase", s.phase)
        .value("mode", &s.mode)
        .value("compressions_done", s.compressions_done)
        .value("stop_reason", s.stop_reason.clone().unwrap_or_default())
        .value("teleop_rejected", d.teleop_rejected)
}

fn optional(v: Option<f64>, scale: f64, digits: usize) -> String {
    v.map(|v| format!("{:.*}", digits, v * scale))
        .unwrap_or_else(|| "n/a".into())
}

/// The supervisor's own `supervisor` status on /diagnostics.
pub fn supervisor_status(r: &SupervisorReport) -> Status {
    let ages = r.ages.map(|a| optional(a, 1e3, 1).replace("n/a", "never"));
    Status::new("supervisor", Level::from_byte(r.level), r.message.clone())
        .value("tripped", r.tripped)
        .value("causes_now", r.causes_now.join("; "))
        .value("force_estimate_n", optional(r.force, 1.0, 1))
        .value("force_peak_n", optional(r.force_peak, 1.0, 1))
        .value(
            "tracking_error_mm",
            format!("{:.3}", r.tracking_error * 1e3),
        )
        .value(
            "tracking_error_peak_mm",
            format!("{:.3}", r.tracking_error_peak * 1e3),
        )
        .value("depth_mm", optional(r.depth, 1e3, 1))
        .value("joint_states_age_ms", &ages[0])
        .value("controller_state_age_ms", &ages[1])
        .value("platform_position_age_ms", &ages[2])
        .value("status_age_ms", &ages[3])
}

/// /diagnostics_agg of a supervisor report: `/cpr` overall, then `/cpr/<node>` each.
pub fn aggregate(r: &SupervisorReport, stamp: Time) -> DiagnosticArray {
    let summary = &r.aggregate;
    let mut status = vec![DiagnosticStatus {
        level: summary.overall,
        name: "/cpr".into(),
        message: summary.overall_message.clone(),
        hardware_id: "cpr".into(),
        values: summary
            .nodes
            .iter()
            .map(|n| KeyValue::new(n.node.clone(), level_name(n.level)))
            .collect(),
    }];
    status.extend(summary.nodes.iter().map(|n| {
        DiagnosticStatus {
            level: n.level,
            name: format!("/cpr/{}", n.node),
            message: n.message.clone(),
            hardware_id: "cpr".into(),
            values: n
                .components
                .iter()
                .map(|(c, l)| KeyValue::new(c.clone(), level_name(*l)))
                .collect(),
        }
    }));
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status,
    }
}

/// The std_srvs/Trigger answer of a request that succeeded with a message or was refused with
/// a reason (`~/reset` of the controller in either form).
pub fn trigger_response<M: std::fmt::Display, E: std::fmt::Display>(
    result: Result<M, E>,
) -> TriggerResponse {
    let (success, message) = match result {
        Ok(m) => (true, m.to_string()),
        Err(e) => (false, e.to_string()),
    };
    TriggerResponse { success, message }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(names: &[&str], position: &[f64]) -> JointState {
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: position.to_vec(),
            ..JointState::default()
        }
    }

    #[test]
    fn values_follow_the_names_when_given() {
        let s = state(&["screw_3", "screw_1", "screw_2"], &[3.0, 1.0, 2.0]);
        assert_eq!(
            screw_values(&s, &s.position, "position"),
            Ok([1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn values_follow_the_index_without_names() {
        let s = state(&[], &[1.0, 2.0, 3.0]);
        assert_eq!(
            screw_values(&s, &s.position, "position"),
            Ok([1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn missing_short_and_non_finite_are_errors_naming_the_cause() {
        let s = state(&["screw_1", "screw_2", "elbow"], &[1.0, 2.0, 3.0]);
        let e = screw_values(&s, &s.position, "position").unwrap_err();
        assert!(e.contains("screw_3"), "{e}");
        let s = state(&[], &[1.0, 2.0]);
        let e = screw_values(&s, &s.position, "position").unwrap_err();
        assert!(e.contains("position has 2 entries"), "{e}");
        let s = state(&[], &[1.0, f64::NAN, 3.0]);
        let e = screw_values(&s, &s.position, "velocity").unwrap_err();
        assert!(e.contains("velocity is not finite"), "{e}");
    }
}
