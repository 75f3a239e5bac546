//! The `Compress` action through the trajectory core, as the node runs it: the goal's
//! compressions at its rate and depth, then the stroke finished and the platform retracted
//! before the result; cancel, e-stop, a lost loop and refusals each end the goal with the
//! status and reason an action client relies on.
//!
//! The platform follows the setpoints exactly; the force estimate is Tsitlik's F = βD + γD²
//! of an average chest under the start position, as a perfect loop would report.

use cpr_cores::trajectory::{
    max_stroke_depth, CompressAction, Request, ResultAnswer, TrajectoryCore, TrajectoryParams,
};
use cpr_model::feasibility::check_position;
use cpr_model::RobotModel;
use cpr_msgs::action_msgs::{CancelGoalRequest, CancelGoalResponse, GoalInfo, GoalStatus};
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::cpr::{CompressGoal, CompressResult};
use cpr_msgs::unique_identifier_msgs::UUID;
use nalgebra::Vector3;

const SURFACE: f64 = -0.128;
const START: f64 = SURFACE - 0.0005;
/// Tsitlik's mean adult chest (β = 54.9 N/cm, γ = 10.8 N/cm²).
const AVERAGE: (f64, f64) = (5490.0, 108_000.0);
const DT: f64 = 0.001;

struct Run {
    core: TrajectoryCore,
    action: CompressAction,
    t: f64,
    z: f64,
    loop_alive: bool,
    feedback_counts: Vec<u32>,
    ended: Option<UUID>,
}

fn id(n: u8) -> UUID {
    UUID::new([n; 16])
}

fn stamp(t: f64) -> Time {
    Time::new(1_000 + t as i32, 0)
}

impl Run {
    /// The session in ADJUST with the start position locked on the chest.
    fn locked() -> Run {
        let mut run = Run::idle();
        run.core.request(run.t, Request::Adjust).unwrap();
        run.core.request(run.t, Request::LockStart).unwrap();
        run
    }

    fn idle() -> Run {
        Run::idle_at(START)
    }

    /// IDLE with the platform at rest at height `z`.
    fn idle_at(z: f64) -> Run {
        let mut core =
            TrajectoryCore::new(RobotModel::prototype(), TrajectoryParams::default()).unwrap();
        core.platform_position(0.0, Vector3::new(0.0, 0.0, z));
        core.controller_state(0.0, 0.0, false);
        core.step(0.0);
        Run {
            core,
            action: CompressAction::new(),
            t: DT,
            z,
            loop_alive: true,
            feedback_counts: Vec::new(),
            ended: None,
        }
    }

    fn goal(&mut self, n: u8, goal: CompressGoal) -> bool {
        self.action
            .send_goal(self.t, stamp(self.t), id(n), goal, &mut self.core)
    }

    /// Runs until `until` (s) or until a goal ends.
    fn run(&mut self, until: f64) {
        while self.t < until {
            let d = (SURFACE - self.z).max(0.0);
            if self.loop_alive {
                self.core
                    .controller_state(self.t, AVERAGE.0 * d + AVERAGE.1 * d * d, false);
            }
            let step = self.core.step(self.t);
            if let Some(s) = step.setpoint {
                self.z = s.sample.position.z;
                self.core
                    .platform_position(self.t, Vector3::new(0.0, 0.0, self.z));
            }
            let a = self
                .action
                .step(self.t, step.status.as_ref(), &mut self.core);
            if let Some(f) = a.feedback {
                self.feedback_counts.push(f.feedback.compressions_done);
            }
            self.t += DT;
            if a.finished.is_some() {
                self.ended = a.finished;
                return;
            }
        }
    }

    fn result(&self, n: u8) -> (i8, CompressResult) {
        match self.action.result(&id(n)) {
            ResultAnswer::Now(status, result) => (status, result),
            ResultAnswer::Pending => panic!("goal {n} still running"),
        }
    }
}

fn count_goal(compressions: u32) -> CompressGoal {
    CompressGoal {
        mode: "continuous".into(),
        rate_per_min: 110.0,
        depth_m: 0.05,
        duration_s: 0.0,
        compressions,
    }
}

