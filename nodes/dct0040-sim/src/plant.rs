//! The simulated robot: three motors, three self-locking lead screws and the 3-PUU platform,
//! integrated at [`PLANT_RATE_HZ`] with the dynamics of `cpr_model`.
//!
//! # Equations
//! In screw-angle coordinates θ (rad), with M(θ), c(θ, θ̇), G(θ) from
//! [`cpr_model::dynamics::dynamics_at_screw_state`] evaluated on the *plant's* parameters
//! (the controller's model, optionally with a [`Mismatch`]):
//!
//! M θ̈ + c θ̇ + G = τ_m − τ_f + τ_c
//!
//! - τ_m: motor torque applied by the drive (clamped to its limit, zero when disabled).
//! - τ_f = b θ̇ + τ_C tanh(θ̇ / ω_s): screw/motor friction of the mismatch (0 by default).
//! - τ_c = r J⁻ᵀ F: the chest force F = (0, 0, F_z) on the platform as screw torques, with
//!   r = `torque_per_nut_force` (eq 20) and J the velocity Jacobian (ḋ = J ṗ). This follows
//!   from the virtual work F·δp = F·J⁻¹ δd that `cpr_model::dynamics` uses for gravity
//!   (there G = r J⁻ᵀ (m̂_p g ẑ) sits on the left, i.e. the weight −m̂_p g ẑ on the right).
//!   Checked by a power balance in the tests.
//!
//! Power: multiplying by θ̇, θ̇·(M θ̈ + c θ̇ + G) = (r/k) d/dt (T + V) with k = p/(2π), so
//! d/dt (T + V) = (k/r) θ̇·τ_m − (k/r) θ̇·τ_f + F·ṗ. The plant accumulates each of these
//! works ([`Works`]) so a test can hold ΔE against them.
//!
//! # Self-locking screws ([`LockingMode`])
//! A self-locking screw carries power from the motor to the load and not back. The paper's
//! model τ = r f (eq 20) does not have that property on its own: at τ = 0 gravity would
//! accelerate the platform down. The plant adds the lock as a constraint on an axis:
//! a **locked** axis has θ̇_i = 0 and θ̈_i = 0; the screw supplies whatever nut force that
//! takes. The other axes move with the reduced system M_FF θ̈_F = (τ − c θ̇ − G)_F. When an
//! axis locks while moving, it stops at once (the thread friction of a self-locking screw is
//! far larger than what the small nut/platform inertia can sustain): a constraint impulse
//! on the locked coordinates only, so M_FF Δθ̇_F = M_FL θ̇_L⁻, Δθ̇_L = −θ̇_L⁻ (inelastic; the
//! kinetic energy lost is counted in [`Works::lock_loss`]).
//!
//! When does an axis lock?
//! - [`LockingMode::Hold`] (default): when its motor produces no torque, |τ_m,i| ≤ deadband
//!   (0 by default: exactly zero, which is what the drive applies when disabled, tripped,
//!   e-stopped or told 0). With any other torque the axis follows the model exactly, so a
//!   computed-torque controller sees the plant it was designed for (eq 32 holds) in every
//!   phase, including lowering under gravity.
//! - [`LockingMode::Power`]: the strict one-way transmission. A moving axis locks as soon
//!   as the model would make the load drive the motor (τ_m,i θ̇_i ≤ 0); a locked axis
//!   unlocks only when the motion its motor torque would start has the motor's sign
//!   (τ_m,i θ̈_i > 0). This is the physics of a friction-dominated screw, but it departs
//!   from the controller's model whenever the model itself lowers a load against a
//!   holding torque (e.g. a free-air downstroke slower than free fall, or a recoil the
//!   chest drives), so eq 32 does not hold there.
//! - [`LockingMode::Off`]: no lock (the paper's model, back-drivable; for energy tests).
//!
//! End stops: a nut at |d_i| ≥ S is held at the stop while its net acceleration points
//! outward, and an outward velocity is stopped like a lock (also counted in `lock_loss`).
//!
//! # Integrator
//! Classical RK4 with a fixed step of 50 µs; the lock set is constant within a step. With
//! no torque, no friction, no lock and an undamped chest the total energy drift over 10 s
//! is below 1e-6 J for a 0.018 J bounce (measured 3.9e-8 J, i.e. 2e-6 relative; the
//! error comes from steps that straddle the contact at D = 0; see `tests/plant.rs`).

// Three axes, indexed in step across several arrays: index loops read best here.
#![allow(clippy::needless_range_loop)]

