//! Human-chest contact (ARCHITECTURE.md §8, after Tsitlik 1983), and chests that differ.
//!
//! With X the depth of the platform centre below the contact height z_c (cpr_base frame,
//! X = z_c − p_z, positive in contact) and Ẋ = −ṗ_z its rate. Without a mattress the chest
//! depth is D = X; the force on the platform along +z is
//!
//! F = s(n) (β D + γ D²) + c(Ḋ) (1 + g D) Ḋ,   c = c_compression for Ḋ > 0, c_recoil for Ḋ < 0,
//!
//! for D > 0 only, and never negative (a chest pushes, it does not pull: when a fast recoil
//! would make the damping term exceed the elastic one the force is zero, the platform leaves
//! the chest surface faster than the chest expands).
//!
//! - β, γ: Tsitlik's elastic law (Tsitlik et al., Crit Care Med 1983, 10 adults):
//!   β = 54.9 ± 29.4 N/cm, γ = 10.8 ± 4.1 N/cm² (mean ± SD).
//! - c_compression = 2.6 N·s/cm, c_recoil = 3.6 N·s/cm (the simulator's chest since the
//!   first version; see ARCHITECTURE.md §8).
//! - g: damping that grows with displacement ([`GRUBEN_DAMPING_GROWTH_PER_M`]).
//! - s(n): stiffness that falls with the number of compressions n ([`Softening`]).
//! - An optional mattress in series ([`ChestModel::mattress_n_per_m`]).
//!
//! The elastic energy is E(D) = β D²/2 + γ D³/3 (used in the power-balance tests).
//!
//! [`population`] draws patients from Tsitlik's distributions.

use crate::faults::Rng;

/// Growth of the damping with chest depth, 1/m: c(D) = c (1 + g D). Gruben et al. (J Biomech
/// Eng 1993) found the human chest's viscous force to grow with displacement during CPR; the
/// linear form and g = 20 /m (the damping doubles at 50 mm) are this crate's choice, not
/// their fitted values.
pub const GRUBEN_DAMPING_GROWTH_PER_M: f64 = 20.0;

/// A foam hospital mattress under the patient, N/m: this crate's choice (no source gives one
/// number; it depends on the mattress). At 15 kN/m an average chest pressed with 400 N
/// sits 27 mm deep in the mattress, so of a 53 mm platform stroke the chest takes roughly half,
/// the order of the mattress share that bed-CPR studies report.
pub const FOAM_MATTRESS_N_PER_M: f64 = 15_000.0;

/// Stiffness that falls with the number of compressions: s(n) = 1 − loss (1 − e^(−n/n₀)).
///
/// Tomlinson et al. (Resuscitation 2007) measured out-of-hospital CPR: the force to reach
/// 38 mm was 29.8 ± 14.5 kg in men and 22.5 ± 10.2 kg in women, and the chest's stiffness fell
/// significantly with the number of compressions. They give no curve: the exponential and
/// its time scale are this crate's choice; [`Softening::tomlinson`]'s loss brings Tsitlik's
/// mean chest at 38 mm (365 N, 37.2 kg) to Tomlinson's pooled mean (≈ 26 kg) after many
/// compressions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Softening {
    /// Fraction of the elastic force lost after many compressions (0: none).
    pub loss: f64,
    /// Compressions n₀ for 63 % of that loss.
    pub compressions: f64,
}

impl Softening {
    /// No softening.
    pub const NONE: Softening = Softening {
        loss: 0.0,
        compressions: 1.0,
    };

    /// 30 % lost with n₀ = 60 compressions (about 35 s at 102 /min).
    pub fn tomlinson() -> Self {
        Softening {
            loss: 0.30,
            compressions: 60.0,
        }
    }

    /// s(n), the factor on the elastic force after n compressions.
    pub fn factor(&self, compressions: u32) -> f64 {
        1.0 - self.loss * (1.0 - (-f64::from(compressions) / self.compressions).exp())
    }
}

