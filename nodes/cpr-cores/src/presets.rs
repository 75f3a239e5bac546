//! How the simulated stack is set up for each run mode, in one place: `cpr-launch sim
//! --mode M` (the DDS processes) and `cpr-sim run --mode M` (lock-step) both read it.
//!
//! Against the chest the paper's PD (K_P = 625, K_D = 50 on the tiny joint inertia of eq 24)
//! is far too soft: compressions run at ω_n = 100 rad/s (K_P = 10⁴, K_D = 200, critically
//! damped) with the load observer; eq 33 runs with the paper's gains, in free motion as in
//! the paper (its lowest point, z = −130 mm, would touch the chest at −128 mm).

/// Where the simulated chest's surface is (m, cpr_base): Tsitlik's average adult chest,
/// 3.5 mm below the prototype's home position.
pub const SIM_CHEST_HEIGHT: f64 = -0.128;

/// The gains of compressions against the chest: ω_n = 100 rad/s, critically damped.
pub const CONTACT_GAINS: (f64, f64) = (10_000.0, 200.0);
/// The paper's gains (eq 32).
pub const PAPER_GAINS: (f64, f64) = (625.0, 50.0);

/// One run mode of the simulated stack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimMode {
    /// `cpr`, `paper-trajectory` or `idle`.
    pub name: &'static str,
    /// The trajectory's mode; `None`: the compression mode of the parameter file
    /// (continuous, 30:2 or 15:2; continuous when it gives none).
    pub trajectory_mode: Option<&'static str>,
    /// ADJUST on its own (descend to the chest, lock, start), or start eq 33 at once.
    pub auto_start: bool,
    /// K_P, K_D of the controller.
    pub gains: (f64, f64),
    /// The simulated chest; `None`: free motion.
    pub chest_height: Option<f64>,
}

/// The run modes.
pub const SIM_MODES: [SimMode; 3] = [
    SimMode {
        name: "cpr",
        trajectory_mode: None,
        auto_start: true,
        gains: CONTACT_GAINS,
        chest_height: Some(SIM_CHEST_HEIGHT),
    },
    SimMode {
        name: "paper-trajectory",
        trajectory_mode: Some("paper-trajectory"),
        auto_start: true,
        gains: PAPER_GAINS,
        chest_height: None,
    },
    SimMode {
        name: "idle",
        trajectory_mode: Some("idle"),
        auto_start: false,
        gains: PAPER_GAINS,
        chest_height: Some(SIM_CHEST_HEIGHT),
    },
];

/// The run mode called `name`.
pub fn sim_mode(name: &str) -> Option<SimMode> {
    SIM_MODES.into_iter().find(|m| m.name == name)
}

/// The compression mode a parameter file's `mode` value gives `cpr` runs (continuous,
/// 30:2 or 15:2), continuous otherwise.
pub fn compression_mode_of(value: Option<&str>) -> &'static str {
    match value {
        Some("30:2") => "30:2",
        Some("15:2") => "15:2",
        _ => "continuous",
    }
}