use crate::chest::ChestModel;
use cpr_model::dynamics::{
    dynamics_at_screw_state, forward_terms, kinetic_energy, potential_energy, ForwardTerms,
};
use cpr_model::{ModelError, RobotModel, RobotParams};
use nalgebra::{Matrix3, Vector3};

/// Rate of the plant integrator (the drive's current loop), Hz.
pub const PLANT_RATE_HZ: f64 = 20_000.0;
/// Fixed integrator step, s.
pub const PLANT_DT: f64 = 1.0 / PLANT_RATE_HZ;

/// How the lead screws lock (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LockingMode {
    /// Lock an axis whose motor torque magnitude is at most `deadband_nm` (default 0).
    Hold {
        /// Torque magnitude at or below which the motor counts as producing none, N·m.
        deadband_nm: f64,
    },
    /// Strict one-way power transmission (never load → motor).
    Power,
    /// No lock: back-drivable screws (the bare model).
    Off,
}

impl Default for LockingMode {
    fn default() -> Self {
        LockingMode::Hold { deadband_nm: 0.0 }
    }
}

impl LockingMode {
    /// Parses `hold`, `hold:DEADBAND_NM`, `power` or `off`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let t = text.trim();
        match t {
            "hold" => Ok(LockingMode::default()),
            "power" => Ok(LockingMode::Power),
            "off" => Ok(LockingMode::Off),
            _ => match t.strip_prefix("hold:") {
                Some(v) => match v.parse::<f64>() {
                    Ok(d) if d.is_finite() && d >= 0.0 => Ok(LockingMode::Hold { deadband_nm: d }),
                    _ => Err(format!(
                        "deadband `{v}` is not a finite torque >= 0 N·m (e.g. hold:1e-4)"
                    )),
                },
                None => Err(format!(
                    "`{t}` is not a locking mode (hold, hold:DEADBAND_NM, power, off)"
                )),
            },
        }
    }
}

/// Differences between the plant and the controller's model (none by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mismatch {
    /// Factor on the platform mass m_p.
    pub platform_mass: f64,
    /// Factor on the nut mass m_s.
    pub nut_mass: f64,
    /// Factor on the leg mass m_l.
    pub leg_mass: f64,
    /// Extra mass carried by the platform, kg.
    pub payload_kg: f64,
    /// Viscous friction b per axis, N·m·s/rad (τ_f = b θ̇).
    pub viscous_friction: f64,
    /// Coulomb friction τ_C per axis, N·m (τ_f = τ_C tanh(θ̇ / ω_s)).
    pub coulomb_friction: f64,
    /// Stiction τ_S ≥ τ_C per axis, N·m: the friction at rest, falling to τ_C above the
    /// Stribeck speed (τ_f = b θ̇ + (τ_C + (τ_S − τ_C) e^(−(θ̇/ω_St)²)) tanh(θ̇ / ω_s));
    /// 0: no stiction.
    pub stiction: f64,
    /// Stribeck speed ω_St, rad/s.
    pub stribeck_speed: f64,
    /// Time constant of the drive's current loop, s: the applied torque follows the
    /// commanded one as a first-order lag (0: at once).
    pub current_lag_s: f64,
    /// Torque ripple, fraction of the applied torque: τ (1 + a sin(n θ)).
    pub torque_ripple: f64,
    /// Ripple periods n per screw revolution.
    pub ripple_per_rev: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Mismatch {
            platform_mass: 1.0,
            nut_mass: 1.0,
            leg_mass: 1.0,
            payload_kg: 0.0,
            viscous_friction: 0.0,
            coulomb_friction: 0.0,
            stiction: 0.0,
            stribeck_speed: 5.0,
            current_lag_s: 0.0,
            torque_ripple: 0.0,
            ripple_per_rev: 6.0,
        }
    }
}

impl Mismatch {
    /// A plant the controller does not know (`--plant realistic`). Each default is this
    /// crate's choice of a plausible value for a small brushless motor on a 3 mm-lead screw
    /// (the model's thread friction, eq 20, is already in the controller's model; these come
    /// on top):
    /// - viscous friction b = 2e-5 N·m·s/rad (bearings, seals: 8 mN·m at 400 rad/s, the
    ///   screw speed of a 53 mm stroke at 102 /min);
    /// - Coulomb friction τ_C = 0.01 N·m (2 % of the 0.5 N·m torque limit) and stiction
    ///   τ_S = 0.015 N·m with a Stribeck speed of 5 rad/s;
    /// - a current loop of 0.2 ms time constant (≈ 800 Hz bandwidth);
    /// - torque ripple of 2 %, 6 periods per revolution.
    ///
    /// The encoder is quantised to the drive's counts (16 384 a revolution) in every plant.
    pub fn realistic() -> Self {
        Mismatch {
            viscous_friction: 2e-5,
            coulomb_friction: 0.01,
            stiction: 0.015,
            stribeck_speed: 5.0,
            current_lag_s: 2e-4,
            torque_ripple: 0.02,
            ripple_per_rev: 6.0,
            ..Mismatch::default()
        }
    }

