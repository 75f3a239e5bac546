//! Wall-clock stamps as builtin_interfaces/Time.

use cpr_msgs::builtin_interfaces::Time;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Now, as a ROS stamp.
pub fn now() -> Time {
    from_system_time(SystemTime::now())
}

/// The wall-clock time of a monotonic instant (the loops run on `Instant`, stamps are wall
/// clock). The clocks are read as a tight pair, monotonic–wall–monotonic, and read again when
/// the thread was preempted in between (a pair more than 20 µs apart; the tightest of four
/// tries is kept), so a stall between reading one clock and the other cannot shift a stamp
/// against the instant it stands for.
pub fn wall_clock_at(instant: Instant) -> SystemTime {
    const TIGHT: Duration = Duration::from_micros(20);
    let mut best: Option<(Duration, Instant, SystemTime)> = None;
    for _ in 0..4 {
        let before = Instant::now();
        let wall = SystemTime::now();
        let after = Instant::now();
        let window = after.duration_since(before);
        if best.is_none_or(|(w, _, _)| window < w) {
            best = Some((window, before + window / 2, wall));
        }
        if window <= TIGHT {
            break;
        }
    }
    let Some((_, mono, wall)) = best else {
        return SystemTime::now();
    };
    if instant >= mono {
        wall + instant.duration_since(mono)
    } else {
        wall.checked_sub(mono.duration_since(instant))
            .unwrap_or(wall)
    }
}

/// A system time as a ROS stamp (seconds since the Unix epoch and nanoseconds).
pub fn from_system_time(t: SystemTime) -> Time {
    let since = t.duration_since(UNIX_EPOCH).unwrap_or(Duration::ZERO);
    Time {
        sec: i32::try_from(since.as_secs()).unwrap_or(i32::MAX),
        nanosec: since.subsec_nanos(),
    }
}

/// Seconds since the epoch of a stamp.
pub fn seconds(t: &Time) -> f64 {
    t.sec as f64 + t.nanosec as f64 * 1e-9
}

/// A stamp from seconds since the epoch.
pub fn from_seconds(s: f64) -> Time {
    let sec = s.floor();
    Time {
        sec: sec as i32,
        nanosec: (((s - sec) * 1e9).round() as u32).min(999_999_999),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_round_trip() {
        let t = from_seconds(1_765_000_000.123_456);
        assert_eq!(t.sec, 1_765_000_000);
        assert!((seconds(&t) - 1_765_000_000.123_456).abs() < 1e-6);
        let n = now();
        assert!(n.sec > 1_700_000_000);
    }

    #[test]
    fn an_instant_maps_to_the_wall_clock_preserving_intervals() {
        let instant = Instant::now();
        let wall = SystemTime::now();
        let mapped = wall_clock_at(instant);
        let skew = match mapped.duration_since(wall) {
            Ok(d) => d,
            Err(e) => e.duration(),
        };
        assert!(skew < Duration::from_millis(50), "{skew:?}");
        // Intervals between instants are kept (past and future alike), to the pairing's
        // precision.
        let earlier = wall_clock_at(instant - Duration::from_millis(300));
        let later = wall_clock_at(instant + Duration::from_millis(700));
        let span = later
            .duration_since(earlier)
            .expect("ordered")
            .as_secs_f64();
        assert!((span - 1.0).abs() < 1e-3, "{span}");
    }
}
