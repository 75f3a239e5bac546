//! The bridge's managed-node interface, as rclcpp_lifecycle serves it: the services
//! `~/change_state`, `~/get_state`, `~/get_available_states`, `~/get_available_transitions`,
//! `~/get_transition_graph` and the topic `~/transition_event` (reliable, volatile, keep
//! last 10: rmw's default profile, as rcl_lifecycle publishes it). The state machine and
//! what each transition asks of the drive are the pure `cpr_cores::bridge::lifecycle`; this
//! shell applies the demands to [`Shared`]'s flags, feeds the callbacks what the serial
//! thread reports and answers `change_state` when the transition is done.

use crate::shared::{lock, Shared};
use cpr_cores::bridge::lifecycle::{
    available_from, Callback, CallbackResult, DriveDemand, Lifecycle, Note, Observation, Progress,
    State, Step, Transition, Work, TRANSITIONS,
};
use cpr_msgs::lifecycle_msgs as msg;
use cpr_ros::node::ServiceServer;
use cpr_ros::{Logger, RosNode, StartupError, TopicRole, Wire};
use dct0040_protocol::StatusBits;
use ros2_client::{Publisher, RmwRequestId};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The services and the event topic.
pub struct LifecycleEndpoints {
    pub change_state: ServiceServer<msg::ChangeState>,
    pub get_state: ServiceServer<msg::GetState>,
    pub get_available_states: ServiceServer<msg::GetAvailableStates>,
    pub get_available_transitions: ServiceServer<msg::GetAvailableTransitions>,
    pub get_transition_graph: ServiceServer<msg::GetAvailableTransitions>,
    events: Publisher<msg::TransitionEvent>,
}

impl LifecycleEndpoints {
    pub fn new(node: &mut RosNode) -> Result<Self, StartupError> {
        Ok(LifecycleEndpoints {
            change_state: node.service::<msg::ChangeState>("~/change_state")?,
            get_state: node.service::<msg::GetState>("~/get_state")?,
            get_available_states: node
                .service::<msg::GetAvailableStates>("~/get_available_states")?,
            get_available_transitions: node
                .service::<msg::GetAvailableTransitions>("~/get_available_transitions")?,
            get_transition_graph: node
                .service::<msg::GetAvailableTransitions>("~/get_transition_graph")?,
            events: node
                .publisher::<msg::TransitionEvent>("~/transition_event", TopicRole::Event)?,
        })
    }
}

fn state_msg(s: State) -> msg::State {
    msg::State::new(s.id(), s.label())
}

fn description(t: &Transition) -> msg::TransitionDescription {
    msg::TransitionDescription {
        transition: msg::Transition::new(t.id, t.label),
        start_state: state_msg(t.start),
        goal_state: state_msg(t.goal),
    }
}

/// The transitions leaving `state` (`get_available_transitions`).
pub fn available_transitions(state: State) -> msg::GetAvailableTransitionsResponse {
    msg::GetAvailableTransitionsResponse {
        available_transitions: available_from(state).map(description).collect(),
    }
}

/// The whole graph (`get_transition_graph`).
pub fn transition_graph() -> msg::GetAvailableTransitionsResponse {
    msg::GetAvailableTransitionsResponse {
        available_transitions: TRANSITIONS.iter().map(description).collect(),
    }
}

/// Every state (`get_available_states`).
pub fn available_states() -> msg::GetAvailableStatesResponse {
    msg::GetAvailableStatesResponse {
        available_states: State::ALL.into_iter().map(state_msg).collect(),
    }
}

/// The event of a step, stamped now (wall clock, ns).
pub fn event(step: &Step) -> msg::TransitionEvent {
    let t = step.transition;
    msg::TransitionEvent {
        timestamp: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
            .unwrap_or(0),
        transition: msg::Transition::new(t.id, t.label),
        start_state: state_msg(t.start),
        goal_state: state_msg(t.goal),
    }
}

/// A running transition and the request that waits for its end.
struct Running {
    work: Work,
    request: Option<RmwRequestId>,
    /// The torque generation in force since the demand withdrew torque.
    generation: u64,
    /// The result of the requested transition's callback, once known (errorprocessing's
    /// own result does not change what the request is answered).
    outcome: Option<CallbackResult>,
}

/// The machine, the running callback and the flags it drives.
pub struct LifecycleShell {
    machine: Lifecycle,
    running: Option<Running>,
    epoch: Instant,
    timeout_s: f64,
    log: Logger,
}

impl LifecycleShell {
    /// A machine in unconfigured; with `managed` false it walks itself to active at once
    /// (the events are published, the drive is not waited on: the serial thread opens the
    /// port and enables the drive as it comes up, as before the lifecycle existed).
    pub fn start(
        managed: bool,
        timeout: Duration,
        shared: &Shared,
        endpoints: &LifecycleEndpoints,
        log: Logger,
    ) -> Self {
        let mut shell = LifecycleShell {
            machine: Lifecycle::default(),
            running: None,
            epoch: Instant::now(),
            timeout_s: timeout.as_secs_f64(),
            log,
        };
        if !managed {
            for id in [
                msg::Transition::TRANSITION_CONFIGURE,
                msg::Transition::TRANSITION_ACTIVATE,
            ] {
                if let Ok(step) = shell.machine.request(id, "") {
                    let _ = endpoints.events.publish(event(&step));
                }
                if let Some(step) = shell.machine.finish(CallbackResult::Success) {
                    let _ = endpoints.events.publish(event(&step));
                }
            }
            shared
                .control
                .apply_demand(DriveDemand::of(shell.machine.state()));
        }
        shared.control.set_lifecycle_state(shell.machine.state());
        shell
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.machine.state()
    }

