//! The bridge as a managed node: the state machine of rclcpp_lifecycle (rcl_lifecycle's
//! default machine, ids of `lifecycle_msgs/msg/State` and `Transition`) and what each
//! transition does to the drive. Pure: no I/O, no clock; times are `f64` seconds passed in.
//!
//! [`Lifecycle`] is the machine: [`Lifecycle::request`] starts a transition asked for by
//! `<node>/change_state` (by id, or by label when one is given), [`Lifecycle::finish`] ends it
//! with the callback's result; each step yields the [`Step`] rclcpp publishes on
//! `<node>/transition_event`. [`Work`] is the bridge's callback of a transition: the
//! [`DriveDemand`] to apply each poll, and when it is done, from what the serial thread
//! reports ([`Observation`]):
//!
//! | transition | demand | done |
//! | --- | --- | --- |
//! | configure | port open, drive disabled | success once the port is open and the drive acknowledged `ConfigureWatchdog`; failure after the timeout (the port closed again) |
//! | activate | port open, enable, zero torque | success once the drive reports enabled (torque flows from then on); failure at once while an e-stop is asserted, or after the timeout (disabled again) |
//! | deactivate | zero torque, then disable | always success (the bridge no longer asks for torque or enable; a drive that does not confirm is named in the note) |
//! | cleanup, shutdown, error processing | zero torque, disable, port closed | success once the port is closed |
//!
//! In every state the e-stop acts as before (`session`): it disables the drive whenever the
//! port is open; in unconfigured and finalized the port is closed and nothing is commanded.

use std::fmt;

/// A state of the machine (`lifecycle_msgs/msg/State` ids and rcl's labels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum State {
    Unknown,
    Unconfigured,
    Inactive,
    Active,
    Finalized,
    Configuring,
    CleaningUp,
    ShuttingDown,
    Activating,
    Deactivating,
    ErrorProcessing,
}

impl State {
    /// Every state, as `get_available_states` lists them.
    pub const ALL: [State; 11] = [
        State::Unknown,
        State::Unconfigured,
        State::Inactive,
        State::Active,
        State::Finalized,
        State::Configuring,
        State::CleaningUp,
        State::ShuttingDown,
        State::Activating,
        State::Deactivating,
        State::ErrorProcessing,
    ];

    /// The id of `lifecycle_msgs/msg/State`.
    pub fn id(self) -> u8 {
        match self {
            State::Unknown => 0,
            State::Unconfigured => 1,
            State::Inactive => 2,
            State::Active => 3,
            State::Finalized => 4,
            State::Configuring => 10,
            State::CleaningUp => 11,
            State::ShuttingDown => 12,
            State::Activating => 13,
            State::Deactivating => 14,
            State::ErrorProcessing => 15,
        }
    }

    /// rcl's label.
    pub fn label(self) -> &'static str {
        match self {
            State::Unknown => "unknown",
            State::Unconfigured => "unconfigured",
            State::Inactive => "inactive",
            State::Active => "active",
            State::Finalized => "finalized",
            State::Configuring => "configuring",
            State::CleaningUp => "cleaningup",
            State::ShuttingDown => "shuttingdown",
            State::Activating => "activating",
            State::Deactivating => "deactivating",
            State::ErrorProcessing => "errorprocessing",
        }
    }

    /// The state of an id.
    pub fn from_id(id: u8) -> Option<State> {
        State::ALL.into_iter().find(|s| s.id() == id)
    }

    /// A primary state (unconfigured, inactive, active, finalized) rather than a transition
    /// state.
    pub fn is_primary(self) -> bool {
        self.id() < 10
    }
}

/// One edge of the machine: a `lifecycle_msgs/msg/Transition` id and label, from `start` to
/// `goal`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    pub id: u8,
    pub label: &'static str,
    pub start: State,
    pub goal: State,
}

const fn t(id: u8, label: &'static str, start: State, goal: State) -> Transition {
    Transition {
        id,
        label,
        start,
        goal,
    }
}

const SUCCESS: &str = "transition_success";
const FAILURE: &str = "transition_failure";
const ERROR: &str = "transition_error";

