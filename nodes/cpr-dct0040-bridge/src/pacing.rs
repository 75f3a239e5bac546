//! The cycle schedule: absolute deadlines every period on a monotonic clock. A cycle that
//! ran long is caught up by starting the next ones at once, as long as the loop is at
//! most [`MAX_CATCH_UP`] periods behind; further behind (a stall), the schedule restarts
//! from now instead of firing a burst.

use std::time::{Duration, Instant};

/// How many periods behind the loop may catch up.
pub const MAX_CATCH_UP: u32 = 3;

/// The deadline after `deadline`, given the time `now` at the end of a cycle, and whether
/// the cycle overran (ended after its successor's deadline).
pub fn next_deadline(deadline: Instant, period: Duration, now: Instant) -> (Instant, bool) {
    let next = deadline + period;
    if next >= now {
        return (next, false);
    }
    if now.duration_since(next) > period * MAX_CATCH_UP {
        (now, true)
    } else {
        (next, true)
    }
}

/// Whether the torque about to be sent is late: the controller's answer to the state read two
/// cycles ago (`state_two_back`, the newest it can have answered in time, since the state of
/// the previous cycle arrives only a wire time before this cycle starts) has not arrived, so an
/// older torque goes out again. `command_received` is the arrival of the latest command;
/// before the first command nothing is late.
pub fn command_late(state_two_back: Option<Instant>, command_received: Option<Instant>) -> bool {
    match (state_two_back, command_received) {
        (Some(state), Some(command)) => command <= state,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_older_than_the_state_two_cycles_back_is_late() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        assert!(!command_late(None, Some(ms(1))));
        assert!(!command_late(Some(ms(1)), None));
        assert!(!command_late(Some(ms(1)), Some(ms(2))));
        assert!(command_late(Some(ms(2)), Some(ms(1))));
        assert!(command_late(Some(ms(2)), Some(ms(2))));
    }

    #[test]
    fn late_cycles_are_caught_up_and_stalls_restart_the_schedule() {
        let t0 = Instant::now();
        let p = Duration::from_millis(1);
        let us = Duration::from_micros;
        // On time.
        assert_eq!(next_deadline(t0, p, t0 + us(900)), (t0 + p, false));
        // 300 µs late: the next cycle starts at once, the schedule is kept.
        assert_eq!(next_deadline(t0, p, t0 + us(1300)), (t0 + p, true));
        // 2.5 periods late: still caught up.
        assert_eq!(next_deadline(t0, p, t0 + us(3500)), (t0 + p, true));
        // A 10 ms stall: restart from now.
        let now = t0 + Duration::from_millis(10);
        assert_eq!(next_deadline(t0, p, now), (now, true));
    }
}