/// Chest model parameters in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChestModel {
    /// Contact height z_c in `cpr_base` (m): the platform touches the chest at p_z = z_c.
    pub contact_height_m: f64,
    /// β, N/m (54.9 N/cm = 5490 N/m).
    pub linear_n_per_m: f64,
    /// γ, N/m² (10.8 N/cm² = 108 000 N/m²).
    pub quadratic_n_per_m2: f64,
    /// Damping while compressing (Ḋ > 0), N·s/m (2.6 N·s/cm = 260 N·s/m).
    pub compression_damping_n_s_per_m: f64,
    /// Damping while recoiling (Ḋ < 0), N·s/m (3.6 N·s/cm = 360 N·s/m).
    pub recoil_damping_n_s_per_m: f64,
    /// g of c(D) = c (1 + g D), 1/m (0: constant damping, Tsitlik's model).
    pub damping_growth_per_m: f64,
    /// How the stiffness falls with compressions (the plant counts them).
    pub softening: Softening,
    /// A mattress in series under the chest, N/m (None: a rigid support).
    pub mattress_n_per_m: Option<f64>,
}

/// The chest presets `cpr-sim --chest` and `dct0040-sim` know.
pub const PRESETS: [&str; 5] = ["soft", "average", "stiff", "softening", "viscous"];

impl ChestModel {
    /// Tsitlik's mean adult chest at contact height `contact_height_m`.
    pub fn tsitlik(contact_height_m: f64) -> Self {
        ChestModel {
            contact_height_m,
            linear_n_per_m: 54.9e2,
            quadratic_n_per_m2: 10.8e4,
            compression_damping_n_s_per_m: 2.6e2,
            recoil_damping_n_s_per_m: 3.6e2,
            damping_growth_per_m: 0.0,
            softening: Softening::NONE,
            mattress_n_per_m: None,
        }
    }

    /// A named chest: `average` (Tsitlik's mean, [`ChestModel::tsitlik`]), `soft` and `stiff`
    /// (β and γ one SD below / above the mean: 25.5 N/cm and 6.7 N/cm², 84.3 N/cm and
    /// 14.9 N/cm²), `softening` (the mean with [`Softening::tomlinson`]) and `viscous` (the
    /// mean with Gruben's damping growth). A `+mattress` suffix adds
    /// [`FOAM_MATTRESS_N_PER_M`] (e.g. `stiff+mattress`).
    pub fn preset(name: &str, contact_height_m: f64) -> Result<Self, String> {
        let (base, mattress) = match name.trim().strip_suffix("+mattress") {
            Some(b) => (b, Some(FOAM_MATTRESS_N_PER_M)),
            None => (name.trim(), None),
        };
        let mean = ChestModel::tsitlik(contact_height_m);
        let mut c = match base {
            "average" => mean,
            "soft" => mean.with_elastic(25.5e2, 6.7e4),
            "stiff" => mean.with_elastic(84.3e2, 14.9e4),
            "softening" => ChestModel {
                softening: Softening::tomlinson(),
                ..mean
            },
            "viscous" => ChestModel {
                damping_growth_per_m: GRUBEN_DAMPING_GROWTH_PER_M,
                ..mean
            },
            other => {
                return Err(format!(
                    "`{other}` is not a chest preset ({}; optionally +mattress)",
                    PRESETS.join(", ")
                ))
            }
        };
        c.mattress_n_per_m = mattress;
        Ok(c)
    }

    /// The same chest with β (N/m) and γ (N/m²) replaced.
    pub fn with_elastic(self, linear_n_per_m: f64, quadratic_n_per_m2: f64) -> Self {
        ChestModel {
            linear_n_per_m,
            quadratic_n_per_m2,
            ..self
        }
    }

    /// The same chest without damping (a conservative spring; for energy tests).
    pub fn undamped(self) -> Self {
        ChestModel {
            compression_damping_n_s_per_m: 0.0,
            recoil_damping_n_s_per_m: 0.0,
            ..self
        }
    }

