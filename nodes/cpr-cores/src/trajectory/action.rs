//! The `Compress` action (`cpr_msgs/action/Compress`): one CPR run as a goal, with feedback,
//! a result and cancel, over the trajectory core's session. Pure: the node shell carries the
//! rcl action protocol (the services `send_goal`, `cancel_goal`, `get_result` and the topics
//! `feedback`, `status` under `<action>/_action/`); this decides what each goal does.
//!
//! - **Start.** A goal starts compressions from ADJUST with the start position locked (the
//!   operator has placed the robot on the chest), or takes over a session that already runs
//!   (ACTIVE or PAUSED, e.g. after the automatic start) and counts from there. Its mode, rate
//!   and depth (empty or zero: keep) apply from the next stroke as `set_mode` and the
//!   parameters would; the chest probe's verdict still bounds the depth
//!   ([`TrajectoryCore::run_settings`]).
//! - **Refusal.** A goal that cannot run (another phase, a mode that is not CPR, a rate or
//!   depth outside the guidelines) is accepted and aborted at once, its result's reason
//!   `refused: …` saying why: the send_goal response has no room for a reason. A goal that
//!   arrives while one runs is rejected (one goal at a time).
//! - **End.** The count or the duration reached: `stop` (the stroke is finished, the platform
//!   retracts) and SUCCEEDED once at rest. Cancel: the same, CANCELED. An e-stop: ABORTED at
//!   once, `e-stop`. Any other stop (a fault, the loop lost, a `stop` call, the chest probe's
//!   refusal): ABORTED, `fault: <reason>`.
//! - **Results** of the last [`KEPT_RESULTS`] goals stay available to `get_result` and in the
//!   status list.
//!
//! The duration counts from the first compression (after the chest probe), the count from
//! the goal's acceptance.

use super::core::TrajectoryCore;
use super::driver::{EventLevel, Status};
use super::phase::Request;
use crate::vocabulary::Phase;
use cpr_msgs::action_msgs::{
    CancelGoalRequest, CancelGoalResponse, GoalInfo, GoalStatus, GoalStatusArray,
};
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::cpr::{CompressFeedback, CompressFeedbackMessage, CompressGoal, CompressResult};
use cpr_msgs::unique_identifier_msgs::UUID;

/// Terminated goals whose results are kept.
pub const KEPT_RESULTS: usize = 16;
/// A stopping goal ends this long (s) after STOPPED even if the platform is not at rest
/// (a retract that could not be planned holds where it is).
pub const RETRACT_WAIT: f64 = 10.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ending {
    Completed,
    Canceled,
}

#[derive(Debug, Clone)]
struct ActiveGoal {
    info: GoalInfo,
    goal: CompressGoal,
    /// `GoalStatus::STATUS_EXECUTING` or `STATUS_CANCELING`.
    status: i8,
    /// The session's compression count at acceptance.
    base: u32,
    done: u32,
    /// Node time of the first compression.
    started_at: Option<f64>,
    stopping: Option<Ending>,
    /// Node time the session was first seen STOPPED.
    stopped_at: Option<f64>,
    rate_sum: f64,
    depth_sum: f64,
    measured: u32,
}

#[derive(Debug, Clone)]
struct Finished {
    info: GoalInfo,
    status: i8,
    result: CompressResult,
}

/// What `get_result` answers now.
#[derive(Debug, Clone, PartialEq)]
pub enum ResultAnswer {
    /// The goal has ended (or is unknown: `STATUS_UNKNOWN`, an empty result).
    Now(i8, CompressResult),
    /// The goal runs; answer when [`ActionStep::finished`] names it.
    Pending,
}

/// What one [`CompressAction::step`] produces.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ActionStep {
    pub feedback: Option<CompressFeedbackMessage>,
    /// The goal status list, when it changed.
    pub status: Option<GoalStatusArray>,
    /// The goal that ended in this step.
    pub finished: Option<UUID>,
    pub events: Vec<(EventLevel, String)>,
}

/// The action's goals.
#[derive(Debug, Clone, Default)]
pub struct CompressAction {
    active: Option<ActiveGoal>,
    finished: Vec<Finished>,
    status_changed: bool,
    events: Vec<(EventLevel, String)>,
}

/// The first 4 bytes of a goal id, in hex (log lines).
fn short(id: &UUID) -> String {
    id.uuid[..4].iter().map(|b| format!("{b:02x}")).collect()
}

