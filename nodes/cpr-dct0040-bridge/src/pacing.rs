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

#[cfg(test)]
mod tests {
    use super::*;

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