    /// The chest as it is after `compressions` compressions: β and γ times s(n) (the
    /// softening itself stays, so the plant can apply it again with a larger count).
    pub fn after_compressions(self, compressions: u32) -> Self {
        let s = self.softening.factor(compressions);
        ChestModel {
            linear_n_per_m: self.linear_n_per_m * s,
            quadratic_n_per_m2: self.quadratic_n_per_m2 * s,
            ..self
        }
    }

    /// Depth X = z_c − p_z (m); positive when the platform is pressed into the chest.
    pub fn depth(&self, platform_z: f64) -> f64 {
        self.contact_height_m - platform_z
    }

    fn chest_elastic(&self, d: f64) -> f64 {
        self.linear_n_per_m * d + self.quadratic_n_per_m2 * d * d
    }

    fn chest_energy(&self, d: f64) -> f64 {
        0.5 * self.linear_n_per_m * d * d + self.quadratic_n_per_m2 * d * d * d / 3.0
    }

    /// The chest's own depth D for a platform depth X > 0 (X itself without a mattress):
    /// with a massless elastic mattress k_m in series, k_m (X − D) = β D + γ D², whose
    /// positive root is D = (−(β + k_m) + √((β + k_m)² + 4 γ k_m X)) / 2γ.
    pub fn chest_depth(&self, depth: f64) -> f64 {
        let Some(k) = self.mattress_n_per_m else {
            return depth;
        };
        let (b, g) = (self.linear_n_per_m + k, self.quadratic_n_per_m2);
        if g <= 0.0 {
            return k * depth / b;
        }
        // The root in the form that does not cancel for small X.
        2.0 * k * depth / (b + (b * b + 4.0 * g * k * depth).sqrt())
    }

    /// Elastic force for a platform depth X (N), zero out of contact.
    pub fn elastic_force(&self, depth: f64) -> f64 {
        if depth <= 0.0 {
            0.0
        } else {
            self.chest_elastic(self.chest_depth(depth))
        }
    }

    /// Elastic energy of the chest (β D²/2 + γ D³/3) and the mattress (k_m (X − D)²/2), J,
    /// zero out of contact.
    pub fn elastic_energy(&self, depth: f64) -> f64 {
        if depth <= 0.0 {
            return 0.0;
        }
        let d = self.chest_depth(depth);
        let mattress = self
            .mattress_n_per_m
            .map_or(0.0, |k| 0.5 * k * (depth - d) * (depth - d));
        self.chest_energy(d) + mattress
    }

    /// Total force on the platform along +z (N) for a platform depth X and its rate Ẋ. With
    /// a mattress the damping acts on the chest's own rate Ḋ = Ẋ k_m / (k_m + β + 2γD).
    pub fn force(&self, depth: f64, depth_rate: f64) -> f64 {
        if depth <= 0.0 {
            return 0.0;
        }
        let d = self.chest_depth(depth);
        let rate = match self.mattress_n_per_m {
            None => depth_rate,
            Some(k) => {
                depth_rate * k / (k + self.linear_n_per_m + 2.0 * self.quadratic_n_per_m2 * d)
            }
        };
        let c = if rate > 0.0 {
            self.compression_damping_n_s_per_m
        } else {
            self.recoil_damping_n_s_per_m
        };
        let c = c * (1.0 + self.damping_growth_per_m * d);
        (self.chest_elastic(d) + c * rate).max(0.0)
    }

    /// Force along +z for a platform height and vertical velocity.
    pub fn force_at(&self, platform_z: f64, platform_vz: f64) -> f64 {
        self.force(self.depth(platform_z), -platform_vz)
    }
}

