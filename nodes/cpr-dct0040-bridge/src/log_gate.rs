//! Which changes of a diagnostic level reach the log (stderr and /rosout).
//!
//! /diagnostics carries every detail; the log carries the story a reviewer reads afterwards.
//! Two rules keep both true on a loaded machine where a condition flaps:
//! - a component getting worse (OK → WARN → ERROR) is logged at once, never held back, so
//!   a lost link or a drive fault always appears in the log;
//! - a component getting better is logged at most once per `quiet` period; a recovery held
//!   back is logged at the next report after the period, if it still holds.
//!
//! A flapping component therefore logs at most two lines per period.

use cpr_ros::Level;
use std::time::{Duration, Instant};

/// Remembers, per component, the level last logged and when.
#[derive(Debug, Clone)]
pub struct LevelLogGate<const N: usize> {
    quiet: Duration,
    last_logged: [Option<(Level, Instant)>; N],
}

impl<const N: usize> LevelLogGate<N> {
    pub fn new(quiet: Duration) -> Self {
        LevelLogGate {
            quiet,
            last_logged: [None; N],
        }
    }

    /// Whether component `index`, now at `level`, is to be logged at `now`. A component
    /// first seen at OK is remembered but not logged (nothing has happened yet).
    pub fn should_log(&mut self, index: usize, level: Level, now: Instant) -> bool {
        let slot = &mut self.last_logged[index];
        let log = match *slot {
            None => level != Level::Ok,
            Some((last, _)) if level > last => true,
            Some((last, at)) => level != last && now.duration_since(at) >= self.quiet,
        };
        if log || slot.is_none() {
            *slot = Some((level, now));
        }
        log
    }

    /// Whether component `index` has been logged before (an OK after it is a recovery).
    pub fn seen(&self, index: usize) -> bool {
        self.last_logged[index].is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUIET: Duration = Duration::from_secs(1);

    fn ms(start: Instant, t: u64) -> Instant {
        start + Duration::from_millis(t)
    }

    #[test]
    fn a_worsening_is_logged_at_once_even_right_after_another_line() {
        // The CI run that lost its serial-link ERROR: WARN logged, then 40 ms later the
        // link is lost (ERROR), then it comes back (OK) 340 ms after that.
        let t0 = Instant::now();
        let mut gate = LevelLogGate::<1>::new(QUIET);
        assert!(!gate.should_log(0, Level::Ok, ms(t0, 0)));
        assert!(gate.should_log(0, Level::Warn, ms(t0, 1400)));
        assert!(gate.should_log(0, Level::Error, ms(t0, 1440)));
        assert!(
            !gate.should_log(0, Level::Error, ms(t0, 1540)),
            "same level"
        );
        assert!(
            !gate.should_log(0, Level::Ok, ms(t0, 1780)),
            "recovery held back"
        );
        assert!(
            !gate.should_log(0, Level::Warn, ms(t0, 2000)),
            "still held back"
        );
        // Due: the level now differs from the ERROR last logged, so the recovery is told.
        assert!(gate.should_log(0, Level::Warn, ms(t0, 2440)));
        assert!(!gate.should_log(0, Level::Warn, ms(t0, 3500)));
    }

    #[test]
    fn a_flapping_component_logs_at_most_two_lines_per_quiet_period() {
        let t0 = Instant::now();
        let mut gate = LevelLogGate::<1>::new(QUIET);
        let mut lines = 0;
        for i in 0..1000u64 {
            let level = if i % 2 == 0 {
                Level::Warn
            } else {
                Level::Error
            };
            lines += usize::from(gate.should_log(0, level, ms(t0, 10 * i)));
        }
        // 10 s of flapping every 10 ms.
        assert!(lines <= 2 * 10 + 1, "{lines} lines");
        assert!(lines >= 2, "{lines} lines");
    }

    #[test]
    fn components_are_gated_independently_and_a_first_ok_is_silent() {
        let t0 = Instant::now();
        let mut gate = LevelLogGate::<2>::new(QUIET);
        assert!(!gate.should_log(0, Level::Ok, t0));
        assert!(gate.seen(0));
        assert!(!gate.seen(1));
        assert!(gate.should_log(1, Level::Error, t0));
        assert!(gate.should_log(0, Level::Warn, ms(t0, 1)));
        assert!(!gate.should_log(1, Level::Ok, ms(t0, 2)));
        assert!(gate.should_log(1, Level::Ok, ms(t0, 1002)));
    }
}