    /// Friction torque of one axis at screw rate `rate` (rad/s), N·m, with the Coulomb term
    /// regularised over `velocity_scale` (rad/s): b θ̇ + (τ_C + (τ_S − τ_C) e^(−(θ̇/ω_St)²))
    /// tanh(θ̇ / ω_s).
    pub fn friction_torque(&self, rate: f64, velocity_scale: f64) -> f64 {
        let (tc, ts) = (self.coulomb_friction, self.stiction);
        let stribeck = if ts > tc {
            (ts - tc) * (-(rate / self.stribeck_speed.max(1e-9)).powi(2)).exp()
        } else {
            0.0
        };
        self.viscous_friction * rate + (tc + stribeck) * (rate / velocity_scale.max(1e-9)).tanh()
    }

    /// Parses `platform_mass=1.2,nut_mass=0.8,leg_mass=1,payload_kg=0.5,
    /// viscous_friction=1e-6,coulomb_friction=1e-3,stiction=..,stribeck_speed=..,
    /// current_lag_s=..,torque_ripple=..,ripple_per_rev=..` (any subset; mass entries are
    /// factors); the item `realistic` sets the friction, lag and ripple of
    /// [`Mismatch::realistic`] (later items override it).
    pub fn parse(spec: &str) -> Result<Self, String> {
        let mut m = Mismatch::default();
        m.merge(spec)?;
        Ok(m)
    }

    /// Applies the entries of `spec` on top of `self`.
    pub fn merge(&mut self, spec: &str) -> Result<(), String> {
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            if item == "realistic" {
                let r = Mismatch::realistic();
                self.viscous_friction = r.viscous_friction;
                self.coulomb_friction = r.coulomb_friction;
                self.stiction = r.stiction;
                self.stribeck_speed = r.stribeck_speed;
                self.current_lag_s = r.current_lag_s;
                self.torque_ripple = r.torque_ripple;
                self.ripple_per_rev = r.ripple_per_rev;
                continue;
            }
            let Some((key, value)) = item.split_once('=') else {
                return Err(format!("`{item}` is not KEY=VALUE"));
            };
            let v: f64 = value
                .trim()
                .parse()
                .map_err(|_| format!("`{value}` (for {key}) is not a number"))?;
            if !v.is_finite() || v < 0.0 {
                return Err(format!("{key}={value}: must be finite and >= 0"));
            }
            let slot = match key.trim() {
                "platform_mass" => &mut self.platform_mass,
                "nut_mass" => &mut self.nut_mass,
                "leg_mass" => &mut self.leg_mass,
                "payload_kg" => &mut self.payload_kg,
                "viscous_friction" => &mut self.viscous_friction,
                "coulomb_friction" => &mut self.coulomb_friction,
                "stiction" => &mut self.stiction,
                "stribeck_speed" => &mut self.stribeck_speed,
                "current_lag_s" => &mut self.current_lag_s,
                "torque_ripple" => &mut self.torque_ripple,
                "ripple_per_rev" => &mut self.ripple_per_rev,
                other => {
                    return Err(format!(
                        "unknown key `{other}` (platform_mass, nut_mass, leg_mass, payload_kg, \
                         viscous_friction, coulomb_friction, stiction, stribeck_speed, \
                         current_lag_s, torque_ripple, ripple_per_rev)"
                    ))
                }
            };
            *slot = v;
        }
        Ok(())
    }

    /// The plant's parameters: the model's with the factors and the payload applied.
    pub fn apply(&self, params: &RobotParams) -> RobotParams {
        let mut p = *params;
        p.dynamics.platform_mass = p.dynamics.platform_mass * self.platform_mass + self.payload_kg;
        p.dynamics.nut_mass *= self.nut_mass;
        p.dynamics.leg_mass *= self.leg_mass;
        p
    }
}

