//! Wall-clock stamps as builtin_interfaces/Time.

use cpr_msgs::builtin_interfaces::Time;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Now, as a ROS stamp.
pub fn now() -> Time {
    from_system_time(SystemTime::now())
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
}
