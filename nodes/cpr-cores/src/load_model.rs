//! Load feed-forward: the chest's force on the platform, identified on line by recursive least
//! squares and predicted at the setpoint, so the controller pushes as the chest will resist
//! instead of after the observer has seen it.
//!
//! Why: the paper's joint inertia is tiny (eq 24), so the PD term of eq 31, scaled by M, is a
//! weak spring; the chest force (hundreds of newtons, changing within a stroke) is rejected
//! only by the load observer ([`crate::observer`]), whose first-order lag at 150 rad/s leaves
//! joint tracking errors of about 2 rad during compressions. With this model the observer
//! filters only what the model does not explain.
//!
//! The model is the force along z (N, +z up: the chest pushes the platform up) as a function
//! of the platform's height z and speed ż, with s = (z − z₀)/0.05 m and v = ż/(0.5 m/s) about
//! the height z₀ of the first contact, in two parts fitted together:
//!
//! F = a tanh(ż/5 mm/s)  +  c(z) (θ₀ + θ₁ s + θ₂ s² + (θ₃ + θ₄ s) v + (θ₅ + θ₆ s) v⁺),
//!
//! v⁺ = max(v, 0).
//!
//! The first part is the drive train's Coulomb friction, which flips with the direction of
//! motion everywhere, as the load observer sees it at the platform (what changes slowly, a
//! viscous term or an error of the gravity terms, the observer follows without lag). The
//! second is the chest, fitted on contact samples and predicted (c = 1) at or below the
//! contact surface: Tsitlik's spring βD + γD² (D = depth below the surface, quadratic in z)
//! and a damping that grows with depth (Gruben) and is larger in recoil than in compression
//! (Tsitlik), the chest models of `dct0040-sim`. The surface is the highest height at which
//! the force beyond the drive-train part exceeded [`CONTACT_FORCE`]; it does not move while
//! the platform rests near it, so a hold there sees a steady prediction. The chest part of a
//! prediction is never negative and at most [`FORCE_MARGIN`] × the largest chest force
//! measured; the drive-train part at most [`DRIVE_TRAIN_LIMIT`]. A forgetting
//! factor follows the chest as it softens, stroke by stroke. Fixed size, no allocation.

use nalgebra::{SMatrix, SVector};

const REGRESSORS: usize = 8;
type Regressor = SVector<f64, REGRESSORS>;

/// Upward force beyond the drive-train part above which a sample is contact (N).
pub const CONTACT_FORCE: f64 = 30.0;
/// Contact samples before the model is used: about two strokes' contact at 1 kHz.
pub const MIN_CONTACT_SAMPLES: u64 = 400;
/// Contact samples over which the prediction is then faded in (about five strokes): the
/// strokes' timing changes by a fraction of a millisecond per stroke, not at once.
pub const FADE_IN_SAMPLES: u64 = 1500;
/// The chest part of a prediction is at most this many times the largest chest force seen.
pub const FORCE_MARGIN: f64 = 1.2;
/// Bound of the drive-train part of a prediction (N): several times the prototype's friction.
pub const DRIVE_TRAIN_LIMIT: f64 = 300.0;
const DEPTH_SCALE: f64 = 0.05;
const SPEED_SCALE: f64 = 0.5;
/// Speed over which the Coulomb-friction regressor changes sign (m/s).
const COULOMB_SPEED: f64 = 0.005;
/// Prior variance of each parameter (N²): a prior standard deviation of 1 kN.
const INITIAL_COVARIANCE: f64 = 1e6;
/// Bound of the covariance's trace (N²), against wind-up with forgetting.
const MAX_COVARIANCE_TRACE: f64 = 8e6;

/// What the model says about the chest, for /diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChestEstimate {
    /// Height of the contact surface (m, cpr_base).
    pub contact_top_z: f64,
    /// Height of the lowest contact seen (m).
    pub contact_bottom_z: f64,
    /// Predicted static chest force at the lowest contact (N).
    pub force_at_bottom: f64,
    /// Static stiffness −∂F/∂z at the lowest contact (N/m).
    pub stiffness_at_bottom: f64,
    /// The drive train's Coulomb friction seen at the platform (N).
    pub coulomb_force: f64,
    /// RMS of the one-step prediction error over about the last second (N).
    pub prediction_error_rms: f64,
    /// Contact samples fitted.
    pub samples: u64,
}

/// The identified chest and drive train (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChestForceModel {
    forgetting: f64,
    theta: Regressor,
    covariance: SMatrix<f64, REGRESSORS, REGRESSORS>,
    reference_z: Option<f64>,
    surface_z: f64,
    contact_bottom_z: f64,
    peak_force: f64,
    samples: u64,
    mean_square_error: f64,
}

impl ChestForceModel {
    /// A model that knows nothing yet; `forgetting` in (0, 1] per sample.
    pub fn new(forgetting: f64) -> Self {
        ChestForceModel {
            forgetting,
            theta: Regressor::zeros(),
            covariance: SMatrix::identity() * INITIAL_COVARIANCE,
            reference_z: None,
            surface_z: f64::NEG_INFINITY,
            contact_bottom_z: f64::INFINITY,
            peak_force: 0.0,
            samples: 0,
            mean_square_error: 0.0,
        }
    }