fn is_zero(t: &Time) -> bool {
    t.sec == 0 && t.nanosec == 0
}

fn not_after(t: &Time, limit: &Time) -> bool {
    (t.sec, t.nanosec) <= (limit.sec, limit.nanosec)
}

/// Why the session cannot take a goal now.
fn phase_refusal(core: &TrajectoryCore) -> Option<String> {
    let driver = core.driver();
    match driver.phase() {
        Phase::Adjust if driver.start_locked() => None,
        Phase::Active | Phase::Paused => None,
        Phase::Idle => {
            Some("IDLE: call adjust, place the robot on the chest and call lock_start first".into())
        }
        Phase::Adjust => Some("ADJUST: the start position is not locked; call lock_start".into()),
        Phase::Stopped if driver.status().estop => {
            Some("STOPPED by the e-stop: release it and call reset".into())
        }
        Phase::Stopped => Some("STOPPED: call reset, adjust and lock_start first".into()),
    }
}

impl CompressAction {
    pub fn new() -> Self {
        CompressAction::default()
    }

    /// True while a goal runs.
    pub fn is_running(&self) -> bool {
        self.active.is_some()
    }

    /// A `send_goal` request at node time `now` (`stamp` is its ROS time): accepted or not.
    /// An accepted goal that cannot run is aborted at once (its result says why).
    pub fn send_goal(
        &mut self,
        now: f64,
        stamp: Time,
        id: UUID,
        goal: CompressGoal,
        core: &mut TrajectoryCore,
    ) -> bool {
        if let Some(a) = &self.active {
            self.event(
                EventLevel::Warn,
                format!(
                    "Compress goal {} rejected: goal {} is running (cancel it first)",
                    short(&id),
                    short(&a.info.goal_id)
                ),
            );
            return false;
        }
        if self.finished.iter().any(|f| f.info.goal_id == id) {
            self.event(
                EventLevel::Warn,
                format!("Compress goal {} rejected: its id was used", short(&id)),
            );
            return false;
        }
        let info = GoalInfo { goal_id: id, stamp };
        let status = core.driver().status();
        let running = core.driver().phase().is_running();
        let begun = self.begin(now, &goal, core);
        let mut active = ActiveGoal {
            info,
            goal,
            status: GoalStatus::STATUS_EXECUTING,
            base: if running { status.compressions_done } else { 0 },
            done: 0,
            started_at: None,
            stopping: None,
            stopped_at: None,
            rate_sum: 0.0,
            depth_sum: 0.0,
            measured: 0,
        };
        self.status_changed = true;
        match begun {
            Ok(how) => {
                self.event(
                    EventLevel::Info,
                    format!("Compress goal {} accepted: {how}", short(&id)),
                );
                self.active = Some(active);
            }
            Err(why) => {
                active.status = GoalStatus::STATUS_ABORTED;
                self.event(
                    EventLevel::Warn,
                    format!("Compress goal {} refused: {why}", short(&id)),
                );
                let reason = format!("{}{why}", CompressResult::REASON_REFUSED_PREFIX);
                self.finish(now, active, GoalStatus::STATUS_ABORTED, reason);
            }
        }
        true
    }

    /// Checks the goal against the session and starts (or takes over) the run.
    fn begin(
        &mut self,
        now: f64,
        goal: &CompressGoal,
        core: &mut TrajectoryCore,
    ) -> Result<String, String> {
        if !(goal.duration_s.is_finite() && goal.duration_s >= 0.0) {
            return Err(format!(
                "duration_s = {}: must be >= 0 (0: no limit)",
                goal.duration_s
            ));
        }
        if let Some(why) = phase_refusal(core) {
            return Err(why);
        }
        let mode = (!goal.mode.is_empty()).then_some(goal.mode.as_str());
        let rate = (goal.rate_per_min != 0.0).then_some(goal.rate_per_min);
        let depth = (goal.depth_m != 0.0).then_some(goal.depth_m);
        let current = core.driver().mode();
        if mode.is_none() && !matches!(current, crate::vocabulary::Mode::Cpr(_)) {
            return Err(format!(
                "mode is {}: give the goal a mode (continuous, 30:2 or 15:2)",
                current.name()
            ));
        }
        let before = (core.driver().mode(), core.driver().settings());
        core.run_settings(now, mode, rate, depth)?;
        let (n, d) = (goal.compressions, goal.duration_s);
        let limits = match (n > 0, d > 0.0) {
            (false, false) => "until canceled".to_string(),
            (false, true) => format!("for {d} s"),
            (true, false) => format!("{n} compressions"),
            (true, true) => format!("{n} compressions or {d} s"),
        };
        let s = core.driver().settings();
        let what = format!(
            "{} at {} /min, {:.1} mm, {limits}",
            core.driver().mode().name(),
            s.rate_per_min,
            s.depth * 1e3
        );
        if core.driver().phase() == Phase::Adjust {
            if let Err(why) = core.request(now, Request::Start) {
                // A refused goal leaves the session as it found it.
                core.restore_settings(now, before.0, before.1);
                return Err(why);
            }
            Ok(format!("starting {what}"))
        } else {
            Ok(format!("taking over the running session: {what}"))
        }
    }