/// Draws patients from Tsitlik's distributions of β and γ (mean ± SD above).
///
/// Each parameter is log-normal with the stated mean and SD (σ² = ln(1 + SD²/mean²),
/// μ = ln mean − σ²/2): positive by construction, which a normal with β's SD (54 % of the
/// mean) is not. Truncation to physical values: a draw above mean + 4 SD (172.5 N/cm,
/// 27.2 N/cm², far stiffer than any chest of the study) is drawn again; this takes ≈ 0.6 % of
/// β's mass and lowers β's sample mean by ≈ 1.6 % and its SD by ≈ 8 % (γ: 0.5 % and 4 %;
/// measured on 100 000 draws, bounded by the tests). β and γ are
/// drawn independently (the study gives no correlation). Every patient has Gruben's damping
/// growth and Tomlinson's softening; the same seed gives the same patients.
pub fn population(count: usize, seed: u64, contact_height_m: f64) -> Vec<ChestModel> {
    let mut rng = Rng::new(seed);
    let mean = ChestModel::tsitlik(contact_height_m);
    (0..count)
        .map(|_| {
            let beta = truncated_lognormal(&mut rng, 54.9e2, 29.4e2);
            let gamma = truncated_lognormal(&mut rng, 10.8e4, 4.1e4);
            ChestModel {
                damping_growth_per_m: GRUBEN_DAMPING_GROWTH_PER_M,
                softening: Softening::tomlinson(),
                ..mean.with_elastic(beta, gamma)
            }
        })
        .collect()
}

