//! `cpr-controller [--ros-args ...]`: the computed-torque node, a thin shell over
//! `cpr_cores::controller::ControllerCore` (the rules are documented and tested there):
//! /cpr/joint_states, /cpr/joint_setpoint and /cpr/estop in; /cpr/effort_command and
//! /cpr/controller_state out at the rate joint states arrive; `~/reset` clears a latched
//! e-stop once /cpr/estop is false.

use cpr_cores::controller::{ControlCycle, ControllerCore, ControllerParams};
use cpr_cores::messages;
use cpr_cores::robot::{robot_model, robot_parameter_declarations};
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Float64MultiArray;
use cpr_msgs::std_srvs::Trigger;
use cpr_msgs::{ControllerState, JointSetpoint};
use cpr_ros::qos_audit::guid_text;
use cpr_ros::{
    shutdown_signal, EstopInput, EstopVotes, NodeShell, RateLimitedLog, StartupError, TopicRole,
    Wire,
};
use futures::StreamExt;
use nalgebra::Vector3;
use std::time::Duration;

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut shell = NodeShell::<ControllerParams>::start(
        "cpr-controller",
        "cpr_controller",
        robot_parameter_declarations(),
    );
    let model = match robot_model(|name| shell.value_f64(name)) {
        Ok(m) => m,
        Err(e) => shell.bad_input(e),
    };
    let core = ControllerCore::new(model, shell.params.clone());
    let result = run(&mut shell, core).await;
    shell.finish(result)
}

async fn run(
    shell: &mut NodeShell<ControllerParams>,
    mut core: ControllerCore,
) -> Result<(), StartupError> {
    let node = &mut shell.node;
    let joint_states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let setpoints = node.subscription::<JointSetpoint>("joint_setpoint", TopicRole::Stream)?;
    let estop = EstopInput::new(node, "estop")?;
    let efforts = node.publisher::<Float64MultiArray>("effort_command", TopicRole::Command)?;
    let states = node.publisher::<ControllerState>("controller_state", TopicRole::Stream)?;
    let reset = node.service::<Trigger>("~/reset")?;
    let p = core.params().clone();
    shell.log.info(&format!(
        "{} up: K_P {}, K_D {}, torque limit {} N·m, load compensation {}",
        shell.node.fully_qualified_name(),
        p.kp,
        p.kd,
        p.torque_limit,
        p.load_compensation
    ));
    let (log, clock) = (shell.log.clone(), shell.clock.clone());
    let publish = |cycle: &ControlCycle| {
        let _ = efforts.publish(messages::effort_command(&cycle.torque));
        let _ = states.publish(messages::controller_state(cycle, clock.stamp(cycle.stamp)));
    };
    let mut votes = EstopVotes::default();
    let (mut fault_log, mut reject_log) = (RateLimitedLog::default(), RateLimitedLog::default());
    let state_stream = joint_states.async_stream();
    let setpoint_stream = setpoints.async_stream();
    let estop_stream = estop.stream();
    let reset_stream = reset.receive_request_stream();
    let shutdown = shutdown_signal();
    tokio::pin!(
        state_stream,
        setpoint_stream,
        estop_stream,
        reset_stream,
        shutdown
    );
    let mut watchdog = tokio::time::interval(Duration::from_secs_f64(1.0 / p.rate_hz));
    watchdog.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut report = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            biased;
            Some(sample) = estop_stream.next() => {
                if votes.observe(sample) && core.estop(votes.asserted()) {
                    let _ = efforts.publish(messages::effort_command(&Vector3::zeros()));
                    log.error("e-stop: zero torque, latched until ~/reset");
                }
            }
            Some(Ok((state, _))) = state_stream.next() => {
                let stamp = clock.time_of(&state.header.stamp);
                let cycle = match messages::joint_measurement(&state, stamp) {
                    Ok(m) => core.measurement(clock.now(), &m),
                    Err(why) => { fault_log.error(&log, &format!("bad joint state ({why}): ignored")); continue }
                };
                publish(&cycle);
                if let (true, Some(f)) = (cycle.fault_onset, cycle.fault) {
                    fault_log.error(&log, &format!("fault: {f}; commanding zero torque"));
                }
            }
            Some(Ok((sp, _))) = setpoint_stream.next() => {
                let accepted = messages::joint_target(&sp, clock.time_of(&sp.header.stamp))
                    .map(|target| core.joint_setpoint(clock.now(), &target));
                match accepted {
                    Some(Ok(())) => {}
                    Some(Err(why)) => reject_log.warn(&log, &why.to_string()),
                    None => reject_log.warn(&log, "rejected a joint setpoint: not three values"),
                }
            }
            _ = watchdog.tick() => {
                if let Some(cycle) = core.watchdog(clock.now()) {
                    let _ = efforts.publish(messages::effort_command(&cycle.torque));
                    if let (true, Some(f)) = (cycle.fault_onset, cycle.fault) {
                        fault_log.error(&log, &format!("{f}: commanding zero torque"));
                    }
                }
            }
            Some(Ok((id, _))) = reset_stream.next() => {
                let response = messages::trigger_response(core.reset());
                log.info(&format!("reset requested: {}", response.message));
                let _ = reset.async_send_response(id, Wire(response)).await;
            }
            Some(change) = shell.changes.recv() => {
                if shell.apply(&change) {
                    core.set_params(shell.params.clone());
                    shell.log_change(&change, "");
                }
            }
            _ = report.tick() => {
                for (writer, said) in estop.prune(&shell.node, &mut votes) {
                    log.info(&format!("e-stop writer {} left the graph (it said {said})", guid_text(&writer)));
                }
                core.estop(votes.asserted());
                shell.diagnostics.publish(&[messages::controller_status(&core)]);
            }
            _ = &mut shutdown => {
                let _ = efforts.publish(messages::effort_command(&Vector3::zeros()));
                log.info("shutting down: zero torque sent");
                return Ok(());
            }
        }
    }
}
