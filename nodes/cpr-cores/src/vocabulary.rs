//! The vocabulary every part of the stack shares: the phases of a CPR session, the modes,
//! and the guideline ranges. The trajectory, the supervisor, the teleop tool and the bag
//! analysis all read phase and mode names through these types.

use std::fmt;

/// Phase of the session (the `CprStatus::PHASE_*` names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phase {
    Idle,
    Adjust,
    Active,
    Paused,
    Stopped,
}

impl Phase {
    /// Every phase, in the order of a session.
    pub const ALL: [Phase; 5] = [
        Phase::Idle,
        Phase::Adjust,
        Phase::Active,
        Phase::Paused,
        Phase::Stopped,
    ];

    /// The phase of a `CprStatus.phase` text.
    pub fn parse(name: &str) -> Option<Phase> {
        Phase::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Compressions (or the paper's trajectory) are running: ACTIVE or PAUSED.
    pub fn is_running(self) -> bool {
        matches!(self, Phase::Active | Phase::Paused)
    }

    pub fn name(self) -> &'static str {
        match self {
            Phase::Idle => "IDLE",
            Phase::Adjust => "ADJUST",
            Phase::Active => "ACTIVE",
            Phase::Paused => "PAUSED",
            Phase::Stopped => "STOPPED",
        }
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What the generator produces: compressions, the paper's trajectory, or nothing (teleop and
/// services only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Cpr(CompressionMode),
    Paper,
    Idle,
}

/// Names accepted by the `mode` parameter and `set_mode`.
pub const MODE_NAMES: [&str; 5] = ["continuous", "30:2", "15:2", "paper-trajectory", "idle"];

impl Mode {
    /// A mode name (`continuous`, `30:2`, `15:2`, `paper-trajectory`, `idle`).
    pub fn parse(name: &str) -> Option<Mode> {
        match name {
            "paper-trajectory" => Some(Mode::Paper),
            "idle" => Some(Mode::Idle),
            other => CompressionMode::parse(other).map(Mode::Cpr),
        }
    }

    /// The `CprStatus.mode` text.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Cpr(m) => m.name(),
            Mode::Paper => "paper-trajectory",
            Mode::Idle => "idle",
        }
    }
}

/// Compression mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CompressionMode {
    /// Compressions without pauses (advanced airway in place).
    Continuous,
    /// 30 compressions, then a ventilation pause (adult, one or two rescuers).
    ThirtyTwo,
    /// 15 compressions, then a ventilation pause (the paper's; paediatric, two rescuers).
    FifteenTwo,
}

impl CompressionMode {
    /// `continuous`, `30:2` or `15:2` (the `CprStatus::MODE_*` names).
    pub fn name(self) -> &'static str {
        match self {
            CompressionMode::Continuous => "continuous",
            CompressionMode::ThirtyTwo => "30:2",
            CompressionMode::FifteenTwo => "15:2",
        }
    }

    /// Parses a mode name.
    pub fn parse(name: &str) -> Option<CompressionMode> {
        match name {
            "continuous" => Some(CompressionMode::Continuous),
            "30:2" => Some(CompressionMode::ThirtyTwo),
            "15:2" => Some(CompressionMode::FifteenTwo),
            _ => None,
        }
    }

    /// Compressions per ventilation cycle; `None` when continuous.
    pub fn compressions_per_cycle(self) -> Option<u32> {
        match self {
            CompressionMode::Continuous => None,
            CompressionMode::ThirtyTwo => Some(30),
            CompressionMode::FifteenTwo => Some(15),
        }
    }
}

impl fmt::Display for CompressionMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Guideline range of the compression rate (1/min): ERC/AHA 2021.
pub const RATE_RANGE_PER_MIN: (f64, f64) = (100.0, 120.0);
/// Guideline range of the compression depth (m): ERC/AHA 2021.
pub const DEPTH_RANGE_M: (f64, f64) = (0.050, 0.060);
/// Range of the ventilation pause of 30:2 and 15:2 (s).
pub const VENTILATION_PAUSE_RANGE_S: (f64, f64) = (0.0, 10.0);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_to_what_they_name() {
        for p in Phase::ALL {
            assert_eq!(Phase::parse(p.name()), Some(p));
        }
        assert_eq!(
            Phase::parse("active"),
            None,
            "the names are upper case, as CprStatus"
        );
        for name in MODE_NAMES {
            assert_eq!(Mode::parse(name).map(Mode::name), Some(name));
        }
        assert!(Phase::Paused.is_running() && !Phase::Stopped.is_running());
    }
}