/// Everything the plant is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig {
    /// The controller's model parameters (the bridge/controller use the same file).
    pub params: RobotParams,
    /// Plant − model differences.
    pub mismatch: Mismatch,
    /// Self-locking behaviour.
    pub locking: LockingMode,
    /// Optional chest contact.
    pub chest: Option<ChestModel>,
    /// Velocity scale ω_s of the regularised Coulomb friction, rad/s.
    pub coulomb_velocity_scale: f64,
    /// End stops at |d_i| = S.
    pub end_stops: bool,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            params: RobotParams::prototype(),
            mismatch: Mismatch::default(),
            locking: LockingMode::default(),
            chest: None,
            coulomb_velocity_scale: 1.0,
            end_stops: true,
        }
    }
}

/// Work and losses accumulated since the plant was built (J, mechanism side).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Works {
    /// ∫ (k/r) θ̇·τ_m dt: work the motors did on the mechanism.
    pub motor: f64,
    /// ∫ −(k/r) θ̇·τ_f dt: work of the friction (≤ 0).
    pub friction: f64,
    /// ∫ F·ṗ dt: work of the chest force on the platform.
    pub chest_on_platform: f64,
    /// ∫ (F − F_elastic) Ḋ dt: energy dissipated in the chest (≥ 0).
    pub chest_dissipated: f64,
    /// Kinetic energy removed by locks and end stops.
    pub lock_loss: f64,
}

/// Energy of the mechanism and the chest (J).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// Kinetic energy T.
    pub kinetic: f64,
    /// Gravitational potential V.
    pub potential: f64,
    /// Elastic energy stored in the chest.
    pub chest_elastic: f64,
}

impl Energy {
    /// T + V (the mechanism alone).
    pub fn mechanical(&self) -> f64 {
        self.kinetic + self.potential
    }
    /// T + V + chest elastic.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential + self.chest_elastic
    }
}

/// Output of one evaluation of the equations of motion.
#[derive(Debug, Clone, Copy)]
struct Derivative {
    acceleration: Vector3<f64>,
    platform_position: Vector3<f64>,
    platform_velocity: Vector3<f64>,
    chest_force: f64,
    p_motor: f64,
    p_friction: f64,
    p_chest: f64,
    p_chest_diss: f64,
}

/// The model terms at one plant state (θ, θ̇).
type CachedDynamics = (Vector3<f64>, Vector3<f64>, ForwardTerms);

/// The simulated robot behind the drive.
#[derive(Debug, Clone)]
pub struct Plant {
    config: PlantConfig,
    model: RobotModel,
    nominal: RobotModel,
    time: f64,
    angles: Vector3<f64>,
    rates: Vector3<f64>,
    torque: Vector3<f64>,
    locked: [bool; 3],
    at_stop: [bool; 3],
    works: Works,
    fault: Option<ModelError>,
    last: Option<Derivative>,
    /// M, c, G, J at the state after the last step (θ, θ̇): the first RK4 stage of the next
    /// step and the queries between steps use them instead of evaluating them again.
    current: Option<CachedDynamics>,
    /// The chest as it is now (the configured one after `chest_compressions`).
    chest: Option<ChestModel>,
    /// Compressions of the chest so far: a press past [`COMPRESSION_COUNT_DEPTH`] and back
    /// above [`COMPRESSION_RELEASE_DEPTH`] counts one (for [`crate::chest::Softening`]).
    chest_compressions: u32,
    chest_pressed: bool,
    /// Torque the motors apply (the commanded one through the current loop's lag), N·m.
    applied: Vector3<f64>,
}

/// Platform depth into the chest (m) past which a press counts as a compression.
pub const COMPRESSION_COUNT_DEPTH: f64 = 0.020;
/// Depth (m) above which a counted press has been released.
pub const COMPRESSION_RELEASE_DEPTH: f64 = 0.005;

fn solve_reduced(
    mass: &Matrix3<f64>,
    rhs: &Vector3<f64>,
    held: [bool; 3],
) -> Result<Vector3<f64>, ModelError> {
    // Replace the rows/columns of held axes by identity rows with zero right-hand side.
    let mut m = *mass;
    let mut b = *rhs;
    for i in 0..3 {
        if held[i] {
            for j in 0..3 {
                m[(i, j)] = 0.0;
                m[(j, i)] = 0.0;
            }
            m[(i, i)] = 1.0;
            b[i] = 0.0;
        }
    }
    // Symmetric positive definite 3×3: the closed-form inverse is exact enough and several
    // times cheaper than a general factorisation; a failed one falls back to Cholesky.
    if let Some(inverse) = cpr_model::linalg::inverse3(&m) {
        let x = inverse * b;
        if x.iter().all(|c| c.is_finite()) {
            return Ok(x);
        }
    }
    m.cholesky()
        .map(|c| c.solve(&b))
        .ok_or(ModelError::Singular)
}

