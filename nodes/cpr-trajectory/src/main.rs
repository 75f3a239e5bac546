//! `cpr-trajectory [--mode continuous|30:2|15:2|paper-trajectory|idle] [--ros-args ...]`: the
//! trajectory node, a thin shell over `cpr_cores::trajectory::TrajectoryCore` (modes, phases,
//! services, teleop, the loop-lost rule: documented and tested there). `--mode M` is
//! `-p mode:=M`; `--mode paper-trajectory` also sets `auto_start` unless given.

use cpr_cores::messages;
use cpr_cores::robot::{robot_model, robot_parameter_declarations};
use cpr_cores::trajectory::{EventLevel, Request, TrajectoryCore, TrajectoryParams};
use cpr_msgs::cpr::{SetMode, SetModeResponse};
use cpr_msgs::std_srvs::{Trigger, TriggerResponse};
use cpr_msgs::{CprStatus, TaskSetpoint};
use cpr_ros::{shutdown_signal, NodeShell};
use cpr_ros::{StartupError, TopicRole, Wire};
use std::time::Duration;

mod action;
mod arguments;
mod inputs;

use action::CompressServer;
use arguments::{rewrite_arguments, PROGRAM};
use inputs::Inputs;

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let argv = rewrite_arguments(std::env::args().collect());
    let mut shell = NodeShell::<TrajectoryParams>::start_with(
        PROGRAM,
        "cpr_trajectory",
        robot_parameter_declarations(),
        &argv,
    );
    let core = robot_model(|name| shell.value_f64(name))
        .map_err(|e| e.to_string())
        .and_then(|model| TrajectoryCore::new(model, shell.params.clone()));
    let core = match core {
        Ok(core) => core,
        Err(e) => shell.bad_input(e),
    };
    let result = run(&mut shell, core).await;
    shell.finish(result)
}

async fn run(
    shell: &mut NodeShell<TrajectoryParams>,
    mut core: TrajectoryCore,
) -> Result<(), StartupError> {
    let node = &mut shell.node;
    let setpoints = node.publisher::<TaskSetpoint>("task_setpoint", TopicRole::Stream)?;
    let status_out = node.publisher::<CprStatus>("status", TopicRole::Latched)?;
    let mut inputs = Inputs::new(node)?;
    let mut triggers = Vec::new();
    for request in [
        Request::Adjust,
        Request::LockStart,
        Request::Start,
        Request::Pause,
        Request::Resume,
        Request::Stop,
        Request::Reset,
    ] {
        triggers.push((request, node.service::<Trigger>(request.name())?));
    }
    let set_mode = node.service::<SetMode>("set_mode")?;
    let mut compress = CompressServer::new(node)?;
    let p = core.params().clone();
    shell.log.info(&format!(
        "{} up: mode {}, {} /min, {:.1} mm, {} Hz, lookahead {} s",
        shell.node.fully_qualified_name(),
        p.mode,
        p.rate_per_min,
        p.depth * 1e3,
        p.rate_hz,
        p.lookahead
    ));
    let (log, clock) = (shell.log.clone(), shell.clock.clone());
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / p.rate_hz));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = ticker.tick() => {}
            Some(change) = shell.changes.recv() => {
                match core.parameter(clock.now(), &change.name, &change.value) {
                    Ok(m) => shell.log_change(&change, &format!(": {m}")),
                    Err(e) => log.warn(&format!("parameter {} = {} not applied: {e} (the generator keeps its previous value)", change.name, change.value)),
                }
                continue;
            }
            _ = &mut shutdown => { log.info("shutting down"); return Ok(()); }
        }
        let now = clock.now();
        inputs.take_into(&mut core, now, &clock, &shell.node);
        for (request, server) in &triggers {
            while let Ok(Some((id, _))) = server.receive_request() {
                let (success, message) = match core.request(now, *request) {
                    Ok(m) => (true, m),
                    Err(m) => (false, m),
                };
                let _ = server.send_response(id, Wire(TriggerResponse { success, message }));
            }
        }
        while let Ok(Some((id, Wire(req)))) = set_mode.receive_request() {
            let (success, message) = match core.set_mode(now, &req.mode) {
                Ok(m) => (true, m),
                Err(m) => (false, m),
            };
            let _ = set_mode.send_response(id, Wire(SetModeResponse { success, message }));
        }
        compress.serve(now, &clock, &mut core);
        let step = core.step(now);
        let goals = compress.goals.step(now, step.status.as_ref(), &mut core);
        compress.publish(&goals);
        if let Some(sp) = &step.setpoint {
            let _ = setpoints.publish(messages::task_setpoint(sp, clock.stamp(sp.stamp)));
        }
        for (level, text) in step.events.iter().chain(&goals.events) {
            match level {
                EventLevel::Info => log.info(text),
                EventLevel::Warn => log.warn(text),
                EventLevel::Error => log.error(text),
            }
        }
        if let Some(status) = &step.status {
            let _ = status_out.publish(messages::cpr_status(status, clock.stamp(now)));
        }
        if let Some(d) = &step.diagnostic {
            shell.diagnostics.publish(&[messages::trajectory_status(d)]);
        }
    }
}