    /// A `cancel_goal` request (rcl's rules: a zero id and zero stamp cancels every goal, a
    /// stamp every goal accepted at or before it, an id that goal).
    pub fn cancel(
        &mut self,
        now: f64,
        request: &CancelGoalRequest,
        core: &mut TrajectoryCore,
    ) -> CancelGoalResponse {
        let id = request.goal_info.goal_id;
        let stamp = request.goal_info.stamp;
        let mut response = CancelGoalResponse::default();
        let mut stop = false;
        if let Some(a) = &mut self.active {
            let matches = (id.is_zero() && is_zero(&stamp))
                || (!id.is_zero() && a.info.goal_id == id)
                || (!is_zero(&stamp) && not_after(&a.info.stamp, &stamp));
            // As rcl: only an executing goal can be canceled (not one already canceling),
            // and a goal whose count or duration was reached (finishing its last stroke and
            // retracting) has completed.
            let cancelable =
                a.status == GoalStatus::STATUS_EXECUTING && a.stopping != Some(Ending::Completed);
            if matches && cancelable {
                response.goals_canceling.push(a.info);
                a.status = GoalStatus::STATUS_CANCELING;
                self.status_changed = true;
                stop = a.stopping.is_none();
                a.stopping = Some(Ending::Canceled);
            }
        }
        let active_named =
            !id.is_zero() && self.active.as_ref().is_some_and(|a| a.info.goal_id == id);
        if stop {
            let _ = core.request(now, Request::Stop);
        }
        response.return_code = if !response.goals_canceling.is_empty() {
            CancelGoalResponse::ERROR_NONE
        } else if id.is_zero() || active_named {
            CancelGoalResponse::ERROR_REJECTED
        } else if self.finished.iter().any(|f| f.info.goal_id == id) {
            CancelGoalResponse::ERROR_GOAL_TERMINATED
        } else {
            CancelGoalResponse::ERROR_UNKNOWN_GOAL_ID
        };
        if let Some(g) = response.goals_canceling.first() {
            self.event(
                EventLevel::Info,
                format!(
                    "Compress goal {} canceling: finishing the stroke, retracting",
                    short(&g.goal_id)
                ),
            );
        }
        response
    }

    /// What `get_result` for `id` answers now.
    pub fn result(&self, id: &UUID) -> ResultAnswer {
        if self.active.as_ref().is_some_and(|a| a.info.goal_id == *id) {
            return ResultAnswer::Pending;
        }
        match self.finished.iter().find(|f| f.info.goal_id == *id) {
            Some(f) => ResultAnswer::Now(f.status, f.result.clone()),
            None => ResultAnswer::Now(GoalStatus::STATUS_UNKNOWN, CompressResult::default()),
        }
    }

    /// One cycle at node time `now`, after the trajectory core's step; `status` is the
    /// status that step published (on every change and at 10 Hz), if any.
    pub fn step(
        &mut self,
        now: f64,
        status: Option<&Status>,
        core: &mut TrajectoryCore,
    ) -> ActionStep {
        let mut step = ActionStep::default();
        if let Some(mut a) = self.active.take() {
            match self.follow(now, &mut a, status, core) {
                Some((code, reason)) => {
                    step.finished = Some(a.info.goal_id);
                    self.finish(now, a, code, reason);
                }
                None => {
                    step.feedback = status.map(|s| CompressFeedbackMessage {
                        goal_id: a.info.goal_id,
                        feedback: CompressFeedback {
                            phase: s.phase.to_string(),
                            compressions_done: a.done,
                            rate_per_min: s.rate_per_min,
                            depth_m: s.depth_m,
                            next_pause_in_s: s.next_pause_in_s,
                            compressions_until_pause: s.compressions_until_pause,
                        },
                    });
                    self.active = Some(a);
                }
            }
        }
        if std::mem::take(&mut self.status_changed) {
            step.status = Some(self.status_list());
        }
        step.events = std::mem::take(&mut self.events);
        step
    }