/// A standard normal draw (Box–Muller; two uniforms per draw, deterministic).
fn standard_normal(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.uniform(); // (0, 1]
    let u2 = rng.uniform();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Log-normal with mean `mean` and SD `sd`, redrawn above mean + 4 SD.
fn truncated_lognormal(rng: &mut Rng, mean: f64, sd: f64) -> f64 {
    let s2 = (1.0 + (sd / mean).powi(2)).ln();
    let mu = mean.ln() - 0.5 * s2;
    loop {
        let x = (mu + s2.sqrt() * standard_normal(rng)).exp();
        if x <= mean + 4.0 * sd {
            return x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const Z: f64 = -0.13;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn tsitlik_force_law_at_known_depths() {
        let c = ChestModel::tsitlik(Z);
        // 1 cm: 54.9 + 10.8 N; 5 cm: 274.5 + 270 N; 3.8 cm: 208.6 + 156.0 N.
        assert!(close(c.elastic_force(0.01), 65.7, 1e-9));
        assert!(close(c.elastic_force(0.05), 544.5, 1e-9));
        assert!(close(c.elastic_force(0.038), 364.572, 1e-9));
        assert_eq!(c.elastic_force(-0.001), 0.0);
        // Damping: 0.1 m/s into the chest adds 26 N, out of it takes 36 N.
        assert!(close(c.force(0.05, 0.1), 544.5 + 26.0, 1e-9));
        assert!(close(c.force(0.05, -0.1), 544.5 - 36.0, 1e-9));
        // A recoil faster than the chest expands: no pull.
        assert_eq!(c.force(0.001, -1.0), 0.0);
    }

    #[test]
    fn average_chest_holds_tomlinsons_residual_force_at_the_residual_depth() {
        // Tomlinson: 1.7 ± 1.0 kg residual force at 3 ± 2 mm residual depth.
        let f = ChestModel::tsitlik(Z).elastic_force(0.003) / 9.80665;
        assert!(close(f, 1.7, 1.0), "{f} kg at 3 mm");
    }

    #[test]
    fn presets_order_soft_average_stiff_at_50mm() {
        let f = |n: &str| ChestModel::preset(n, Z).unwrap().elastic_force(0.05);
        assert!(f("soft") < f("average") && f("average") < f("stiff"));
        assert_eq!(f("average"), ChestModel::tsitlik(Z).elastic_force(0.05));
        // One SD of both: 25.5·5 + 6.7·25 and 84.3·5 + 14.9·25 N.
        assert!(close(f("soft"), 295.0, 1e-9));
        assert!(close(f("stiff"), 794.0, 1e-9));
        assert!(ChestModel::preset("squishy", Z)
            .unwrap_err()
            .contains("not a chest preset"));
    }

    #[test]
    fn softening_reaches_tomlinsons_force_at_38mm_after_many_compressions() {
        let c = ChestModel::preset("softening", Z).unwrap();
        let kg = |n| c.after_compressions(n).elastic_force(0.038) / 9.80665;
        assert!(close(kg(0), 37.18, 0.01));
        assert!(kg(60) < kg(10) && kg(10) < kg(0));
        // Pooled mean of men (29.8 kg) and women (22.5 kg): 26.2 kg, within 1 kg.
        assert!(close(kg(1000), 26.15, 1.0), "{} kg", kg(1000));
        // 63 % of the loss after n₀ compressions.
        let lost = (kg(0) - kg(60)) / (kg(0) - kg(100_000));
        assert!(close(lost, 1.0 - (-1.0f64).exp(), 1e-9));
    }

    #[test]
    fn gruben_damping_doubles_at_50mm() {
        let c = ChestModel::preset("viscous", Z).unwrap();
        let damping = |d: f64| c.force(d, 0.1) - c.elastic_force(d);
        assert!(close(damping(0.0001), 26.0, 0.1));
        assert!(close(damping(0.05), 52.0, 1e-9));
    }

    #[test]
    fn mattress_in_series_shares_the_force_and_the_energy() {
        let c = ChestModel::preset("average+mattress", Z).unwrap();
        let x = 0.053;
        let d = c.chest_depth(x);
        // Same force in both springs, and the chest takes less than the platform stroke.
        let f = c.elastic_force(x);
        assert!(close(f, FOAM_MATTRESS_N_PER_M * (x - d), 1e-6));
        assert!(d > 0.0 && d < x);
        assert!(f < ChestModel::tsitlik(Z).elastic_force(x));
        // dE/dX = F: the energy is the force's potential.
        let h = 1e-7;
        let de = (c.elastic_energy(x + h) - c.elastic_energy(x - h)) / (2.0 * h);
        assert!(close(de, f, 1e-3), "{de} vs {f}");
        // 400 N puts 26.7 mm into the mattress.
        let x400 = (0..200)
            .map(|i| i as f64 * 0.0005)
            .find(|x| c.elastic_force(*x) >= 400.0)
            .unwrap();
        assert!(close(x400 - c.chest_depth(x400), 0.0267, 0.0005));
    }

    #[test]
    fn population_matches_tsitliks_mean_and_sd() {
        let p = population(100_000, 7, Z);
        let stats = |f: &dyn Fn(&ChestModel) -> f64| {
            let n = p.len() as f64;
            let m = p.iter().map(f).sum::<f64>() / n;
            let v = p.iter().map(|c| (f(c) - m).powi(2)).sum::<f64>() / (n - 1.0);
            (m, v.sqrt())
        };
        let (bm, bs) = stats(&|c| c.linear_n_per_m / 1e2);
        let (gm, gs) = stats(&|c| c.quadratic_n_per_m2 / 1e4);
        eprintln!("β {bm:.2} ± {bs:.2} N/cm, γ {gm:.2} ± {gs:.2} N/cm²");
        // Means within 2 %, SDs within 10 % (the truncation lowers them a little).
        assert!(close(bm, 54.9, 0.02 * 54.9), "β mean {bm}");
        assert!(close(gm, 10.8, 0.02 * 10.8), "γ mean {gm}");
        assert!(close(bs, 29.4, 0.10 * 29.4), "β SD {bs}");
        assert!(close(gs, 4.1, 0.10 * 4.1), "γ SD {gs}");
        assert!(p
            .iter()
            .all(|c| c.linear_n_per_m > 0.0 && c.linear_n_per_m <= (54.9 + 4.0 * 29.4) * 1e2));
    }

    #[test]
    fn same_seed_gives_the_same_patients() {
        assert_eq!(population(50, 3, Z), population(50, 3, Z));
        assert_ne!(population(50, 3, Z), population(50, 4, Z));
        // The first patients do not depend on how many are drawn.
        assert_eq!(population(10, 3, Z)[..], population(50, 3, Z)[..10]);
    }
}
