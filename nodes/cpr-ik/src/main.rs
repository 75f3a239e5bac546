//! `cpr-ik [--ros-args ...]`: the inverse-kinematics node, a thin shell over
//! `cpr_cores::ik::IkCore` (the rules are documented and tested there):
//! /cpr/task_setpoint → /cpr/joint_setpoint (eq 1–5, the stamp kept: it is the time the
//! setpoint is for; refused setpoints hold the last valid one), and /cpr/joint_states →
//! /cpr/platform_position by FK (frame `cpr_base`, the measurement's stamp).

use cpr_cores::ik::{IkCore, IkParams};
use cpr_cores::messages::{self, screw_values};
use cpr_cores::robot::{robot_model, robot_parameter_declarations};
use cpr_msgs::geometry_msgs::PointStamped;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::{JointSetpoint, TaskSetpoint};
use cpr_ros::{shutdown_signal, NodeShell, RateLimitedLog, StartupError, TopicRole};
use futures::StreamExt;
use nalgebra::Vector3;
use std::time::Duration;

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut shell =
        NodeShell::<IkParams>::start("cpr-ik", "cpr_ik", robot_parameter_declarations());
    let model = match robot_model(|name| shell.value_f64(name)) {
        Ok(m) => m,
        Err(e) => shell.bad_input(e),
    };
    let core = IkCore::new(model, shell.params.clone());
    let result = run(&mut shell, core).await;
    shell.finish(result)
}

async fn run(shell: &mut NodeShell<IkParams>, mut core: IkCore) -> Result<(), StartupError> {
    let node = &mut shell.node;
    let task_setpoints = node.subscription::<TaskSetpoint>("task_setpoint", TopicRole::Stream)?;
    let joint_states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let joint_setpoints = node.publisher::<JointSetpoint>("joint_setpoint", TopicRole::Stream)?;
    let positions = node.publisher::<PointStamped>("platform_position", TopicRole::Stream)?;
    shell.log.info(&format!(
        "{} up (min conditioning index {})",
        shell.node.fully_qualified_name(),
        core.params().min_conditioning_index
    ));
    let log = shell.log.clone();
    let mut reject_log = RateLimitedLog::default();
    let task_stream = task_setpoints.async_stream();
    let state_stream = joint_states.async_stream();
    let shutdown = shutdown_signal();
    tokio::pin!(task_stream, state_stream, shutdown);
    let mut report = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            Some(Ok((task, _))) = task_stream.next() => {
                let outcome = core.task_setpoint(&messages::task_target(&task));
                if let Some(motion) = outcome.motion() {
                    let _ = joint_setpoints.publish(messages::joint_setpoint(task.header, motion));
                }
                if let Some(why) = outcome.rejection() {
                    // A flood of bad setpoints must not become a flood of log lines.
                    reject_log.warn(&log, &format!("rejected task setpoint: {why}; holding the last valid one"));
                }
            }
            Some(Ok((state, _))) = state_stream.next() => {
                let angles = screw_values(&state, &state.position, "position").ok().map(Vector3::from);
                if let Some(p) = angles.and_then(|theta| core.platform_position(&theta)) {
                    let _ = positions.publish(messages::platform_position(&p, state.header.stamp));
                }
            }
            Some(change) = shell.changes.recv() => {
                if shell.apply(&change) {
                    core.set_params(shell.params.clone());
                    shell.log_change(&change, "");
                }
            }
            _ = report.tick() => shell.diagnostics.publish(&[messages::ik_status(&core)]),
            _ = &mut shutdown => return Ok(()),
        }
    }
}
