//! `cpr-ik`: the inverse-kinematics node (DESIGN.md §3, §5, §9).
//!
//! - /cpr/task_setpoint (cpr_msgs/TaskSetpoint) → /cpr/joint_setpoint (cpr_msgs/JointSetpoint):
//!   θ_d = 2π d/p by IK (eq 1–2), θ̇_d = J ṗ/k, θ̈_d = (J p̈ + J̇ ṗ)/k (eq 5). The stamp is kept:
//!   it is the time the setpoint is for. NaN, unreachable, out-of-limit or near-singular
//!   (μ < `min_conditioning_index`) setpoints are rejected: the last valid position is held
//!   (republished with zero rate) and the rejection is reported on /diagnostics.
//! - /cpr/joint_states (sensor_msgs/JointState) → /cpr/platform_position
//!   (geometry_msgs/PointStamped, frame `cpr_base`, the measurement's stamp) by FK.

use cpr_model::control::TaskSetpoint as TaskTarget;
use cpr_model::jacobian::ScrewMotion;
use cpr_model::kinematics::forward_kinematics_from_screw_angles;
use cpr_model::setpoint::check_task_setpoint;
use cpr_model::RobotModel;
use cpr_msgs::geometry_msgs::{Point, PointStamped};
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Header;
use cpr_msgs::{JointSetpoint, TaskSetpoint};
use cpr_params::{ParameterDeclaration, UndeclaredPolicy};
use cpr_ros::joints::{screw_values, SCREW_JOINTS};
use cpr_ros::{
    exit_bad_input, robot_model, robot_parameter_declarations, shutdown_signal, Diagnostics, Level,
    NodeSpec, RosNode, StartupError, Status, TopicRole,
};
use futures::StreamExt;
use nalgebra::Vector3;
use std::time::Duration;

const PROGRAM: &str = "cpr-ik";

fn spec() -> NodeSpec {
    let mut parameters = robot_parameter_declarations();
    parameters.push(
        ParameterDeclaration::new("min_conditioning_index", 0.05)
            .description("setpoints where mu (eq 15) is below this are rejected")
            .float_range(0.0, 1.0, 0.0),
    );
    NodeSpec {
        default_name: "cpr_ik",
        default_namespace: "/cpr",
        parameters,
        undeclared: UndeclaredPolicy::IgnoreFromWildcardBlocks,
    }
}

/// Counters for the diagnostics.
#[derive(Default)]
struct Counters {
    accepted: u64,
    rejected: u64,
    last_rejection: String,
    fk_failures: u64,
    min_conditioning_seen: f64,
}

fn joint_setpoint(header: Header, motion: &ScrewMotion) -> JointSetpoint {
    JointSetpoint {
        header,
        name: SCREW_JOINTS.iter().map(|s| s.to_string()).collect(),
        position: motion.angle.iter().copied().collect(),
        velocity: motion.rate.iter().copied().collect(),
        acceleration: motion.acceleration.iter().copied().collect(),
    }
}

/// Screw angles of a JointState in screw_1..3 order (by name when names are given).
fn screw_angles(state: &JointState) -> Option<Vector3<f64>> {
    screw_values(state, &state.position, "position")
        .ok()
        .map(Vector3::from)
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut node = RosNode::start(spec()).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let model = robot_model(&node).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let result = run(&mut node, &model).await;
    if let Err(e) = result {
        node.logger().error(&e.to_string());
        node.shutdown();
        std::process::exit(1);
    }
    node.shutdown();
}

