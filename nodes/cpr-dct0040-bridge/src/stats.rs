//! A fixed-size histogram of cycle times (1 µs bins), so percentiles cost no allocation.

/// Bins of 1 µs up to this; longer samples land in the last bin (their max is kept).
pub const HISTOGRAM_BINS: usize = 20_000;

/// p50 / p99 / max of a window of samples, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Percentiles {
    pub count: u64,
    pub p50_us: u32,
    pub p99_us: u32,
    pub max_us: u32,
}

/// Histogram of durations in µs.
#[derive(Clone)]
pub struct Histogram {
    bins: Box<[u32]>,
    count: u64,
    max_us: u32,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (allocates its bins once).
    pub fn new() -> Histogram {
        Histogram {
            bins: vec![0; HISTOGRAM_BINS].into_boxed_slice(),
            count: 0,
            max_us: 0,
        }
    }

    /// Adds a sample.
    pub fn record(&mut self, us: u32) {
        let i = (us as usize).min(HISTOGRAM_BINS - 1);
        if let Some(b) = self.bins.get_mut(i) {
            *b = b.saturating_add(1);
        }
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The sample value at quantile `q` (0..=1), µs (the bin's value).
    pub fn quantile(&self, q: f64) -> u32 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, b) in self.bins.iter().enumerate() {
            seen += u64::from(*b);
            if seen >= rank {
                return if i == HISTOGRAM_BINS - 1 {
                    self.max_us
                } else {
                    i as u32
                };
            }
        }
        self.max_us
    }

    /// p50, p99 and max.
    pub fn percentiles(&self) -> Percentiles {
        Percentiles {
            count: self.count,
            p50_us: self.quantile(0.5),
            p99_us: self.quantile(0.99),
            max_us: self.max_us,
        }
    }

    /// Empties it (no allocation).
    pub fn clear(&mut self) {
        self.bins.iter_mut().for_each(|b| *b = 0);
        self.count = 0;
        self.max_us = 0;
    }
}

/// The loop's latency as the issue defines it: from publishing a joint state to the first
/// effort command that arrives after it (the one computed from it), over the last window and
/// since the start. Instants come from the caller; nothing here reads a clock.
#[derive(Default)]
pub struct LoopLatency {
    pending: Option<std::time::Instant>,
    window: Histogram,
    total: Histogram,
}

impl LoopLatency {
    /// A joint state was published at `at` (a state left unanswered is superseded).
    pub fn state_published(&mut self, at: std::time::Instant) {
        self.pending = Some(at);
    }

    /// An effort command arrived at `at`: the answer to the pending state, if any.
    pub fn command_arrived(&mut self, at: std::time::Instant) {
        if let Some(published) = self.pending.take() {
            let us = at.saturating_duration_since(published).as_micros();
            let us = u32::try_from(us).unwrap_or(u32::MAX);
            self.window.record(us);
            self.total.record(us);
        }
    }

    /// Percentiles of the window, which then starts again.
    pub fn take_window(&mut self) -> Percentiles {
        let p = self.window.percentiles();
        self.window.clear();
        p
    }

    /// Percentiles since the start.
    pub fn total(&self) -> Percentiles {
        self.total.percentiles()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn loop_latency_pairs_each_state_with_the_first_command_after_it() {
        let t0 = Instant::now();
        let us = |n| t0 + Duration::from_micros(n);
        let mut l = LoopLatency::default();
        // A command before any state answers nothing.
        l.command_arrived(us(10));
        assert_eq!(l.total().count, 0);
        l.state_published(us(100));
        l.command_arrived(us(500));
        // A second command for the same state (e.g. the controller's watchdog) is not a sample.
        l.command_arrived(us(700));
        // A state superseded before its answer: the answer is timed from the newer one.
        l.state_published(us(1100));
        l.state_published(us(2100));
        l.command_arrived(us(2900));
        let total = l.total();
        assert_eq!(total.count, 2);
        assert_eq!((total.p50_us, total.max_us), (400, 800));
        assert_eq!(l.take_window().count, 2);
        assert_eq!(l.take_window().count, 0);
        assert_eq!(l.total().count, 2);
    }

    #[test]
    fn percentiles_of_a_known_set() {
        let mut h = Histogram::new();
        assert_eq!(h.percentiles(), Percentiles::default());
        for us in 1..=100 {
            h.record(us);
        }
        h.record(50_000);
        let p = h.percentiles();
        assert_eq!(p.count, 101);
        assert_eq!(p.p50_us, 51);
        assert_eq!(p.p99_us, 100);
        assert_eq!(p.max_us, 50_000);
        assert_eq!(h.quantile(1.0), 50_000);
        h.clear();
        assert_eq!(h.count(), 0);
    }
}