    /// Follows the running goal; Some(status, reason) when it ends.
    fn follow(
        &mut self,
        now: f64,
        a: &mut ActiveGoal,
        status: Option<&Status>,
        core: &mut TrajectoryCore,
    ) -> Option<(i8, String)> {
        if let Some(s) = status {
            if s.estop {
                return Some((
                    GoalStatus::STATUS_ABORTED,
                    CompressResult::REASON_ESTOP.into(),
                ));
            }
            let done = s.compressions_done.saturating_sub(a.base);
            if done > a.done {
                a.done = done;
                if s.rate_per_min > 0.0 {
                    a.rate_sum += s.rate_per_min;
                    a.depth_sum += s.depth_m;
                    a.measured += 1;
                }
            }
            if a.started_at.is_none() && Phase::parse(s.phase).is_some_and(Phase::is_running) {
                a.started_at = Some(now);
            }
        }
        match core.driver().phase() {
            Phase::Stopped => {
                let Some(ending) = a.stopping else {
                    let why = core
                        .driver()
                        .status()
                        .stop_reason
                        .unwrap_or_else(|| "stopped".into());
                    return Some((
                        GoalStatus::STATUS_ABORTED,
                        format!("{}{why}", CompressResult::REASON_FAULT_PREFIX),
                    ));
                };
                let since = *a.stopped_at.get_or_insert(now);
                if !core.driver().at_rest() && now - since < RETRACT_WAIT {
                    return None;
                }
                return Some(match ending {
                    Ending::Completed => (
                        GoalStatus::STATUS_SUCCEEDED,
                        CompressResult::REASON_COMPLETED.into(),
                    ),
                    Ending::Canceled => (
                        GoalStatus::STATUS_CANCELED,
                        CompressResult::REASON_CANCELED.into(),
                    ),
                });
            }
            Phase::Idle => {
                return Some((
                    GoalStatus::STATUS_ABORTED,
                    format!(
                        "{}the session was reset",
                        CompressResult::REASON_FAULT_PREFIX
                    ),
                ))
            }
            _ => {}
        }
        let count_reached = a.goal.compressions > 0 && a.done >= a.goal.compressions;
        let time_reached =
            a.goal.duration_s > 0.0 && a.started_at.is_some_and(|t0| now - t0 >= a.goal.duration_s);
        if a.stopping.is_none() && (count_reached || time_reached) {
            a.stopping = Some(Ending::Completed);
            let _ = core.request(now, Request::Stop);
        }
        None
    }

    fn finish(&mut self, now: f64, a: ActiveGoal, code: i8, reason: String) {
        let result = CompressResult {
            success: code == GoalStatus::STATUS_SUCCEEDED,
            reason,
            compressions_done: a.done,
            duration_s: a.started_at.map_or(0.0, |t0| now - t0),
            mean_rate_per_min: if a.measured > 0 {
                a.rate_sum / a.measured as f64
            } else {
                0.0
            },
            mean_depth_m: if a.measured > 0 {
                a.depth_sum / a.measured as f64
            } else {
                0.0
            },
        };
        let level = if result.success {
            EventLevel::Info
        } else {
            EventLevel::Warn
        };
        self.event(
            level,
            format!(
                "Compress goal {} ended ({}): {} compressions in {:.1} s",
                short(&a.info.goal_id),
                result.reason,
                result.compressions_done,
                result.duration_s
            ),
        );
        if self.finished.len() == KEPT_RESULTS {
            self.finished.remove(0);
        }
        self.finished.push(Finished {
            info: a.info,
            status: code,
            result,
        });
        self.status_changed = true;
    }

    /// Every goal the server knows, the running one last (`_action/status`).
    pub fn status_list(&self) -> GoalStatusArray {
        let mut status_list: Vec<GoalStatus> = self
            .finished
            .iter()
            .map(|f| GoalStatus {
                goal_info: f.info,
                status: f.status,
            })
            .collect();
        if let Some(a) = &self.active {
            status_list.push(GoalStatus {
                goal_info: a.info,
                status: a.status,
            });
        }
        GoalStatusArray { status_list }
    }

    fn event(&mut self, level: EventLevel, text: String) {
        self.events.push((level, text));
    }
}