    fn now(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    /// A `change_state` request: refused at once (success false, no event), or the
    /// transition starts and is answered when its callback ends ([`LifecycleShell::poll`]).
    pub fn change_state(
        &mut self,
        id: RmwRequestId,
        request: &msg::ChangeStateRequest,
        shared: &Shared,
        endpoints: &LifecycleEndpoints,
    ) {
        let t = &request.transition;
        match self.machine.request(t.id, &t.label) {
            Err(why) => {
                self.log.warn(&format!(
                    "change_state {} '{}' refused: {why}",
                    t.id, t.label
                ));
                let _ = endpoints
                    .change_state
                    .send_response(id, Wire(msg::ChangeStateResponse { success: false }));
            }
            Ok(step) => {
                self.log.info(&format!(
                    "lifecycle: {} ({} → {})",
                    step.transition.label,
                    step.transition.start.label(),
                    step.transition.goal.label()
                ));
                self.step(step, Some(id), None, shared, endpoints);
            }
        }
    }

    /// Takes a step: publishes its event, applies the new state's demand and starts its
    /// callback (or answers the waiting request in a primary state).
    fn step(
        &mut self,
        step: Step,
        request: Option<RmwRequestId>,
        outcome: Option<CallbackResult>,
        shared: &Shared,
        endpoints: &LifecycleEndpoints,
    ) {
        let _ = endpoints.events.publish(event(&step));
        shared.control.set_lifecycle_state(self.machine.state());
        match step.callback {
            Some(callback) => {
                let work = Work::new(callback, self.now(), self.timeout_s);
                if callback == Callback::Activate
                    && !shared.control.estop_active.load(Ordering::Acquire)
                {
                    // Activate enables the drive as `~/enable true` does: it clears a
                    // released e-stop latch and the drive's recoverable faults.
                    let control = &shared.control;
                    control.estop_latched.store(false, Ordering::Release);
                    control.reset_generation.fetch_add(1, Ordering::AcqRel);
                    control.enable_requested.store(true, Ordering::Release);
                }
                let generation = shared.control.apply_demand(work.initial_demand());
                self.running = Some(Running {
                    work,
                    request,
                    generation,
                    outcome,
                });
            }
            None => {
                shared
                    .control
                    .apply_demand(DriveDemand::of(self.machine.state()));
                if let Some(id) = request {
                    // As rclcpp: success only when the requested transition's callback
                    // succeeded.
                    let success = outcome == Some(CallbackResult::Success);
                    let _ = endpoints
                        .change_state
                        .send_response(id, Wire(msg::ChangeStateResponse { success }));
                }
            }
        }
    }

    /// Advances the running callback with what the serial thread reports now.
    pub fn poll(&mut self, shared: &Shared, endpoints: &LifecycleEndpoints) {
        let Some(running) = self.running.as_mut() else {
            return;
        };
        let r = *lock(&shared.report);
        let seen = Observation {
            port_open: r.connected,
            watchdog_configured: r.configured,
            drive_enabled: r
                .drive_status
                .map(|s| StatusBits(s).contains(StatusBits::ENABLED)),
            zero_torque_sent: r.torque_generation_sent >= running.generation,
            estop: shared.control.estop_active.load(Ordering::Acquire),
        };
        let now = self.epoch.elapsed().as_secs_f64();
        match running.work.poll(now, &seen) {
            Progress::Working(demand) => {
                running.generation = shared.control.apply_demand(demand);
            }
            Progress::Done(result, note) => {
                let callback = running.work.callback;
                let request = running.request;
                let outcome = running.outcome.or(Some(result));
                self.running = None;
                let text = format!(
                    "lifecycle: {callback:?} {}{}",
                    match result {
                        CallbackResult::Success => "done",
                        CallbackResult::Failure => "failed",
                        CallbackResult::Error => "error",
                    },
                    note.map(|n| format!(": {}", describe(n, shared)))
                        .unwrap_or_default()
                );
                if result == CallbackResult::Success && note.is_none() {
                    self.log.info(&text);
                } else {
                    self.log.warn(&text);
                }
                if let Some(step) = self.machine.finish(result) {
                    self.step(step, request, outcome, shared, endpoints);
                }
            }
        }
    }
}

/// A note with what the serial thread last said about the port (its open error).
fn describe(note: Note, shared: &Shared) -> String {
    let last = lock(&shared.last_error).clone();
    match note {
        Note::PortNotOpen | Note::NoWatchdogAck | Note::NotEnabled if !last.is_empty() => {
            format!("{note} ({last})")
        }
        _ => note.to_string(),
    }
}

/// The answer of `get_state`.
pub fn get_state(state: State) -> msg::GetStateResponse {
    msg::GetStateResponse {
        current_state: state_msg(state),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_graph_and_the_states_are_served_with_rcl_labels() {
        let graph = transition_graph().available_transitions;
        assert_eq!(graph.len(), 25);
        let configure = &graph[0];
        assert_eq!(
            (
                configure.transition.id,
                configure.transition.label.as_str(),
                configure.start_state.label.as_str(),
                configure.goal_state.label.as_str()
            ),
            (1, "configure", "unconfigured", "configuring")
        );
        let from_inactive: Vec<(u8, String)> = available_transitions(State::Inactive)
            .available_transitions
            .into_iter()
            .map(|d| (d.transition.id, d.transition.label))
            .collect();
        assert_eq!(
            from_inactive,
            [
                (2, "cleanup".to_string()),
                (3, "activate".to_string()),
                (6, "shutdown".to_string())
            ]
        );
        assert_eq!(available_states().available_states.len(), 11);
        assert_eq!(
            get_state(State::Active).current_state,
            msg::State::new(3, "active")
        );
    }
}