async fn run(node: &mut RosNode, model: &RobotModel) -> Result<(), StartupError> {
    let log = node.logger();
    let task_setpoints = node.subscription::<TaskSetpoint>("task_setpoint", TopicRole::Stream)?;
    let joint_states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let joint_setpoints = node.publisher::<JointSetpoint>("joint_setpoint", TopicRole::Stream)?;
    let platform_position =
        node.publisher::<PointStamped>("platform_position", TopicRole::Stream)?;
    let diagnostics = Diagnostics::new(node)?;
    let mut changes = node.take_parameter_changes().expect("taken once");
    let mut min_mu = node.parameter_f64("min_conditioning_index").unwrap_or(0.05);
    log.info(&format!(
        "{} up (min conditioning index {min_mu})",
        node.fully_qualified_name()
    ));

    let task_stream = task_setpoints.async_stream();
    let state_stream = joint_states.async_stream();
    tokio::pin!(task_stream, state_stream);
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let mut report = tokio::time::interval(Duration::from_secs(1));
    let mut counters = Counters {
        min_conditioning_seen: 1.0,
        ..Default::default()
    };
    let mut last_valid: Option<ScrewMotion> = None;
    let mut last_log: Option<std::time::Instant> = None;
    loop {
        tokio::select! {
            Some(received) = task_stream.next() => {
                let Ok((task, _)) = received else { continue };
                let target = TaskTarget {
                    position: Vector3::new(task.position.x, task.position.y, task.position.z),
                    velocity: Vector3::new(task.velocity.x, task.velocity.y, task.velocity.z),
                    acceleration: Vector3::new(task.acceleration.x, task.acceleration.y, task.acceleration.z),
                };
                match check_task_setpoint(model, &target, min_mu) {
                    Ok(checked) => {
                        counters.accepted += 1;
                        counters.min_conditioning_seen = counters.min_conditioning_seen.min(checked.conditioning_index);
                        last_valid = Some(checked.motion);
                        let _ = joint_setpoints.publish(joint_setpoint(task.header, &checked.motion));
                    }
                    Err(reason) => {
                        counters.rejected += 1;
                        let text = reason.to_string();
                        // A flood of bad setpoints must not become a flood of log lines
                        // (stderr and /rosout) that starves the control loop: at most 1/s.
                        if text != counters.last_rejection && last_log.is_none_or(|t: std::time::Instant| t.elapsed() >= Duration::from_secs(1)) {
                            log.warn(&format!("rejected task setpoint: {text}; holding the last valid one"));
                            last_log = Some(std::time::Instant::now());
                        }
                        counters.last_rejection = text;
                        if let Some(held) = last_valid.as_mut() {
                            held.rate = Vector3::zeros();
                            held.acceleration = Vector3::zeros();
                            let _ = joint_setpoints.publish(joint_setpoint(task.header, held));
                        }
                    }
                }
            }
            Some(received) = state_stream.next() => {
                let Ok((state, _)) = received else { continue };
                let position = screw_angles(&state).and_then(|theta| forward_kinematics_from_screw_angles(model, &theta).ok());
                match position {
                    Some(c) => {
                        let p = c.platform_position;
                        let _ = platform_position.publish(PointStamped {
                            header: Header { stamp: state.header.stamp, frame_id: "cpr_base".into() },
                            point: Point { x: p.x, y: p.y, z: p.z },
                        });
                    }
                    None => counters.fk_failures += 1,
                }
            }
            Some(change) = changes.recv() => {
                if change.name == "min_conditioning_index" {
                    if let Some(v) = change.value.as_f64() {
                        min_mu = v;
                        log.info(&format!("min conditioning index now {min_mu}"));
                    }
                }
            }
            _ = report.tick() => {
                let level = if counters.rejected > 0 || counters.fk_failures > 0 { Level::Warn } else { Level::Ok };
                let message = if counters.last_rejection.is_empty() { "setpoints accepted".to_string() } else { counters.last_rejection.clone() };
                diagnostics.publish(&[Status::new("setpoints", level, message)
                    .value("accepted", counters.accepted)
                    .value("rejected", counters.rejected)
                    .value("fk_failures", counters.fk_failures)
                    .value("min_conditioning_index_seen", format!("{:.4}", counters.min_conditioning_seen))
                    .value("min_conditioning_index", min_mu)]);
            }
            _ = &mut shutdown => return Ok(()),
        }
    }
}