/// The transition graph of rcl_lifecycle's default machine (`get_transition_graph`), in
/// rcl's order: each request and its three results.
pub const TRANSITIONS: [Transition; 25] = {
    use State::*;
    [
        t(1, "configure", Unconfigured, Configuring),
        t(10, SUCCESS, Configuring, Inactive),
        t(11, FAILURE, Configuring, Unconfigured),
        t(12, ERROR, Configuring, ErrorProcessing),
        t(2, "cleanup", Inactive, CleaningUp),
        t(20, SUCCESS, CleaningUp, Unconfigured),
        t(21, FAILURE, CleaningUp, Inactive),
        t(22, ERROR, CleaningUp, ErrorProcessing),
        t(3, "activate", Inactive, Activating),
        t(30, SUCCESS, Activating, Active),
        t(31, FAILURE, Activating, Inactive),
        t(32, ERROR, Activating, ErrorProcessing),
        t(4, "deactivate", Active, Deactivating),
        t(40, SUCCESS, Deactivating, Inactive),
        t(41, FAILURE, Deactivating, Active),
        t(42, ERROR, Deactivating, ErrorProcessing),
        t(5, "shutdown", Unconfigured, ShuttingDown),
        t(6, "shutdown", Inactive, ShuttingDown),
        t(7, "shutdown", Active, ShuttingDown),
        t(50, SUCCESS, ShuttingDown, Finalized),
        t(51, FAILURE, ShuttingDown, Finalized),
        t(52, ERROR, ShuttingDown, ErrorProcessing),
        t(60, SUCCESS, ErrorProcessing, Unconfigured),
        t(61, FAILURE, ErrorProcessing, Finalized),
        t(62, ERROR, ErrorProcessing, Finalized),
    ]
};

/// The transitions that leave `state` (`get_available_transitions`).
pub fn available_from(state: State) -> impl Iterator<Item = &'static Transition> {
    TRANSITIONS.iter().filter(move |t| t.start == state)
}

/// What a transition callback returned (rclcpp's `CallbackReturn`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CallbackResult {
    Success,
    Failure,
    Error,
}

/// The bridge's callback that a transition state runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Callback {
    Configure,
    Cleanup,
    Activate,
    Deactivate,
    Shutdown,
    /// `on_error`, in errorprocessing.
    Error,
}

impl Callback {
    /// The callback run in a transition state (`None` for a primary state).
    pub fn of(state: State) -> Option<Callback> {
        match state {
            State::Configuring => Some(Callback::Configure),
            State::CleaningUp => Some(Callback::Cleanup),
            State::Activating => Some(Callback::Activate),
            State::Deactivating => Some(Callback::Deactivate),
            State::ShuttingDown => Some(Callback::Shutdown),
            State::ErrorProcessing => Some(Callback::Error),
            _ => None,
        }
    }
}

/// One step of the machine: the transition taken (what `<node>/transition_event` carries)
/// and the callback the new state runs, if it is a transition state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    pub transition: Transition,
    pub callback: Option<Callback>,
}

/// Why `change_state` was refused (its response is `success: false`, no event).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Another transition is still running.
    Busy(State),
    /// No transition with this id (or label) leaves the current state.
    NotAvailable { id: u8, state: State },
    /// Result transitions (ids ≥ 10) are taken by the callbacks, not by a request.
    NotRequestable(u8),
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::Busy(s) => write!(f, "a transition is running (state {})", s.label()),
            Refusal::NotAvailable { id, state } => {
                write!(
                    f,
                    "transition {id} is not available in state {}",
                    state.label()
                )
            }
            Refusal::NotRequestable(id) => write!(
                f,
                "transition {id} is a callback result, not a transition to request"
            ),
        }
    }
}

/// The machine: the current state; starts unconfigured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lifecycle {
    state: State,
}

impl Default for Lifecycle {
    fn default() -> Self {
        Lifecycle {
            state: State::Unconfigured,
        }
    }
}

impl Lifecycle {
    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// Starts the transition `id` (or, with a non-empty `label`, the one of that label
    /// leaving the current state, as rclcpp looks labels up) from the current primary state.
    pub fn request(&mut self, id: u8, label: &str) -> Result<Step, Refusal> {
        if !self.state.is_primary() {
            return Err(Refusal::Busy(self.state));
        }
        let found = if label.is_empty() {
            if id >= 10 {
                return Err(Refusal::NotRequestable(id));
            }
            available_from(self.state).find(|t| t.id == id)
        } else {
            available_from(self.state).find(|t| t.label == label)
        };
        let transition = *found.ok_or(Refusal::NotAvailable {
            id,
            state: self.state,
        })?;
        Ok(self.take(transition))
    }