#[test]
fn a_goal_of_ten_compressions_runs_them_at_its_rate_and_depth_then_retracts() {
    let mut run = Run::locked();
    assert!(run.goal(1, count_goal(10)));
    assert_eq!(run.action.result(&id(1)), ResultAnswer::Pending);
    run.run(30.0);
    assert_eq!(run.ended, Some(id(1)), "the goal did not end in 30 s");
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_SUCCEEDED, "{result:?}");
    assert!(result.success);
    assert_eq!(result.reason, CompressResult::REASON_COMPLETED);
    // The stroke under way when the tenth ended is finished, never cut.
    assert!((10..=11).contains(&result.compressions_done), "{result:?}");
    // 10 strokes at 110 /min take 5.45 s; the retract follows.
    assert!(
        result.duration_s > 5.0 && result.duration_s < 9.0,
        "{result:?}"
    );
    assert!((result.mean_rate_per_min - 110.0).abs() < 3.0, "{result:?}");
    assert!((result.mean_depth_m - 0.05).abs() < 0.002, "{result:?}");
    // The result comes with the platform at rest at the park position (home).
    assert!(run.core.driver().at_rest());
    let park = run.core.driver().park_position();
    assert!((run.z - park.z).abs() < 1e-4, "z {} park {}", run.z, park.z);
    // Feedback counted up from the goal's first compression.
    assert!(run.feedback_counts.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(run.feedback_counts.first(), Some(&0));
}

#[test]
fn a_goal_of_a_duration_counts_from_the_first_compression() {
    let mut run = Run::locked();
    let goal = CompressGoal {
        duration_s: 3.0,
        compressions: 0,
        ..count_goal(0)
    };
    assert!(run.goal(1, goal));
    run.run(30.0);
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_SUCCEEDED, "{result:?}");
    // 3 s of compressions at 110 /min: 5 or 6 strokes (the last one finished), then the
    // retract; the chest probe before them is not counted.
    assert!((5..=7).contains(&result.compressions_done), "{result:?}");
    assert!(
        result.duration_s >= 3.0 && result.duration_s < 6.0,
        "{result:?}"
    );
}

#[test]
fn cancel_finishes_the_stroke_retracts_and_ends_canceled() {
    let mut run = Run::locked();
    assert!(run.goal(1, count_goal(100)));
    run.run(4.0);
    assert!(run.ended.is_none());
    let response = cancel(&mut run, 1);
    assert_eq!(response.return_code, CancelGoalResponse::ERROR_NONE);
    assert_eq!(response.goals_canceling.len(), 1);
    let canceling = run.action.status_list();
    assert_eq!(
        canceling.status_list.last().map(|s| s.status),
        Some(GoalStatus::STATUS_CANCELING)
    );
    run.run(30.0);
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_CANCELED, "{result:?}");
    assert_eq!(result.reason, CompressResult::REASON_CANCELED);
    assert!(
        result.compressions_done > 0 && result.compressions_done < 10,
        "{result:?}"
    );
    assert!(run.core.driver().at_rest());
    // A second cancel of the ended goal is told so.
    let again = cancel(&mut run, 1);
    assert_eq!(again.return_code, CancelGoalResponse::ERROR_GOAL_TERMINATED);
    let unknown = cancel(&mut run, 9);
    assert_eq!(
        unknown.return_code,
        CancelGoalResponse::ERROR_UNKNOWN_GOAL_ID
    );
}

#[test]
fn an_estop_aborts_the_goal_at_once() {
    let mut run = Run::locked();
    assert!(run.goal(1, count_goal(100)));
    run.run(3.0);
    run.core.estop(run.t, true);
    let at = run.t;
    run.run(30.0);
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_ABORTED);
    assert_eq!(result.reason, CompressResult::REASON_ESTOP);
    assert!(run.t - at < 0.01, "ended {} s after the e-stop", run.t - at);
}

#[test]
fn a_lost_control_loop_aborts_the_goal_naming_it() {
    let mut run = Run::locked();
    assert!(run.goal(1, count_goal(100)));
    run.run(3.0);
    run.loop_alive = false;
    run.run(30.0);
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_ABORTED);
    assert!(
        result
            .reason
            .starts_with(CompressResult::REASON_FAULT_PREFIX)
            && result.reason.contains("control loop lost"),
        "{result:?}"
    );
}

