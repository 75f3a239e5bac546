//! When to restart a node that is not critical to the loop (pure): after its first death at
//! once-ish, then with a delay that doubles up to a maximum, so a node that keeps crashing does
//! not spin the machine; a node that ran long enough before dying starts the series again.

use std::time::Duration;

/// Exponential restart delay.
#[derive(Debug, Clone, PartialEq)]
pub struct RestartBackoff {
    initial: Duration,
    max: Duration,
    /// A node that ran this long before dying is restarted after `initial` again.
    stable_after: Duration,
    next: Duration,
}

impl Default for RestartBackoff {
    /// 0.5 s, doubling to 10 s; reset after 30 s of running.
    fn default() -> Self {
        RestartBackoff::new(
            Duration::from_millis(500),
            Duration::from_secs(10),
            Duration::from_secs(30),
        )
    }
}

impl RestartBackoff {
    pub fn new(initial: Duration, max: Duration, stable_after: Duration) -> Self {
        RestartBackoff {
            initial,
            max,
            stable_after,
            next: initial,
        }
    }

    /// The delay before the next start of a node that died after running `ran_for`.
    pub fn after_death(&mut self, ran_for: Duration) -> Duration {
        if ran_for >= self.stable_after {
            self.next = self.initial;
        }
        let delay = self.next;
        self.next = (self.next * 2).min(self.max);
        delay
    }

    /// The delay before retrying a start that failed (the executable could not be run).
    pub fn after_failed_start(&mut self) -> Duration {
        self.after_death(Duration::ZERO)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_double_up_to_the_maximum_and_reset_after_a_stable_run() {
        let mut b = RestartBackoff::default();
        let quick = Duration::from_secs(1);
        let delays: Vec<f64> = (0..7).map(|_| b.after_death(quick).as_secs_f64()).collect();
        assert_eq!(delays, [0.5, 1.0, 2.0, 4.0, 8.0, 10.0, 10.0]);
        // Ran 30 s before dying: the series starts again.
        assert_eq!(
            b.after_death(Duration::from_secs(30)),
            Duration::from_millis(500)
        );
        assert_eq!(b.after_failed_start(), Duration::from_secs(1));
    }
}
