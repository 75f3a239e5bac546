//! `cpr-supervisor [--ros-args ...]`: the safety supervisor, a thin shell over
//! `cpr_cores::supervisor::SupervisorCore` (the checks and the latch are documented and
//! tested there): freshness of /cpr/joint_states, /cpr/controller_state,
//! /cpr/platform_position and /cpr/status, the force through Jᵀ, the depth, the tracking
//! error and /diagnostics; a trip publishes /cpr/estop true (reliable, transient local);
//! `~/reset` refuses while a cause persists, else publishes false and re-arms the controller
//! and the drive. /diagnostics is aggregated into /diagnostics_agg. The recorder and the
//! launcher never trip it (WARN at most): a lost bag must not stop compressions.

use cpr_cores::messages::{self, joint_measurement, position_error};
use cpr_cores::robot::{robot_model, robot_parameter_declarations};
use cpr_cores::supervisor::{EstopReaction, SupervisorCore, SupervisorParams};
use cpr_cores::vocabulary::{Mode, Phase};
use cpr_msgs::std_srvs::{SetBool, Trigger, TriggerResponse};
use cpr_msgs::{diagnostic_msgs::DiagnosticArray, geometry_msgs::PointStamped};
use cpr_msgs::{sensor_msgs::JointState, std_msgs::Bool, ControllerState, CprStatus};
use cpr_ros::{shutdown_signal, EstopInput, EstopVotes, NodeShell, StartupError, TopicRole, Wire};
use futures::StreamExt;
use rearm::answer_reset;
use std::sync::Arc;
use std::time::Duration;

mod rearm;

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut shell = NodeShell::<SupervisorParams>::start(
        "cpr-supervisor",
        "cpr_supervisor",
        robot_parameter_declarations(),
    );
    let model = match robot_model(|name| shell.value_f64(name)) {
        Ok(m) => m,
        Err(e) => shell.bad_input(e),
    };
    let core = SupervisorCore::new(
        model,
        shell.params.clone(),
        &shell.node.identity.name.clone(),
    );
    let result = run(&mut shell, core).await;
    shell.finish(result)
}

async fn run(
    shell: &mut NodeShell<SupervisorParams>,
    mut core: SupervisorCore,
) -> Result<(), StartupError> {
    let node = &mut shell.node;
    let joint_states = node.subscription::<JointState>("joint_states", TopicRole::Sensor)?;
    let controller = node.subscription::<ControllerState>("controller_state", TopicRole::Stream)?;
    let positions = node.subscription::<PointStamped>("platform_position", TopicRole::Stream)?;
    let status = node.subscription::<CprStatus>("status", TopicRole::Latched)?;
    let diagnostics_in = node.subscription::<DiagnosticArray>("/diagnostics", TopicRole::Event)?;
    let estop_in = EstopInput::new(node, "estop")?;
    let estop = node.publisher::<Bool>("estop", TopicRole::Latched)?;
    let aggregate_out = node.publisher::<DiagnosticArray>("/diagnostics_agg", TopicRole::Event)?;
    let reset = node.service::<Trigger>("~/reset")?;
    let p = core.params().clone();
    let controller_reset = Arc::new(node.client::<Trigger>(&p.controller_reset_service)?);
    let bridge_enable = Arc::new(node.client::<SetBool>(&p.bridge_enable_service)?);
    shell.log.info(&format!(
        "{} up: freshness {:?} s, max force {} N, max depth {} + {} mm, max tracking error {} mm",
        shell.node.fully_qualified_name(),
        p.limits().freshness,
        p.max_force,
        p.max_depth * 1e3,
        p.depth_margin * 1e3,
        p.max_tracking_error * 1e3,
    ));
    let (log, clock) = (shell.log.clone(), shell.clock.clone());
    let mut votes = EstopVotes::default();
    let (js, cs, pos, st, diag) = (
        joint_states.async_stream(),
        controller.async_stream(),
        positions.async_stream(),
        status.async_stream(),
        diagnostics_in.async_stream(),
    );
    let (estop_stream, reset_stream, shutdown) = (
        estop_in.stream(),
        reset.receive_request_stream(),
        shutdown_signal(),
    );
    tokio::pin!(js, cs, pos, st, diag, estop_stream, reset_stream, shutdown);
    let mut checks = tokio::time::interval(Duration::from_secs_f64(1.0 / p.check_rate_hz));
    checks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut report = tokio::time::interval(Duration::from_secs_f64(1.0 / p.aggregate_rate_hz));
    loop {
        let mut publish_report = false;
        tokio::select! {
            biased;
            _ = &mut shutdown => { log.info("shutting down"); return Ok(()); }
            Some(Ok((state, _))) = js.next() => {
                if let Ok(m) = joint_measurement(&state, clock.time_of(&state.header.stamp)) {
                    core.joint_state(clock.now(), &m);
                }
            }
            Some(Ok((state, _))) = cs.next() => core.controller_state(clock.now(), position_error(&state)),
            Some(Ok((p, _))) = pos.next() => core.platform_position(clock.now(), p.point.z),
            Some(Ok((s, _))) = st.next() => core.status(clock.now(), Phase::parse(&s.phase), Mode::parse(&s.mode)),
            Some(Ok((array, _))) = diag.next() => {
                for s in &array.status {
                    core.diagnostic(clock.now(), &s.name, s.level, &s.message);
                }
            }
            Some(sample) = estop_stream.next() => {
                if votes.observe(sample) && core.estop_heard(votes.asserted(), sample.asserted) == EstopReaction::Reassert {
                    // Someone else released it while we are tripped: latched means latched.
                    let _ = estop.publish(Bool { data: true });
                    log.warn("e-stop released by another node while the supervisor is tripped: asserted again (use ~/reset)");
                }
            }
            Some(Ok((id, _))) = reset_stream.next() => {
                let (success, message) = answer_reset(&mut core, clock.now(), &estop, &controller_reset, &bridge_enable, &log);
                if success { log.info(&message) } else { log.warn(&message) }
                let _ = reset.async_send_response(id, Wire(TriggerResponse { success, message })).await;
                publish_report = true;
            }
            Some(change) = shell.changes.recv() => {
                if shell.apply(&change) {
                    core.set_params(shell.params.clone());
                    shell.log_change(&change, "");
                }
            }
            _ = report.tick() => {
                estop_in.prune(&shell.node, &mut votes);
                core.estop_heard(votes.asserted(), votes.asserted());
                publish_report = true;
            }
            // Last: messages that queued up while this process was not scheduled are taken in
            // before the next check.
            _ = checks.tick() => {
                if let Some(trip) = core.step(clock.now()) {
                    let _ = estop.publish(Bool { data: true });
                    log.error(&format!("e-stop tripped: {}; latched until ~/reset", trip.reason()));
                    publish_report = true;
                }
            }
        }
        if publish_report {
            let r = core.report(clock.now());
            shell
                .diagnostics
                .publish(&[messages::supervisor_status(&r)]);
            let _ = aggregate_out.publish(messages::aggregate(&r, clock.stamp(clock.now())));
        }
    }
}
