//! `builtin_interfaces`: ROS time.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds (ROS time, usually since
/// the Unix epoch). `nanosec` is in `[0, 1e9)`; -1.7 s is `{sec: -2, nanosec: 3e8}`.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}
crate::ros_message!(Time, "builtin_interfaces/msg/Time");

impl Time {
    pub const fn new(sec: i32, nanosec: u32) -> Self {
        Time { sec, nanosec }
    }

    /// From signed nanoseconds; saturates outside the `i32` seconds range.
    pub fn from_nanos(nanos: i64) -> Self {
        let sec = nanos.div_euclid(1_000_000_000);
        let nanosec = nanos.rem_euclid(1_000_000_000) as u32;
        if sec > i64::from(i32::MAX) {
            Time::new(i32::MAX, 999_999_999)
        } else if sec < i64::from(i32::MIN) {
            Time::new(i32::MIN, 0)
        } else {
            Time::new(sec as i32, nanosec)
        }
    }

    /// Signed nanoseconds.
    pub fn to_nanos(self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// From seconds as `f64` (rounded to the nanosecond).
    pub fn from_secs_f64(secs: f64) -> Self {
        Time::from_nanos((secs * 1e9).round() as i64)
    }

    /// Seconds as `f64`.
    pub fn as_secs_f64(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The current system (wall-clock) time.
    pub fn now() -> Self {
        match std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            Ok(d) => Time::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX)),
            Err(e) => Time::from_nanos(-i64::try_from(e.duration().as_nanos()).unwrap_or(i64::MAX)),
        }
    }
}