impl Plant {
    /// A plant at the model's home position, at rest, with no torque.
    pub fn new(config: PlantConfig) -> Result<Self, ModelError> {
        let nominal = RobotModel::new(config.params)?;
        let model = RobotModel::new(config.mismatch.apply(&config.params))?;
        let mut plant = Plant {
            config,
            model,
            nominal,
            time: 0.0,
            angles: Vector3::zeros(),
            rates: Vector3::zeros(),
            torque: Vector3::zeros(),
            locked: [false; 3],
            at_stop: [false; 3],
            works: Works::default(),
            fault: None,
            last: None,
            current: None,
            chest: config.chest,
            chest_compressions: 0,
            chest_pressed: false,
            applied: Vector3::zeros(),
        };
        plant.update_locks();
        Ok(plant)
    }

    /// The plant's own model (the controller's model with the mismatch applied).
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The controller's model (no mismatch).
    pub fn nominal_model(&self) -> &RobotModel {
        &self.nominal
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// Replaces the chest (None: no contact).
    pub fn set_chest(&mut self, chest: Option<ChestModel>) {
        self.config.chest = chest;
        self.chest = chest;
        self.chest_compressions = 0;
        self.chest_pressed = false;
        self.last = None;
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Screw angles θ, rad.
    pub fn screw_angles(&self) -> Vector3<f64> {
        self.angles
    }

    /// Screw rates θ̇, rad/s.
    pub fn screw_rates(&self) -> Vector3<f64> {
        self.rates
    }

    /// Motor torques applied now, N·m.
    pub fn torque(&self) -> Vector3<f64> {
        self.torque
    }

    /// Which axes are held by their self-locking screw.
    pub fn locked(&self) -> [bool; 3] {
        self.locked
    }

    /// Which nuts sit at an end stop (|d_i| ≥ S).
    pub fn at_end_stop(&self) -> [bool; 3] {
        self.at_stop
    }

    /// Accumulated works.
    pub fn works(&self) -> Works {
        self.works
    }

    /// The model error that froze the plant, if any (it then holds still).
    pub fn fault(&self) -> Option<ModelError> {
        self.fault
    }

    /// Sets the state (θ, θ̇) directly (tests, initial conditions). Fails if FK fails.
    pub fn set_state(
        &mut self,
        angles: Vector3<f64>,
        rates: Vector3<f64>,
    ) -> Result<(), ModelError> {
        dynamics_at_screw_state(&self.model, &angles, &rates)?;
        self.angles = angles;
        self.rates = rates;
        self.fault = None;
        self.last = None;
        // No impulse here: the caller asked for these rates. Locks are re-evaluated at the
        // next step.
        self.locked = [false; 3];
        Ok(())
    }

    /// Sets the motor torques (the drive has already clamped them).
    pub fn set_torque(&mut self, torque: Vector3<f64>) {
        self.torque = if torque.iter().all(|t| t.is_finite()) {
            torque
        } else {
            Vector3::zeros()
        };
    }

    /// M, c, G at (θ, θ̇), from the cache when it holds exactly that state.
    fn dynamics(
        &self,
        angles: &Vector3<f64>,
        rates: &Vector3<f64>,
    ) -> Result<ForwardTerms, ModelError> {
        if let Some((a, r, d)) = &self.current {
            if a == angles && r == rates {
                return Ok(*d);
            }
        }
        forward_terms(&self.model, angles, rates)
    }

    /// Platform position from FK of the plant's screw angles, m (cpr_base).
    pub fn platform_position(&self) -> Option<Vector3<f64>> {
        self.dynamics(&self.angles, &self.rates)
            .ok()
            .map(|d| d.configuration.platform_position)
    }

    /// Platform velocity, m/s.
    pub fn platform_velocity(&self) -> Option<Vector3<f64>> {
        self.dynamics(&self.angles, &self.rates)
            .ok()
            .map(|d| d.platform_velocity)
    }

    /// Chest force on the platform along +z now, N (0 without a chest or out of contact).
    pub fn chest_force(&self) -> f64 {
        match (
            self.chest,
            self.platform_position(),
            self.platform_velocity(),
        ) {
            (Some(c), Some(p), Some(v)) => c.force_at(p.z, v.z),
            _ => 0.0,
        }
    }

    /// Chest depth D now, m (None without a chest).
    pub fn chest_depth(&self) -> Option<f64> {
        match (self.chest, self.platform_position()) {
            (Some(c), Some(p)) => Some(c.depth(p.z)),
            _ => None,
        }
    }

    /// Energy now.
    pub fn energy(&self) -> Energy {
        match self.dynamics(&self.angles, &self.rates) {
            Ok(d) => {
                let k = self.model.nut_travel_per_radian;
                let p = d.configuration.platform_position;
                Energy {
                    kinetic: kinetic_energy(&self.model, &(self.rates * k), &d.platform_velocity),
                    potential: potential_energy(&self.model, &d.configuration),
                    chest_elastic: self
                        .chest
                        .map(|c| c.elastic_energy(c.depth(p.z)))
                        .unwrap_or(0.0),
                }
            }
            Err(_) => Energy::default(),
        }
    }

    /// θ̈ the plant has now (with the current locks), rad/s².
    pub fn acceleration(&self) -> Result<Vector3<f64>, ModelError> {
        self.derivative(&self.angles, &self.rates, self.held())
            .map(|d| d.acceleration)
    }

    /// θ̈ with every axis free (no lock, no end stop), rad/s²: the plant's equation of
    /// motion alone.
    pub fn free_acceleration(&self) -> Result<Vector3<f64>, ModelError> {
        self.derivative(&self.angles, &self.rates, [false; 3])
            .map(|d| d.acceleration)
    }

    fn held(&self) -> [bool; 3] {
        [0, 1, 2].map(|i| self.locked[i] || self.at_stop[i])
    }

    fn friction(&self, rates: &Vector3<f64>) -> Vector3<f64> {
        let m = &self.config.mismatch;
        if m.viscous_friction == 0.0 && m.coulomb_friction == 0.0 && m.stiction == 0.0 {
            return Vector3::zeros();
        }
        let ws = self.config.coulomb_velocity_scale;
        rates.map(|w| m.friction_torque(w, ws))
    }

    /// Torque the motors apply now (the commanded torque through the current loop's lag,
    /// before ripple), N·m.
    pub fn applied_torque(&self) -> Vector3<f64> {
        if self.config.mismatch.current_lag_s > 0.0 {
            self.applied
        } else {
            self.torque
        }
    }

    /// The motor torque on the mechanism at screw angles θ: the applied torque with its
    /// ripple (the commanded one at once without a current lag).
    fn motor_torque(&self, angles: &Vector3<f64>) -> Vector3<f64> {
        let m = &self.config.mismatch;
        let base = self.applied_torque();
        if m.torque_ripple == 0.0 {
            return base;
        }
        Vector3::from_fn(|i, _| {
            base[i] * (1.0 + m.torque_ripple * (m.ripple_per_rev * angles[i]).sin())
        })
    }

    fn derivative(
        &self,
        angles: &Vector3<f64>,
        rates: &Vector3<f64>,
        held: [bool; 3],
    ) -> Result<Derivative, ModelError> {
        let mut rates = *rates;
        for i in 0..3 {
            if held[i] {
                rates[i] = 0.0;
            }
        }
        let d = self.dynamics(angles, &rates)?;
        let r = self.model.torque_per_nut_force;
        let k = self.model.nut_travel_per_radian;
        let p = d.configuration.platform_position;
        let v = d.platform_velocity;
        let (chest_force, chest_torque, p_chest_diss) = match self.chest {
            Some(c) if c.depth(p.z) > 0.0 => {
                let depth = c.depth(p.z);
                let f = c.force(depth, -v.z);
                let tau = d.jacobian_inverse.transpose() * Vector3::new(0.0, 0.0, f) * r;
                (f, tau, (f - c.elastic_force(depth)) * (-v.z))
            }
            _ => (0.0, Vector3::zeros(), 0.0),
        };
        let friction = self.friction(&rates);
        let motor = self.motor_torque(angles);
        let rhs = motor - friction + chest_torque - d.bias;
        let acceleration = solve_reduced(&d.mass, &rhs, held)?;
        Ok(Derivative {
            acceleration,
            platform_position: p,
            platform_velocity: v,
            chest_force,
            p_motor: k / r * rates.dot(&motor),
            p_friction: -k / r * rates.dot(&friction),
            p_chest: chest_force * v.z,
            p_chest_diss,
        })
    }

    /// Stops the axes in `stop` at once (constraint impulse on those coordinates only).
    fn impulsive_stop(&mut self, stop: [bool; 3]) {
        if !stop.iter().any(|s| *s) {
            return;
        }
        let Ok(d) = dynamics_at_screw_state(&self.model, &self.angles, &self.rates) else {
            self.rates = Vector3::zeros();
            return;
        };
        let before = self.energy().kinetic;
        let m = d.mass;
        // Δθ̇_L = −θ̇_L; M_FF Δθ̇_F = −M_FL Δθ̇_L.
        let mut dl = Vector3::zeros();
        for i in 0..3 {
            if stop[i] {
                dl[i] = -self.rates[i];
            }
        }
        let held = [0, 1, 2].map(|i| stop[i] || self.locked[i] || self.at_stop[i]);
        let rhs = -(m * dl);
        let df = solve_reduced(&m, &rhs, held).unwrap_or_else(|_| Vector3::zeros());
        for i in 0..3 {
            if held[i] {
                self.rates[i] = 0.0;
            } else {
                self.rates[i] += df[i];
            }
        }
        let after = self.energy().kinetic;
        self.works.lock_loss += (before - after).max(0.0);
    }

    /// Re-evaluates which axes are locked; stops those that just locked.
    fn update_locks(&mut self) {
        let new_locked = match self.config.locking {
            LockingMode::Off => [false; 3],
            LockingMode::Hold { deadband_nm } => {
                [0, 1, 2].map(|i| self.torque[i].abs() <= deadband_nm)
            }
            LockingMode::Power => {
                let mut locked = self.locked;
                for i in 0..3 {
                    let tau = self.torque[i];
                    let w = self.rates[i];
                    if tau == 0.0 || tau * w < 0.0 {
                        // No motor power, or the load drives the motor: lock.
                        locked[i] = true;
                    } else if w == 0.0 {
                        // At rest: free only if the motion this torque starts has the
                        // motor's sign (the motor, not the load, drives it).
                        let mut held = [0, 1, 2].map(|j| locked[j] || self.at_stop[j]);
                        held[i] = false;
                        let a = self
                            .derivative(&self.angles, &self.rates, held)
                            .map(|d| d.acceleration[i])
                            .unwrap_or(0.0);
                        locked[i] = a * tau <= 0.0;
                    } else {
                        // Moving with the motor driving.
                        locked[i] = false;
                    }
                }
                locked
            }
        };
        let newly = [0, 1, 2].map(|i| new_locked[i] && !self.locked[i] && self.rates[i] != 0.0);
        self.locked = new_locked;
        self.impulsive_stop(newly);
        for i in 0..3 {
            if self.locked[i] {
                self.rates[i] = 0.0;
            }
        }
    }

    /// End stops: clamp |d_i| ≤ S, stop outward motion, hold while pushed outward.
    fn update_end_stops(&mut self) {
        if !self.config.end_stops {
            self.at_stop = [false; 3];
            return;
        }
        let s = self.model.params.geometry.half_stroke;
        let k = self.model.nut_travel_per_radian;
        let limit = s / k;
        let mut stop = [false; 3];
        for i in 0..3 {
            let th = self.angles[i];
            if th.abs() >= limit {
                self.angles[i] = th.clamp(-limit, limit);
                if self.rates[i] * th.signum() > 0.0 {
                    stop[i] = true;
                }
            }
        }
        self.impulsive_stop(stop);
        for i in 0..3 {
            if stop[i] {
                self.rates[i] = 0.0;
            }
        }
        // Which nuts are at the stop and pushed outward (held for the next step)?
        let mut at = [false; 3];
        for i in 0..3 {
            if self.angles[i].abs() >= limit * (1.0 - 1e-12) {
                at[i] = true;
            }
        }
        if at.iter().any(|a| *a) {
            // Release the nuts whose acceleration (stops not applied) points inward.
            if let Ok(d) = self.derivative(&self.angles, &self.rates, self.locked) {
                for i in 0..3 {
                    if at[i] && d.acceleration[i] * self.angles[i].signum() < 0.0 {
                        at[i] = false;
                    }
                }
            }
        }
        self.at_stop = at;
    }

    /// Counts a compression when a press past [`COMPRESSION_COUNT_DEPTH`] is released, and
    /// softens the chest by it.
    fn count_compression(&mut self, platform_z: f64) {
        let Some(configured) = self.config.chest else {
            return;
        };
        let depth = configured.depth(platform_z);
        if !self.chest_pressed && depth > COMPRESSION_COUNT_DEPTH {
            self.chest_pressed = true;
        } else if self.chest_pressed && depth < COMPRESSION_RELEASE_DEPTH {
            self.chest_pressed = false;
            self.chest_compressions += 1;
            self.chest = Some(configured.after_compressions(self.chest_compressions));
        }
    }

    /// Compressions the chest has had (module docs of [`crate::chest`]).
    pub fn chest_compressions(&self) -> u32 {
        self.chest_compressions
    }

    /// The chest as it is now (softened by the compressions so far).
    pub fn chest(&self) -> Option<ChestModel> {
        self.chest
    }

    /// One fixed step of [`PLANT_DT`].
    pub fn step(&mut self) {
        self.step_by(PLANT_DT);
    }

    fn step_by(&mut self, h: f64) {
        if self.fault.is_some() {
            self.time += h;
            return;
        }
        self.update_locks();
        let lag = self.config.mismatch.current_lag_s;
        if lag > 0.0 {
            // Exact first-order step over h; a motor the drive switches off has no current.
            let a = 1.0 - (-h / lag).exp();
            self.applied += (self.torque - self.applied) * a;
            for i in 0..3 {
                if self.torque[i] == 0.0 && self.locked[i] {
                    self.applied[i] = 0.0;
                }
            }
        }
        let held = self.held();
        let th0 = self.angles;
        let mut w0 = self.rates;
        for i in 0..3 {
            if held[i] {
                w0[i] = 0.0;
            }
        }
        let eval = |th: &Vector3<f64>, w: &Vector3<f64>| self.derivative(th, w, held);
        let result = (|| {
            let k1 = eval(&th0, &w0)?;
            let th2 = th0 + w0 * (0.5 * h);
            let w2 = w0 + k1.acceleration * (0.5 * h);
            let k2 = eval(&th2, &w2)?;
            let th3 = th0 + w2 * (0.5 * h);
            let w3 = w0 + k2.acceleration * (0.5 * h);
            let k3 = eval(&th3, &w3)?;
            let th4 = th0 + w3 * h;
            let w4 = w0 + k3.acceleration * h;
            let k4 = eval(&th4, &w4)?;
            let th = th0 + (w0 + w2 * 2.0 + w3 * 2.0 + w4) * (h / 6.0);
            let w = w0
                + (k1.acceleration
                    + k2.acceleration * 2.0
                    + k3.acceleration * 2.0
                    + k4.acceleration)
                    * (h / 6.0);
            let avg = |f: fn(&Derivative) -> f64| {
                (f(&k1) + 2.0 * f(&k2) + 2.0 * f(&k3) + f(&k4)) * (h / 6.0)
            };
            let dw = Works {
                motor: avg(|d| d.p_motor),
                friction: avg(|d| d.p_friction),
                chest_on_platform: avg(|d| d.p_chest),
                chest_dissipated: avg(|d| d.p_chest_diss),
                lock_loss: 0.0,
            };
            Ok::<_, ModelError>((th, w, dw, k4))
        })();
        match result {
            Ok((th, mut w, dw, k4)) => {
                for i in 0..3 {
                    if held[i] {
                        w[i] = 0.0;
                    }
                }
                self.angles = th;
                self.rates = w;
                self.works.motor += dw.motor;
                self.works.friction += dw.friction;
                self.works.chest_on_platform += dw.chest_on_platform;
                self.works.chest_dissipated += dw.chest_dissipated;
                self.last = Some(k4);
                self.count_compression(k4.platform_position.z);
                self.update_end_stops();
                match forward_terms(&self.model, &self.angles, &self.rates) {
                    Ok(d) => self.current = Some((self.angles, self.rates, d)),
                    Err(_) => {
                        // Out of the model's reach: freeze rather than produce NaN.
                        self.fault = Some(ModelError::UnreachableJoints);
                        self.rates = Vector3::zeros();
                        self.current = None;
                    }
                }
            }
            Err(e) => {
                self.fault = Some(e);
                self.rates = Vector3::zeros();
            }
        }
        self.time += h;
    }

    /// Steps until `time() >= t - PLANT_DT/2` (whole steps only).
    pub fn advance_to(&mut self, t: f64) {
        while self.time + 0.5 * PLANT_DT < t {
            self.step();
        }
    }

    /// Chest force of the last step's final stage, N (cheap; for status readouts).
    pub fn last_chest_force(&self) -> f64 {
        self.last.map(|d| d.chest_force).unwrap_or(0.0)
    }

    /// Platform velocity from the last step's final stage (cheap).
    pub fn last_platform_velocity(&self) -> Option<Vector3<f64>> {
        self.last.map(|d| d.platform_velocity)
    }

    /// Platform position from the last step's final stage (cheap).
    pub fn last_platform_position(&self) -> Option<Vector3<f64>> {
        self.last.map(|d| d.platform_position)
    }
}