    /// Ends the running callback with `result`: the result transition (to a primary state,
    /// or to errorprocessing, whose `on_error` then runs). `None` in a primary state.
    pub fn finish(&mut self, result: CallbackResult) -> Option<Step> {
        let label = match result {
            CallbackResult::Success => SUCCESS,
            CallbackResult::Failure => FAILURE,
            CallbackResult::Error => ERROR,
        };
        let transition = *available_from(self.state).find(|t| t.label == label)?;
        Some(self.take(transition))
    }

    fn take(&mut self, transition: Transition) -> Step {
        self.state = transition.goal;
        Step {
            transition,
            callback: Callback::of(transition.goal),
        }
    }
}

/// What the bridge asks of the serial thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriveDemand {
    /// Keep the port open (closed: zero torque and `Disable` first, then close).
    pub port_open: bool,
    /// The drive may be enabled (together with `~/enable` and no e-stop).
    pub enable: bool,
    /// Commanded torques may be sent (otherwise zero torque).
    pub torque: bool,
}

impl DriveDemand {
    /// Port closed, drive disabled, no torque.
    pub const CLOSED: DriveDemand = DriveDemand {
        port_open: false,
        enable: false,
        torque: false,
    };
    /// Port open, drive disabled.
    pub const OPEN: DriveDemand = DriveDemand {
        port_open: true,
        enable: false,
        torque: false,
    };
    /// Drive enabled, zero torque (activating, the first half of deactivating).
    pub const ENABLED_ZERO: DriveDemand = DriveDemand {
        port_open: true,
        enable: true,
        torque: false,
    };
    /// Drive enabled, commanded torques (active).
    pub const RUNNING: DriveDemand = DriveDemand {
        port_open: true,
        enable: true,
        torque: true,
    };

    /// The demand of a primary state.
    pub fn of(state: State) -> DriveDemand {
        match state {
            State::Inactive => DriveDemand::OPEN,
            State::Active => DriveDemand::RUNNING,
            _ => DriveDemand::CLOSED,
        }
    }
}

/// What the serial thread reports, as a callback needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Observation {
    /// The port is open.
    pub port_open: bool,
    /// The drive acknowledged `ConfigureWatchdog` since the port was opened.
    pub watchdog_configured: bool,
    /// The drive's enabled bit, `None` while unknown.
    pub drive_enabled: Option<bool>,
    /// A cycle with zero torque (or none possible: disabled, link down) has gone out since
    /// torque was withdrawn.
    pub zero_torque_sent: bool,
    /// An e-stop is asserted on /cpr/estop now.
    pub estop: bool,
}

/// Why a callback failed, or what a successful one wants said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Note {
    /// The port did not open within the timeout.
    PortNotOpen,
    /// The port opened but the drive did not acknowledge `ConfigureWatchdog`.
    NoWatchdogAck,
    /// An e-stop is asserted: activate refused.
    Estop,
    /// The drive did not report enabled within the timeout.
    NotEnabled,
    /// Deactivated, but the drive did not confirm the disable within the timeout (the
    /// bridge commands zero torque and disable; the drive's watchdog backs it).
    DisableUnconfirmed,
}

impl fmt::Display for Note {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Note::PortNotOpen => "the port did not open",
            Note::NoWatchdogAck => "the drive did not acknowledge the watchdog configuration",
            Note::Estop => "e-stop asserted: publish false on estop first",
            Note::NotEnabled => "the drive did not report enabled",
            Note::DisableUnconfirmed => "the drive did not confirm the disable",
        })
    }
}

/// How a callback stands after a poll.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Still running: apply this demand.
    Working(DriveDemand),
    /// Done with this result (and a note for the log).
    Done(CallbackResult, Option<Note>),
}

/// A running callback: started at `started` (s), given up after `timeout_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Work {
    pub callback: Callback,
    started: f64,
    timeout_s: f64,
    /// Deactivate: zero torque has gone out; now disable.
    torque_withdrawn: bool,
}

impl Work {
    /// The callback `callback`, started at `now`.
    pub fn new(callback: Callback, now: f64, timeout_s: f64) -> Work {
        Work {
            callback,
            started: now,
            timeout_s,
            torque_withdrawn: false,
        }
    }

