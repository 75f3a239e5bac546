//! Human-chest contact (ARCHITECTURE.md §8, after Tsitlik 1983).
//!
//! With D the depth of the platform centre below the contact height z_c (cpr_base frame,
//! D = z_c − p_z, positive in contact) and Ḋ = −ṗ_z its rate:
//!
//! F = β D + γ D² + c(Ḋ) Ḋ,   c = c_compression for Ḋ > 0, c_recoil for Ḋ < 0,
//!
//! along +z on the platform, for D > 0 only, and never negative (a chest pushes, it does
//! not pull: when a fast recoil would make the damping term exceed the elastic one the
//! force is zero, the platform leaves the chest surface faster than the chest expands).
//!
//! β = 54.9 N/cm, γ = 10.8 N/cm², c_compression = 2.6 N·s/cm, c_recoil = 3.6 N·s/cm.
//! The elastic energy is E(D) = β D²/2 + γ D³/3 (used in the power-balance tests).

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
}

impl ChestModel {
    /// Tsitlik's adult chest at contact height `contact_height_m`.
    pub fn tsitlik(contact_height_m: f64) -> Self {
        ChestModel {
            contact_height_m,
            linear_n_per_m: 54.9e2,
            quadratic_n_per_m2: 10.8e4,
            compression_damping_n_s_per_m: 2.6e2,
            recoil_damping_n_s_per_m: 3.6e2,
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

    /// Depth D = z_c − p_z (m); positive when the platform is pressed into the chest.
    pub fn depth(&self, platform_z: f64) -> f64 {
        self.contact_height_m - platform_z
    }

    /// Elastic part β D + γ D² (N), zero out of contact.
    pub fn elastic_force(&self, depth: f64) -> f64 {
        if depth <= 0.0 {
            0.0
        } else {
            self.linear_n_per_m * depth + self.quadratic_n_per_m2 * depth * depth
        }
    }

    /// Elastic energy β D²/2 + γ D³/3 (J), zero out of contact.
    pub fn elastic_energy(&self, depth: f64) -> f64 {
        if depth <= 0.0 {
            0.0
        } else {
            0.5 * self.linear_n_per_m * depth * depth
                + self.quadratic_n_per_m2 * depth * depth * depth / 3.0
        }
    }

    /// Total force on the platform along +z (N) for a depth D and a depth rate Ḋ.
    pub fn force(&self, depth: f64, depth_rate: f64) -> f64 {
        if depth <= 0.0 {
            return 0.0;
        }
        let c = if depth_rate > 0.0 {
            self.compression_damping_n_s_per_m
        } else {
            self.recoil_damping_n_s_per_m
        };
        (self.elastic_force(depth) + c * depth_rate).max(0.0)
    }

    /// Force along +z for a platform height and vertical velocity.
    pub fn force_at(&self, platform_z: f64, platform_vz: f64) -> f64 {
        self.force(self.depth(platform_z), -platform_vz)
    }
}