    pub fn set_forgetting(&mut self, forgetting: f64) {
        self.forgetting = forgetting;
    }

    /// Forgets the chest (a new patient, an e-stop).
    pub fn reset(&mut self) {
        *self = ChestForceModel::new(self.forgetting);
    }

    /// Enough contact seen for the prediction to be used.
    pub fn identified(&self) -> bool {
        self.samples >= MIN_CONTACT_SAMPLES
    }

    /// The regressor; the chest's terms are zero unless `contact`.
    fn regressor(&self, z: f64, vz: f64, contact: bool) -> Regressor {
        let coulomb = (vz / COULOMB_SPEED).tanh();
        match self.reference_z {
            Some(reference) if contact => {
                let s = (z - reference) / DEPTH_SCALE;
                let v = vz / SPEED_SCALE;
                let recoil = v.max(0.0);
                Regressor::from([coulomb, 1.0, s, s * s, v, s * v, recoil, s * recoil])
            }
            _ => Regressor::from([coulomb, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        }
    }

    fn drive_train_force(&self, vz: f64) -> f64 {
        self.theta[0] * (vz / COULOMB_SPEED).tanh()
    }

    /// One measured force `force_z` (N, +z up) at height `z` (m) and speed `vz` (m/s).
    pub fn observe(&mut self, z: f64, vz: f64, force_z: f64) {
        if !(z.is_finite() && vz.is_finite() && force_z.is_finite()) {
            return;
        }
        let chest_force = force_z - self.drive_train_force(vz);
        // Contact is judged by the sample's own force: below the surface the chest can still
        // lag a fast-rising platform and push nothing (the max(0, ·) the fit cannot hold).
        let contact = chest_force > CONTACT_FORCE;
        if contact {
            self.reference_z.get_or_insert(z);
            self.surface_z = self.surface_z.max(z);
            self.contact_bottom_z = self.contact_bottom_z.min(z);
            self.peak_force = self.peak_force.max(chest_force);
            self.samples += 1;
        }
        let phi = self.regressor(z, vz, contact);
        let error = force_z - self.theta.dot(&phi);
        let p_phi = self.covariance * phi;
        let gain = p_phi / (self.forgetting + phi.dot(&p_phi));
        let theta = self.theta + gain * error;
        let mut covariance = (self.covariance - gain * p_phi.transpose()) / self.forgetting;
        covariance = (covariance + covariance.transpose()) * 0.5;
        let trace = covariance.trace();
        if trace > MAX_COVARIANCE_TRACE {
            covariance *= MAX_COVARIANCE_TRACE / trace;
        }
        if !(theta.iter().all(|c| c.is_finite()) && covariance.iter().all(|c| c.is_finite())) {
            self.reset();
            return;
        }
        self.theta = theta;
        self.covariance = covariance;
        self.mean_square_error += (error * error - self.mean_square_error) * 1e-3;
    }

    /// The force (N, +z up) chest and drive train will exert at height `z` and speed `vz`;
    /// zero until [`identified`](Self::identified).
    pub fn predict(&self, z: f64, vz: f64) -> f64 {
        if !(self.identified() && z.is_finite() && vz.is_finite()) {
            return 0.0;
        }
        let drive_train = self
            .drive_train_force(vz)
            .clamp(-DRIVE_TRAIN_LIMIT, DRIVE_TRAIN_LIMIT);
        let phi = self.regressor(z, vz, z <= self.surface_z);
        let chest = (self.theta.dot(&phi) - self.drive_train_force(vz))
            .clamp(0.0, FORCE_MARGIN * self.peak_force);
        let fade = ((self.samples - MIN_CONTACT_SAMPLES) as f64 / FADE_IN_SAMPLES as f64).min(1.0);
        let total = fade * (drive_train + chest);
        if total.is_finite() {
            total
        } else {
            0.0
        }
    }

    /// The model's summary; None before any contact.
    pub fn estimate(&self) -> Option<ChestEstimate> {
        let reference = self.reference_z?;
        let s = (self.contact_bottom_z - reference) / DEPTH_SCALE;
        Some(ChestEstimate {
            contact_top_z: self.surface_z,
            contact_bottom_z: self.contact_bottom_z,
            force_at_bottom: self.theta[1] + self.theta[2] * s + self.theta[3] * s * s,
            stiffness_at_bottom: -(self.theta[2] + 2.0 * self.theta[3] * s) / DEPTH_SCALE,
            coulomb_force: self.theta[0],
            prediction_error_rms: self.mean_square_error.sqrt(),
            samples: self.samples,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tsitlik's average chest (β = 54.9 N/cm, γ = 10.8 N/cm², damping 2.6 N·s/cm in
    /// compression, 3.6 in recoil) with damping growing with depth, surface at z = −0.10 m:
    /// the force on the platform at height z, speed vz.
    fn chest(z: f64, vz: f64) -> f64 {
        let depth = -0.10 - z;
        if depth <= 0.0 {
            return 0.0;
        }
        let damping = if vz > 0.0 { 360.0 } else { 260.0 } * (1.0 + 20.0 * depth);
        (5490.0 * depth + 108_000.0 * depth * depth - damping * vz).max(0.0)
    }

    /// The drive train seen at the platform: 60 N of Coulomb friction against the motion.
    fn friction(vz: f64) -> f64 {
        -60.0 * (vz / COULOMB_SPEED).tanh()
    }

    /// Sinusoidal strokes of 52 mm at 1.7 Hz from 2 mm above the surface, sampled at 1 kHz;
    /// the largest force fed.
    fn strokes(model: &mut ChestForceModel, seconds: f64, force: impl Fn(f64, f64) -> f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * 1.7;
        let mut peak: f64 = 0.0;
        for k in 0..(seconds * 1000.0) as usize {
            let t = k as f64 * 1e-3;
            let z = -0.10 + 0.002 - 0.026 * (1.0 - (w * t).cos());
            let vz = -0.026 * w * (w * t).sin();
            let f = force(z, vz);
            peak = peak.max(f);
            model.observe(z, vz, f);
        }
        peak
    }

    const POINTS: [(f64, f64); 4] = [(-0.12, 0.0), (-0.145, 0.1), (-0.13, -0.3), (-0.105, 0.2)];

    #[test]
    fn recovers_a_tsitlik_chest_within_a_percent_of_its_peak_force() {
        let mut m = ChestForceModel::new(0.999);
        let peak = strokes(&mut m, 3.0, chest);
        assert!(m.identified());
        for (z, vz) in POINTS {
            let expected = chest(z, vz);
            let got = m.predict(z, vz);
            assert!(
                (got - expected).abs() < 0.01 * peak,
                "at z {z}, vz {vz}: {got} N vs {expected} N"
            );
        }
        let e = m.estimate().unwrap();
        // Static stiffness at the bottom: β + 2γD.
        let depth = -0.10 - e.contact_bottom_z;
        let k = 5490.0 + 2.0 * 108_000.0 * depth;
        assert!((e.stiffness_at_bottom - k).abs() < 0.02 * k, "{e:?} vs {k}");
    }

    #[test]
    fn tells_the_drive_trains_friction_from_the_chest() {
        let mut m = ChestForceModel::new(0.999);
        let with_friction = |z: f64, vz: f64| chest(z, vz) + friction(vz);
        strokes(&mut m, 4.0, with_friction);
        for (z, vz) in POINTS.into_iter().chain([(-0.09, 0.2), (-0.09, -0.2)]) {
            let expected = with_friction(z, vz);
            let got = m.predict(z, vz);
            assert!(
                (got - expected).abs() < 0.02 * expected.abs().max(100.0),
                "at z {z}, vz {vz}: {got} N vs {expected} N"
            );
        }
        let e = m.estimate().unwrap();
        assert!((e.coulomb_force + 60.0).abs() < 3.0, "{e:?}");
        assert!((e.contact_top_z + 0.10).abs() < 0.005, "the surface: {e:?}");
    }

    #[test]
    fn predicts_nothing_before_enough_contact_and_never_a_pull_by_the_chest() {
        let mut m = ChestForceModel::new(0.999);
        assert_eq!(m.predict(-0.13, 0.0), 0.0, "nothing known");
        strokes(&mut m, 0.2, chest);
        assert!(!m.identified());
        assert_eq!(m.predict(-0.13, 0.0), 0.0, "too few contact samples");
        let peak = strokes(&mut m, 3.0, chest);
        assert!(m.predict(-0.05, 0.0).abs() < 1.0, "above the surface");
        assert!(m.predict(-0.1, 5.0) > -1.0, "a fast rise: never a pull");
        let far_below = m.predict(-0.30, -3.0);
        assert!(
            far_below <= FORCE_MARGIN * peak + 1.0,
            "bounded by what was measured: {far_below} N, peak {peak} N"
        );
    }

    #[test]
    fn follows_a_chest_that_softens() {
        let mut m = ChestForceModel::new(0.999);
        strokes(&mut m, 3.0, chest);
        let before = m.predict(-0.14, 0.0);
        let softer = |z: f64, vz: f64| 0.7 * chest(z, vz);
        strokes(&mut m, 5.0, softer);
        let after = m.predict(-0.14, 0.0);
        let expected = softer(-0.14, 0.0);
        assert!(
            (after - expected).abs() < 0.02 * expected,
            "{after} vs {expected} (was {before})"
        );
    }

    #[test]
    fn samples_not_finite_are_not_fitted_and_free_motion_is_not_contact() {
        let mut m = ChestForceModel::new(0.999);
        for k in 0..1000 {
            m.observe(-0.05, 0.01, friction(0.01));
            m.observe(f64::NAN, 0.0, 200.0);
            m.observe(-0.12, f64::INFINITY, 200.0 + k as f64);
        }
        assert_eq!(m.estimate(), None, "no contact");
        assert!(!m.identified());
    }
}