    /// The demand before the first poll (what the transition state asks at once).
    pub fn initial_demand(&self) -> DriveDemand {
        match self.callback {
            Callback::Configure => DriveDemand::OPEN,
            Callback::Activate | Callback::Deactivate => DriveDemand::ENABLED_ZERO,
            Callback::Cleanup | Callback::Shutdown | Callback::Error => DriveDemand::CLOSED,
        }
    }

    /// One poll at `now` with what the serial thread reports.
    pub fn poll(&mut self, now: f64, seen: &Observation) -> Progress {
        // A NaN time counts as late: never waited on forever.
        let late = (now - self.started)
            .partial_cmp(&self.timeout_s)
            .is_none_or(|o| o != std::cmp::Ordering::Less);
        match self.callback {
            Callback::Configure => {
                if seen.port_open && seen.watchdog_configured {
                    Progress::Done(CallbackResult::Success, None)
                } else if late {
                    let why = if seen.port_open {
                        Note::NoWatchdogAck
                    } else {
                        Note::PortNotOpen
                    };
                    Progress::Done(CallbackResult::Failure, Some(why))
                } else {
                    Progress::Working(DriveDemand::OPEN)
                }
            }
            Callback::Activate => {
                if seen.estop {
                    Progress::Done(CallbackResult::Failure, Some(Note::Estop))
                } else if seen.drive_enabled == Some(true) {
                    Progress::Done(CallbackResult::Success, None)
                } else if late {
                    Progress::Done(CallbackResult::Failure, Some(Note::NotEnabled))
                } else {
                    Progress::Working(DriveDemand::ENABLED_ZERO)
                }
            }
            Callback::Deactivate => {
                // Zero torque first, then disable: the drive never drops an active torque
                // by its disable alone.
                if !self.torque_withdrawn {
                    self.torque_withdrawn = seen.zero_torque_sent
                        || !seen.port_open
                        || seen.drive_enabled == Some(false)
                        || late;
                }
                if !self.torque_withdrawn {
                    return Progress::Working(DriveDemand::ENABLED_ZERO);
                }
                if seen.drive_enabled != Some(true) || !seen.port_open {
                    Progress::Done(CallbackResult::Success, None)
                } else if now - self.started >= 2.0 * self.timeout_s {
                    Progress::Done(CallbackResult::Success, Some(Note::DisableUnconfirmed))
                } else {
                    Progress::Working(DriveDemand::OPEN)
                }
            }
            Callback::Cleanup | Callback::Shutdown | Callback::Error => {
                if !seen.port_open {
                    Progress::Done(CallbackResult::Success, None)
                } else {
                    Progress::Working(DriveDemand::CLOSED)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen() -> Observation {
        Observation {
            port_open: false,
            watchdog_configured: false,
            drive_enabled: None,
            zero_torque_sent: false,
            estop: false,
        }
    }

    fn ids(state: State) -> Vec<u8> {
        available_from(state).map(|t| t.id).collect()
    }

    #[test]
    fn ids_and_labels_are_those_of_lifecycle_msgs_and_rcl() {
        let states: Vec<(u8, &str)> = State::ALL.iter().map(|s| (s.id(), s.label())).collect();
        assert_eq!(
            states,
            [
                (0, "unknown"),
                (1, "unconfigured"),
                (2, "inactive"),
                (3, "active"),
                (4, "finalized"),
                (10, "configuring"),
                (11, "cleaningup"),
                (12, "shuttingdown"),
                (13, "activating"),
                (14, "deactivating"),
                (15, "errorprocessing"),
            ]
        );
        assert_eq!(State::from_id(13), Some(State::Activating));
        assert_eq!(State::from_id(5), None);
        assert_eq!(ids(State::Unconfigured), [1, 5]);
        assert_eq!(ids(State::Inactive), [2, 3, 6]);
        assert_eq!(ids(State::Active), [4, 7]);
        assert_eq!(ids(State::Finalized), Vec::<u8>::new());
        assert_eq!(ids(State::Configuring), [10, 11, 12]);
        assert_eq!(ids(State::ErrorProcessing), [60, 61, 62]);
        // A request leaves a primary state for a transition state; a result leaves a
        // transition state for a primary state, or for errorprocessing.
        for tr in TRANSITIONS {
            assert_eq!(tr.id < 10, tr.start.is_primary(), "{tr:?}");
            let to_error = tr.goal == State::ErrorProcessing;
            assert_eq!(tr.id < 10 || to_error, !tr.goal.is_primary(), "{tr:?}");
        }
    }

    #[test]
    fn configure_activate_deactivate_cleanup_shutdown_walk_the_machine() {
        let mut m = Lifecycle::default();
        assert_eq!(m.state(), State::Unconfigured);
        let step = m.request(1, "").unwrap();
        assert_eq!(
            (step.transition.start, step.transition.goal),
            (State::Unconfigured, State::Configuring)
        );
        assert_eq!(step.callback, Some(Callback::Configure));
        let done = m.finish(CallbackResult::Success).unwrap();
        assert_eq!(
            (done.transition.id, done.transition.label),
            (10, "transition_success")
        );
        assert_eq!((m.state(), done.callback), (State::Inactive, None));
        m.request(3, "").unwrap();
        m.finish(CallbackResult::Success).unwrap();
        assert_eq!(m.state(), State::Active);
        // By label, as rclcpp does when the label is given.
        assert_eq!(m.request(0, "deactivate").unwrap().transition.id, 4);
        m.finish(CallbackResult::Success).unwrap();
        m.request(2, "").unwrap();
        assert_eq!(m.finish(CallbackResult::Success).unwrap().transition.id, 20);
        assert_eq!(m.state(), State::Unconfigured);
        assert_eq!(m.request(0, "shutdown").unwrap().transition.id, 5);
        assert_eq!(m.finish(CallbackResult::Failure).unwrap().transition.id, 51);
        assert_eq!(m.state(), State::Finalized);
        assert_eq!(
            m.request(1, ""),
            Err(Refusal::NotAvailable {
                id: 1,
                state: State::Finalized
            })
        );
    }

    #[test]
    fn failures_return_to_the_start_and_errors_go_through_errorprocessing() {
        let mut m = Lifecycle::default();
        m.request(1, "").unwrap();
        assert_eq!(m.finish(CallbackResult::Failure).unwrap().transition.id, 11);
        assert_eq!(m.state(), State::Unconfigured);
        m.request(1, "").unwrap();
        m.finish(CallbackResult::Success);
        m.request(3, "").unwrap();
        assert_eq!(m.finish(CallbackResult::Failure).unwrap().transition.id, 31);
        assert_eq!(m.state(), State::Inactive);
        m.request(3, "").unwrap();
        let err = m.finish(CallbackResult::Error).unwrap();
        assert_eq!(err.transition.id, 32);
        assert_eq!(err.callback, Some(Callback::Error));
        assert_eq!(m.finish(CallbackResult::Success).unwrap().transition.id, 60);
        assert_eq!(m.state(), State::Unconfigured);
    }

    #[test]
    fn requests_are_refused_while_busy_unavailable_or_a_result() {
        let mut m = Lifecycle::default();
        assert_eq!(
            m.request(3, ""),
            Err(Refusal::NotAvailable {
                id: 3,
                state: State::Unconfigured
            })
        );
        assert_eq!(m.request(10, ""), Err(Refusal::NotRequestable(10)));
        assert!(m.request(0, "activate").is_err());
        m.request(1, "").unwrap();
        assert_eq!(m.request(1, ""), Err(Refusal::Busy(State::Configuring)));
        assert_eq!(m.state(), State::Configuring);
        assert_eq!(Lifecycle::default().finish(CallbackResult::Success), None);
    }

    #[test]
    fn primary_states_command_no_torque_unless_active() {
        for s in State::ALL {
            let d = DriveDemand::of(s);
            assert_eq!(d.torque, s == State::Active, "{s:?}");
            assert_eq!(d.enable, s == State::Active, "{s:?}");
            assert_eq!(
                d.port_open,
                matches!(s, State::Inactive | State::Active),
                "{s:?}"
            );
        }
    }

    #[test]
    fn configure_needs_the_watchdog_acknowledged_within_the_timeout() {
        let mut w = Work::new(Callback::Configure, 10.0, 2.0);
        assert_eq!(w.initial_demand(), DriveDemand::OPEN);
        assert_eq!(w.poll(10.5, &seen()), Progress::Working(DriveDemand::OPEN));
        let open = Observation {
            port_open: true,
            ..seen()
        };
        assert_eq!(w.poll(11.0, &open), Progress::Working(DriveDemand::OPEN));
        let acked = Observation {
            watchdog_configured: true,
            ..open
        };
        assert_eq!(
            w.poll(11.1, &acked),
            Progress::Done(CallbackResult::Success, None)
        );
        assert_eq!(
            Work::new(Callback::Configure, 10.0, 2.0).poll(12.0, &seen()),
            Progress::Done(CallbackResult::Failure, Some(Note::PortNotOpen))
        );
        assert_eq!(
            Work::new(Callback::Configure, 10.0, 2.0).poll(12.0, &open),
            Progress::Done(CallbackResult::Failure, Some(Note::NoWatchdogAck))
        );
        // A NaN time is late, never waited on forever.
        assert!(matches!(
            Work::new(Callback::Configure, 10.0, 2.0).poll(f64::NAN, &open),
            Progress::Done(CallbackResult::Failure, _)
        ));
    }

    #[test]
    fn activate_enables_without_torque_and_fails_safe() {
        let open = Observation {
            port_open: true,
            watchdog_configured: true,
            drive_enabled: Some(false),
            ..seen()
        };
        let mut w = Work::new(Callback::Activate, 0.0, 2.0);
        assert_eq!(w.initial_demand(), DriveDemand::ENABLED_ZERO);
        assert_eq!(
            w.poll(0.1, &open),
            Progress::Working(DriveDemand::ENABLED_ZERO)
        );
        let enabled = Observation {
            drive_enabled: Some(true),
            ..open
        };
        assert_eq!(
            w.poll(0.2, &enabled),
            Progress::Done(CallbackResult::Success, None)
        );
        let estop = Observation {
            estop: true,
            ..enabled
        };
        assert_eq!(
            Work::new(Callback::Activate, 0.0, 2.0).poll(0.0, &estop),
            Progress::Done(CallbackResult::Failure, Some(Note::Estop))
        );
        assert_eq!(
            Work::new(Callback::Activate, 0.0, 2.0).poll(2.0, &open),
            Progress::Done(CallbackResult::Failure, Some(Note::NotEnabled))
        );
    }

    #[test]
    fn deactivate_zeroes_the_torque_before_it_disables() {
        let enabled = Observation {
            port_open: true,
            watchdog_configured: true,
            drive_enabled: Some(true),
            ..seen()
        };
        let mut w = Work::new(Callback::Deactivate, 0.0, 1.0);
        assert_eq!(w.initial_demand(), DriveDemand::ENABLED_ZERO);
        // Until a zero-torque cycle went out the drive stays enabled (no disable with a
        // torque still applied).
        assert_eq!(
            w.poll(0.01, &enabled),
            Progress::Working(DriveDemand::ENABLED_ZERO)
        );
        let zeroed = Observation {
            zero_torque_sent: true,
            ..enabled
        };
        assert_eq!(w.poll(0.02, &zeroed), Progress::Working(DriveDemand::OPEN));
        let disabled = Observation {
            drive_enabled: Some(false),
            ..zeroed
        };
        assert_eq!(
            w.poll(0.03, &disabled),
            Progress::Done(CallbackResult::Success, None)
        );
        // A drive that never confirms: still inactive (the bridge asks for nothing more).
        let mut w = Work::new(Callback::Deactivate, 0.0, 1.0);
        assert_eq!(w.poll(1.0, &enabled), Progress::Working(DriveDemand::OPEN));
        assert_eq!(
            w.poll(2.0, &enabled),
            Progress::Done(CallbackResult::Success, Some(Note::DisableUnconfirmed))
        );
    }

    #[test]
    fn cleanup_shutdown_and_error_close_the_port() {
        for callback in [Callback::Cleanup, Callback::Shutdown, Callback::Error] {
            let mut w = Work::new(callback, 0.0, 1.0);
            assert_eq!(w.initial_demand(), DriveDemand::CLOSED);
            let open = Observation {
                port_open: true,
                ..seen()
            };
            assert_eq!(w.poll(5.0, &open), Progress::Working(DriveDemand::CLOSED));
            assert_eq!(
                w.poll(5.1, &seen()),
                Progress::Done(CallbackResult::Success, None)
            );
        }
    }
}
