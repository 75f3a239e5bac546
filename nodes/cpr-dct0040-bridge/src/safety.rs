//! The pure safety rules of the DDS side: validating effort commands, and the staleness
//! limit as a `Duration` for the diagnostics. Saturation and the per-cycle use of a command
//! (fresh, stale, rejected) are part of the drive session (`session.rs`).

use crate::session::staleness_limit_s;
use std::time::Duration;

/// Number of actuated axes (screws).
pub const AXES: usize = 3;

pub use crate::session::{validate_command, Rejection};

/// How old a command may become before the bridge replaces it by zero torque:
/// `timeout_cycles` control periods.
pub fn staleness_limit(timeout_cycles: u32, rate_hz: f64) -> Duration {
    Duration::from_secs_f64(staleness_limit_s(timeout_cycles, rate_hz))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_need_three_finite_torques() {
        assert_eq!(validate_command(&[0.1, -0.2, 0.3]), Ok([0.1, -0.2, 0.3]));
        assert_eq!(validate_command(&[]), Err(Rejection::WrongLength(0)));
        assert_eq!(
            validate_command(&[0.0, 0.0, 0.0, 0.0]),
            Err(Rejection::WrongLength(4))
        );
        assert_eq!(
            validate_command(&[0.0, f64::NAN, 0.0]),
            Err(Rejection::NonFinite { axis: 1 })
        );
        assert_eq!(
            validate_command(&[0.0, 0.0, f64::NEG_INFINITY]),
            Err(Rejection::NonFinite { axis: 2 })
        );
    }

    #[test]
    fn the_staleness_limit_is_a_number_of_control_periods() {
        assert_eq!(staleness_limit(3, 1000.0), Duration::from_millis(3));
        assert_eq!(staleness_limit(10, 500.0), Duration::from_millis(20));
        assert_eq!(staleness_limit(3, 0.0), Duration::ZERO);
        assert_eq!(staleness_limit(3, f64::NAN), Duration::ZERO);
    }
}
