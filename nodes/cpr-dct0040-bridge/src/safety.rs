//! The pure safety rules of the bridge: validating and saturating effort commands, deciding
//! when a command is stale. No I/O, no clock (times are passed in).

use std::time::Duration;

/// Number of actuated axes (screws).
pub const AXES: usize = 3;

/// Why an effort command was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    /// `data` did not hold exactly three torques.
    WrongLength(usize),
    /// A torque was NaN or infinite.
    NonFinite { axis: usize },
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::WrongLength(n) => write!(f, "expected 3 torques, got {n}"),
            Rejection::NonFinite { axis } => write!(f, "torque of axis {axis} is not finite"),
        }
    }
}

/// Checks an effort command (`std_msgs/Float64MultiArray.data`): exactly three finite
/// torques in N·m.
pub fn validate_command(data: &[f64]) -> Result<[f64; AXES], Rejection> {
    let torques: [f64; AXES] = data
        .try_into()
        .map_err(|_| Rejection::WrongLength(data.len()))?;
    match torques.iter().position(|t| !t.is_finite()) {
        Some(axis) => Err(Rejection::NonFinite { axis }),
        None => Ok(torques),
    }
}

/// Clamps each torque to ±`limit` (N·m). Returns the clamped torques and whether any was
/// clamped. A non-finite or negative limit gives zero torque.
pub fn saturate(torques: [f64; AXES], limit: f64) -> ([f64; AXES], bool) {
    if !(limit.is_finite() && limit >= 0.0) {
        return ([0.0; AXES], true);
    }
    let mut out = [0.0; AXES];
    let mut clamped = false;
    for (o, t) in out.iter_mut().zip(torques) {
        let c = if t.is_finite() {
            t.clamp(-limit, limit)
        } else {
            0.0
        };
        clamped |= c != t;
        *o = c;
    }
    (out, clamped)
}

/// How old a command may become before the bridge replaces it by zero torque:
/// `timeout_cycles` control periods.
pub fn staleness_limit(timeout_cycles: u32, rate_hz: f64) -> Duration {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Duration::ZERO;
    }
    Duration::from_secs_f64(f64::from(timeout_cycles) / rate_hz)
}

/// What the bridge does with the last received command in one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandUse {
    /// No command has arrived since start-up: zero torque.
    NoneYet,
    /// Fresh and valid: apply these (already saturated) torques.
    Apply([f64; AXES]),
    /// Older than the limit: zero torque.
    Stale,
    /// The last command was rejected (bad length / not finite): zero torque.
    Rejected,
}

impl CommandUse {
    /// Torques to send to the drive.
    pub fn torques(&self) -> [f64; AXES] {
        match self {
            CommandUse::Apply(t) => *t,
            _ => [0.0; AXES],
        }
    }
}

/// Decides the use of the latest command given its age (`None` if none ever arrived).
pub fn command_use(
    torques: [f64; AXES],
    rejected: bool,
    age: Option<Duration>,
    limit: Duration,
    torque_limit: f64,
) -> (CommandUse, bool) {
    match age {
        None => (CommandUse::NoneYet, false),
        Some(a) if a > limit => (CommandUse::Stale, false),
        Some(_) if rejected => (CommandUse::Rejected, false),
        Some(_) => {
            let (t, clamped) = saturate(torques, torque_limit);
            (CommandUse::Apply(t), clamped)
        }
    }
}

/// Tracks fresh → stale transitions (episodes) for the diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StaleTracker {
    stale: bool,
    /// Number of times commands went stale after having been fresh.
    pub episodes: u64,
}

impl StaleTracker {
    /// Feeds the use of this cycle; returns true on a fresh → stale transition.
    pub fn update(&mut self, used: &CommandUse) -> bool {
        let stale = matches!(used, CommandUse::Stale);
        let onset = stale && !self.stale;
        if onset {
            self.episodes += 1;
        }
        self.stale = stale;
        onset
    }

    /// Whether the last cycle used a stale command.
    pub fn is_stale(&self) -> bool {
        self.stale
    }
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
    fn saturation_is_per_axis() {
        assert_eq!(saturate([0.1, -0.2, 0.3], 0.5), ([0.1, -0.2, 0.3], false));
        assert_eq!(saturate([0.7, -0.9, 0.5], 0.5), ([0.5, -0.5, 0.5], true));
        assert_eq!(saturate([0.7, 0.0, 0.0], 0.0), ([0.0, 0.0, 0.0], true));
        assert_eq!(saturate([0.1, 0.0, 0.0], f64::NAN).0, [0.0; 3]);
        assert_eq!(saturate([0.1, 0.0, 0.0], -1.0).0, [0.0; 3]);
    }

    #[test]
    fn staleness_is_counted_in_cycles() {
        let limit = staleness_limit(3, 1000.0);
        assert_eq!(limit, Duration::from_millis(3));
        let ms = Duration::from_millis;
        let t = [0.2, 0.0, -0.9];
        assert_eq!(
            command_use(t, false, None, limit, 0.5).0,
            CommandUse::NoneYet
        );
        assert_eq!(
            command_use(t, false, Some(ms(1)), limit, 0.5),
            (CommandUse::Apply([0.2, 0.0, -0.5]), true)
        );
        assert_eq!(
            command_use(t, false, Some(ms(3)), limit, 0.5).0,
            CommandUse::Apply([0.2, 0.0, -0.5])
        );
        assert_eq!(
            command_use(t, false, Some(Duration::from_micros(3001)), limit, 0.5).0,
            CommandUse::Stale
        );
        assert_eq!(
            command_use(t, true, Some(ms(1)), limit, 0.5).0,
            CommandUse::Rejected
        );
        assert_eq!(CommandUse::Stale.torques(), [0.0; 3]);
        assert_eq!(CommandUse::Rejected.torques(), [0.0; 3]);
        assert_eq!(staleness_limit(3, 0.0), Duration::ZERO);
    }

    #[test]
    fn stale_episodes_recover_by_themselves() {
        let mut tr = StaleTracker::default();
        assert!(!tr.update(&CommandUse::NoneYet));
        assert!(!tr.update(&CommandUse::Apply([0.0; 3])));
        assert!(tr.update(&CommandUse::Stale));
        assert!(!tr.update(&CommandUse::Stale));
        assert!(tr.is_stale());
        assert!(!tr.update(&CommandUse::Apply([0.0; 3])));
        assert!(!tr.is_stale());
        assert!(tr.update(&CommandUse::Stale));
        assert_eq!(tr.episodes, 2);
    }
}