#[test]
fn goals_that_cannot_run_are_refused_with_the_reason_and_nothing_moves() {
    // IDLE: no start position.
    let mut run = Run::idle();
    assert!(run.goal(1, count_goal(5)));
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_ABORTED);
    assert!(
        result
            .reason
            .starts_with(CompressResult::REASON_REFUSED_PREFIX)
            && result.reason.contains("lock_start"),
        "{result:?}"
    );
    assert_eq!(run.core.driver().phase().name(), "IDLE");
    // A rate outside the guidelines: named, the session stays in ADJUST.
    let mut run = Run::locked();
    let fast = CompressGoal {
        rate_per_min: 200.0,
        ..count_goal(5)
    };
    assert!(run.goal(2, fast));
    let (status, result) = run.result(2);
    assert_eq!(status, GoalStatus::STATUS_ABORTED);
    assert!(result.reason.contains("rate_per_min = 200"), "{result:?}");
    assert_eq!(run.core.driver().phase().name(), "ADJUST");
    let paper = CompressGoal {
        mode: "paper-trajectory".into(),
        ..count_goal(5)
    };
    assert!(run.goal(3, paper));
    assert!(run.result(3).1.reason.contains("continuous, 30:2 or 15:2"));
    // One goal at a time: a second one while the first runs is rejected.
    assert!(run.goal(4, count_goal(5)));
    assert!(!run.goal(5, count_goal(5)));
    // A used id is rejected; an unknown one has no result.
    assert!(!run.goal(2, count_goal(5)));
    assert_eq!(
        run.action.result(&id(7)),
        ResultAnswer::Now(GoalStatus::STATUS_UNKNOWN, CompressResult::default())
    );
}

#[test]
fn a_goal_takes_over_a_running_session_and_counts_from_its_acceptance() {
    let mut run = Run::locked();
    run.core.request(run.t, Request::Start).unwrap();
    run.run(5.0);
    let before = run.core.driver().status().compressions_done;
    assert!(before >= 2, "{before}");
    assert!(run.goal(1, count_goal(3)));
    run.run(30.0);
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_SUCCEEDED, "{result:?}");
    assert!((3..=4).contains(&result.compressions_done), "{result:?}");
}

/// `cancel_goal` of goal `n` (by id, no stamp).
fn cancel(run: &mut Run, n: u8) -> CancelGoalResponse {
    run.action.cancel(
        run.t,
        &CancelGoalRequest {
            goal_info: GoalInfo {
                goal_id: id(n),
                stamp: Time::default(),
            },
        },
        &mut run.core,
    )
}

#[test]
fn a_goal_already_canceling_or_completing_its_count_cannot_be_canceled() {
    // Canceling twice: the second is rejected (as rcl: CANCELING is not cancelable).
    let mut run = Run::locked();
    assert!(run.goal(1, count_goal(100)));
    run.run(3.0);
    assert_eq!(
        cancel(&mut run, 1).return_code,
        CancelGoalResponse::ERROR_NONE
    );
    assert_eq!(
        cancel(&mut run, 1).return_code,
        CancelGoalResponse::ERROR_REJECTED
    );
    run.run(30.0);
    assert_eq!(run.result(1).0, GoalStatus::STATUS_CANCELED);

    // Count reached, last stroke and retract under way: a cancel is rejected, the goal
    // succeeds.
    let mut run = Run::locked();
    assert!(run.goal(2, count_goal(3)));
    while run.core.driver().phase().name() != "STOPPED" && run.t < 30.0 {
        run.run(run.t + 0.01);
    }
    assert!(run.ended.is_none(), "the goal ended before its retract");
    assert_eq!(
        cancel(&mut run, 2).return_code,
        CancelGoalResponse::ERROR_REJECTED
    );
    run.run(30.0);
    let (status, result) = run.result(2);
    assert_eq!(status, GoalStatus::STATUS_SUCCEEDED, "{result:?}");
}

#[test]
fn a_goal_refused_at_start_leaves_the_settings_as_they_were() {
    // A reachable start position so low that a 55 mm stroke does not fit below it (the
    // first such height, 1 mm steps down from the chest): `start` refuses.
    let model = RobotModel::prototype();
    let min_ci = TrajectoryParams::default().min_conditioning_index;
    let low = (0..200)
        .map(|k| Vector3::new(0.0, 0.0, START - k as f64 * 1e-3))
        .find(|p| {
            check_position(&model, p, min_ci).is_ok()
                && max_stroke_depth(&model, p, min_ci, 0.1) < 0.055
        })
        .expect("a low start position");
    let mut run = Run::idle_at(low.z);
    run.core.request(run.t, Request::Adjust).unwrap();
    run.core.request(run.t, Request::LockStart).unwrap();
    let before = run.core.driver().settings();
    let goal = CompressGoal {
        rate_per_min: 115.0,
        depth_m: 0.055,
        ..count_goal(5)
    };
    assert!(run.goal(1, goal));
    let (status, result) = run.result(1);
    assert_eq!(status, GoalStatus::STATUS_ABORTED, "{result:?}");
    assert!(
        result.reason.starts_with("refused: start refused"),
        "{result:?}"
    );
    assert_eq!(run.core.driver().settings(), before);
    assert_eq!(run.core.driver().phase().name(), "ADJUST");
}
