//! The DDS side of the composed form: the node `/cpr/cpr_controller`, served from the bridge
//! process beside the bridge's node (the same DDS participant). What it publishes is what
//! `cpr-controller` publishes, built by the same functions (`cpr_cores::messages`): the
//! serial thread's cycles as /cpr/effort_command and /cpr/controller_state, the `control`
//! status on /diagnostics; it takes /cpr/joint_setpoint into the setpoint slot (a setpoint the
//! controller's rule refuses is counted and logged here and never written, so that a flood
//! of bad setpoints cannot displace the valid ones the slot holds for one cycle), serves
//! `~/reset` and the controller's parameters. The e-stop is the bridge node's reading of
//! /cpr/estop (the serial thread gives it to the core every cycle).
//!
//! Latest-value slots: under load this side may publish fewer cycles than the serial thread
//! computed (as a keep-last-1 topic would drop them); the torque path does not wait for it.

use crate::composed::{ComposedShared, Published, PublishedKind, SetpointInput};
use crate::shared::lock;
use cpr_cores::controller::{check_joint_setpoint, ControllerParams};
use cpr_cores::messages;
use cpr_model::RobotModel;
use cpr_msgs::std_msgs::Float64MultiArray;
use cpr_msgs::std_srvs::Trigger;
use cpr_msgs::{ControllerState, JointSetpoint};
use cpr_ros::{NodeShell, RateLimitedLog, StartupError, TopicRole, Wire};
use futures::StreamExt;
use ros2_client::RmwRequestId;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long `~/reset` waits for the serial thread's answer.
const RESET_WAIT: Duration = Duration::from_millis(1000);

struct PendingReset {
    id: RmwRequestId,
    request: u64,
    deadline: Instant,
}

/// Serves the controller node until the future is dropped (the bridge's shutdown).
pub async fn serve(
    shell: &mut NodeShell<ControllerParams>,
    shared: Arc<ComposedShared>,
    model: RobotModel,
) -> Result<(), StartupError> {
    let node = &mut shell.node;
    let setpoints = node.subscription::<JointSetpoint>("joint_setpoint", TopicRole::Stream)?;
    let efforts = node.publisher::<Float64MultiArray>("effort_command", TopicRole::Command)?;
    let states = node.publisher::<ControllerState>("controller_state", TopicRole::Stream)?;
    let reset = node.service::<Trigger>("~/reset")?;
    let p = shell.params.clone();
    shell.log.info(&format!(
        "{} up (composed: in the bridge's serial thread): K_P {}, K_D {}, torque limit {} N·m, load compensation {}",
        shell.node.fully_qualified_name(),
        p.kp,
        p.kd,
        p.torque_limit,
        p.load_compensation
    ));
    let (log, clock) = (shell.log.clone(), shell.clock.clone());
    let (mut fault_log, mut reject_log) = (RateLimitedLog::default(), RateLimitedLog::default());
    let setpoint_stream = setpoints.async_stream();
    let reset_stream = reset.receive_request_stream();
    tokio::pin!(setpoint_stream, reset_stream);
    let mut report = tokio::time::interval(Duration::from_secs(1));
    let mut poll = tokio::time::interval(Duration::from_millis(10));
    poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut seen = 0u64;
    let (mut faults, mut rejected) = (0u64, 0u64);
    // Setpoints refused on this side, before the slot.
    let mut refused_here = 0u64;
    let mut pending: Vec<PendingReset> = Vec::new();
    loop {
        tokio::select! {
            _ = shared.published_ready.notified() => {
                let Some(v) = shared.published.read_newer::<Published>(seen) else { continue };
                seen = v.version;
                let p = v.value;
                let _ = efforts.publish(messages::effort_command(&p.cycle.torque));
                if p.kind == PublishedKind::Measurement {
                    let _ = states.publish(messages::controller_state(&p.cycle, clock.stamp(p.cycle.stamp)));
                }
                if p.faults > faults {
                    faults = p.faults;
                    if let Some(f) = p.cycle.fault {
                        let text = match p.kind {
                            PublishedKind::Estop => "e-stop: zero torque, latched until ~/reset".to_string(),
                            _ => format!("fault: {f}; commanding zero torque"),
                        };
                        fault_log.error(&log, &text);
                    }
                }
                if p.rejected_setpoints > rejected {
                    rejected = p.rejected_setpoints;
                    if let Some(why) = p.last_rejection {
                        reject_log.warn(&log, &why.to_string());
                    }
                }
            }
            Some(Ok((sp, _))) = setpoint_stream.next() => {
                match messages::joint_target(&sp, clock.time_of(&sp.header.stamp)) {
                    Some(target) => match check_joint_setpoint(&model, &target) {
                        Ok(()) => shared.setpoint.write(&SetpointInput { target, arrived: clock.now() }),
                        Err(why) => {
                            refused_here += 1;
                            reject_log.warn(&log, &why.to_string());
                        }
                    },
                    None => {
                        refused_here += 1;
                        reject_log.warn(&log, "rejected a joint setpoint: not three values");
                    }
                }
            }
            Some(Ok((id, _))) = reset_stream.next() => {
                let request = shared.reset_requests.fetch_add(1, Ordering::AcqRel) + 1;
                pending.push(PendingReset { id, request, deadline: Instant::now() + RESET_WAIT });
            }
            _ = poll.tick() => {
                if pending.is_empty() {
                    continue;
                }
                let answer = *lock(&shared.reset_answer);
                let now = Instant::now();
                let mut answered = Vec::new();
                pending.retain(|p| {
                    let result = match answer {
                        Some(a) if a.request >= p.request => a.result,
                        _ if now >= p.deadline => Err("the serial thread did not answer"),
                        _ => return true,
                    };
                    answered.push((p.id, result));
                    false
                });
                for (id, result) in answered {
                    let response = messages::trigger_response(result);
                    log.info(&format!("reset requested: {}", response.message));
                    let _ = reset.async_send_response(id, Wire(response)).await;
                }
            }
            Some(change) = shell.changes.recv() => {
                if shell.apply(&change) {
                    shared.set_params(shell.params.clone());
                    shell.log_change(&change, "");
                }
            }
            _ = report.tick() => {
                let snapshot = lock(&shared.snapshot).clone();
                if let Some(mut core) = snapshot {
                    core.add_rejected_setpoints(refused_here);
                    shell.diagnostics.publish(&[messages::controller_status(&core)]);
                }
            }
        }
    }
}
