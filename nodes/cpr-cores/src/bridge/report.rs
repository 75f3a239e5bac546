//! How the bridge reports two ordinary events that look like faults: the drive coming up
//! after start, and the controller ending its commands in the safe order. Pure: times are
//! seconds passed in, nothing is read from a clock.
//!
//! Neither rule changes what goes to the drive: a silent drive gets its set-up sequence
//! retried, and a stale command is replaced by zero torque whatever the level
//! ([`super::command_use`]). They only choose the level (INFO instead of ERROR) and the
//! message of the log line and of the /diagnostics status (INFO has no level of its own in
//! diagnostic_msgs: it is reported as OK with the message, so the supervisor's
//! "persistent ERROR" rule does not count it).

use dct0040_protocol::AXES;

/// Default start-up grace, s: the drive (or the simulator) may take this long to answer.
pub const STARTUP_GRACE_S: f64 = 2.0;

/// Whether a drive that is not answering, or not enabled yet, is still coming up: within
/// `grace_s` of the bridge's start (`since_start_s`), unless it has answered before and its
/// status is unknown again (it answered and then stopped answering, or the link went down
/// after it had answered: a fault at once). Past the grace every such state is a fault.
///
/// The grace delays a real fault of a drive that never answers by at most `grace_s`: the
/// bridge reports ERROR from the first report after it, and a supervisor that trips on an
/// ERROR persisting for its hold time trips `grace_s` + hold after the start at the latest.
/// A NaN time or grace gives no grace.
pub fn waiting_for_drive(
    since_start_s: f64,
    grace_s: f64,
    answered_once: bool,
    status_known: bool,
) -> bool {
    let in_grace = since_start_s < grace_s;
    // Went silent after answering: not coming up any more.
    let fell_silent = answered_once && !status_known;
    in_grace && !fell_silent
}

/// How a stream of effort commands that went stale ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandEnd {
    /// The last command was a valid all-zero torque: the controller's safe stop (it
    /// publishes zero torque before it exits, e.g. on SIGINT from the launcher). INFO.
    Ended,
    /// The last command asked for torque (or was rejected): the controller was lost while
    /// it was acting. ERROR.
    Lost,
}

impl CommandEnd {
    /// Classifies a stale command by the last command received: `torques` as received
    /// (N·m, before saturation) and whether it was rejected. Only exact zeros count as the
    /// safe stop (−0.0 included): a controller that is acting never sends all three
    /// torques exactly zero, and one that was lost while sending zero leaves the drive as
    /// it commanded. Either way the bridge sends zero torque.
    pub fn of(torques: [f64; AXES], rejected: bool) -> CommandEnd {
        if !rejected && torques.iter().all(|t| *t == 0.0) {
            CommandEnd::Ended
        } else {
            CommandEnd::Lost
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_silent_drive_is_coming_up_only_within_the_grace_and_before_it_answered() {
        // Never answered: waiting during the grace, a fault after it.
        assert!(waiting_for_drive(0.0, 2.0, false, false));
        assert!(waiting_for_drive(1.99, 2.0, false, false));
        assert!(!waiting_for_drive(2.0, 2.0, false, false));
        assert!(!waiting_for_drive(30.0, 2.0, false, false));
        // Answering, set-up in progress (status known, not enabled yet): still coming up.
        assert!(waiting_for_drive(0.5, 2.0, true, true));
        assert!(!waiting_for_drive(2.5, 2.0, true, true));
        // Answered, then silent (status unknown again): a fault even within the grace.
        assert!(!waiting_for_drive(0.5, 2.0, true, false));
        // No grace configured, or a NaN time: a fault at once.
        assert!(!waiting_for_drive(0.0, 0.0, false, false));
        assert!(!waiting_for_drive(f64::NAN, 2.0, false, false));
        assert!(!waiting_for_drive(0.0, f64::NAN, false, false));
    }

    #[test]
    fn commands_that_stop_after_zero_torque_ended_any_other_stop_is_a_lost_controller() {
        assert_eq!(CommandEnd::of([0.0; 3], false), CommandEnd::Ended);
        assert_eq!(CommandEnd::of([-0.0, 0.0, -0.0], false), CommandEnd::Ended);
        // Any torque at all, however small, was an acting controller.
        assert_eq!(CommandEnd::of([0.0, 1e-12, 0.0], false), CommandEnd::Lost);
        assert_eq!(CommandEnd::of([0.3, -0.2, 0.1], false), CommandEnd::Lost);
        // A rejected command (stored as zero torque) is not a safe stop.
        assert_eq!(CommandEnd::of([0.0; 3], true), CommandEnd::Lost);
    }
}
