//! Architectural (Table I) and dynamic (Table II) parameters, in SI units, with validation.

use crate::error::ModelError;
use std::f64::consts::PI;

/// Architecture of a 3-PUU translational parallel manipulator (paper Table I, Fig. 3).
///
/// Lengths in metres, angles in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// `a`: radius of the circle through the rail points A_i on the base plane.
    pub base_radius: f64,
    /// `b`: radius of the circle through the platform joints B_i.
    pub platform_radius: f64,
    /// `l`: leg length |C_i B_i|.
    pub leg_length: f64,
    /// `α`: layout angle of the rails, measured from the base plane (0 = horizontal rails).
    pub rail_angle: f64,
    /// `θ` of Table I: azimuth of B_i relative to A_i (0 in the paper's design).
    pub twist_angle: f64,
    /// `S`: half stroke of each prismatic joint, |d_i| ≤ S.
    pub half_stroke: f64,
    /// `φ`: limit of each of the two U-joint angles (see [`crate::limits`]).
    pub ujoint_limit: f64,
}

/// Masses and lead-screw data (paper Table II).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicParams {
    /// `m_p`: moving platform mass (kg).
    pub platform_mass: f64,
    /// `m_s`: mass of one nut with its carriage (kg).
    pub nut_mass: f64,
    /// `m_l`: mass of one leg (kg).
    pub leg_mass: f64,
    /// `p`: thread lead of the lead screws (m per revolution), eq 2.
    pub screw_lead: f64,
    /// `d_s`: pitch diameter of the lead screws (m), eq 20.
    pub screw_pitch_diameter: f64,
    /// `μ_c`: screw friction coefficient (dimensionless), eq 20.
    pub screw_friction_coefficient: f64,
    /// Gravity acceleration `g` (m/s²), acting along −z of `cpr_base`.
    pub gravity: f64,
}

/// Everything the model needs: geometry and dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotParams {
    pub geometry: Geometry,
    pub dynamics: DynamicParams,
}

impl Geometry {
    /// Table I of the paper: a = 150 mm, b = 20 mm, l = 180 mm, α = 45°, θ = 0°, S = 50 mm, φ = 22°.
    pub fn prototype() -> Self {
        Geometry {
            base_radius: 0.150,
            platform_radius: 0.020,
            leg_length: 0.180,
            rail_angle: 45f64.to_radians(),
            twist_angle: 0.0,
            half_stroke: 0.050,
            ujoint_limit: 22f64.to_radians(),
        }
    }

    /// The paper's optimised design (Section IV-C, w_c = 0.5) at a given half stroke S:
    /// a/S = 4.5, b/S = 0.5, l/S = 5.0, α = 30°, φ = 22°.
    pub fn paper_optimum(half_stroke: f64) -> Self {
        Geometry {
            base_radius: 4.5 * half_stroke,
            platform_radius: 0.5 * half_stroke,
            leg_length: 5.0 * half_stroke,
            rail_angle: 30f64.to_radians(),
            twist_angle: 0.0,
            half_stroke,
            ujoint_limit: 22f64.to_radians(),
        }
    }

    /// Horizontal distance |B_i − A_i| at home, for any twist angle.
    pub fn home_horizontal_offset(&self) -> f64 {
        let (a, b) = (self.base_radius, self.platform_radius);
        (a * a + b * b - 2.0 * a * b * self.twist_angle.cos())
            .max(0.0)
            .sqrt()
    }

    /// Checks that the geometry describes a robot that can be assembled.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(ModelError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        let positive = [
            ("geometry.base_radius", self.base_radius),
            ("geometry.platform_radius", self.platform_radius),
            ("geometry.leg_length", self.leg_length),
            ("geometry.half_stroke", self.half_stroke),
        ];
        for (name, value) in positive {
            if !value.is_finite() || value <= 0.0 {
                return bad(name, value, "must be a finite length > 0 m");
            }
        }
        if !(0.0..=PI / 2.0).contains(&self.rail_angle) {
            return bad(
                "geometry.rail_angle",
                self.rail_angle,
                "must lie in [0, π/2] rad (0° to 90°)",
            );
        }
        if !self.twist_angle.is_finite() || self.twist_angle.abs() > PI {
            return bad(
                "geometry.twist_angle",
                self.twist_angle,
                "must lie in [−π, π] rad",
            );
        }
        if !(self.ujoint_limit > 0.0 && self.ujoint_limit < PI / 2.0) {
            return bad(
                "geometry.ujoint_limit",
                self.ujoint_limit,
                "must lie in (0, π/2) rad",
            );
        }
        if self.leg_length <= self.home_horizontal_offset() {
            return bad(
                "geometry.leg_length",
                self.leg_length,
                "must exceed |a − b| (the horizontal leg span at home), or the platform cannot hang below the base",
            );
        }
        Ok(())
    }
}

impl DynamicParams {
    /// Table II of the paper, with standard gravity.
    pub fn prototype() -> Self {
        DynamicParams {
            platform_mass: 0.4,
            nut_mass: 0.4,
            leg_mass: 0.2,
            screw_lead: 0.003,
            screw_pitch_diameter: 0.015,
            screw_friction_coefficient: 0.1,
            gravity: 9.80665,
        }
    }

    /// Checks the masses and screw data.
    pub fn validate(&self) -> Result<(), ModelError> {
        let checks: [(&'static str, f64, bool); 7] = [
            ("dynamics.platform_mass", self.platform_mass, false),
            ("dynamics.nut_mass", self.nut_mass, false),
            ("dynamics.leg_mass", self.leg_mass, true),
            ("dynamics.screw_lead", self.screw_lead, false),
            (
                "dynamics.screw_pitch_diameter",
                self.screw_pitch_diameter,
                false,
            ),
            (
                "dynamics.screw_friction_coefficient",
                self.screw_friction_coefficient,
                false,
            ),
            ("dynamics.gravity", self.gravity, true),
        ];
        for (name, value, zero_allowed) in checks {
            let ok = value.is_finite() && (value > 0.0 || (zero_allowed && value == 0.0));
            if !ok {
                return Err(ModelError::InvalidParameter {
                    name,
                    value,
                    reason: if zero_allowed {
                        "must be finite and ≥ 0"
                    } else {
                        "must be finite and > 0"
                    },
                });
            }
        }
        Ok(())
    }
}

/// Parameter names as they appear in the ROS 2 parameter files (`params/*.yaml`).
pub const PARAMETER_NAMES: [&str; 14] = [
    "geometry.base_radius",
    "geometry.platform_radius",
    "geometry.leg_length",
    "geometry.rail_angle",
    "geometry.twist_angle",
    "geometry.half_stroke",
    "geometry.ujoint_limit",
    "dynamics.platform_mass",
    "dynamics.nut_mass",
    "dynamics.leg_mass",
    "dynamics.screw_lead",
    "dynamics.screw_pitch_diameter",
    "dynamics.screw_friction_coefficient",
    "dynamics.gravity",
];

impl RobotParams {
    /// The paper's prototype: Tables I and II.
    pub fn prototype() -> Self {
        RobotParams {
            geometry: Geometry::prototype(),
            dynamics: DynamicParams::prototype(),
        }
    }

    /// Validates geometry and dynamics.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.geometry.validate()?;
        self.dynamics.validate()
    }

    /// Reads the parameters named in [`PARAMETER_NAMES`] through `lookup` (which returns the
    /// value of a dotted parameter name, if set); unset names keep the prototype's value.
    /// The result is validated.
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<f64>) -> Result<Self, ModelError> {
        let mut p = RobotParams::prototype();
        {
            let g = &mut p.geometry;
            let d = &mut p.dynamics;
            let slots: [&mut f64; 14] = [
                &mut g.base_radius,
                &mut g.platform_radius,
                &mut g.leg_length,
                &mut g.rail_angle,
                &mut g.twist_angle,
                &mut g.half_stroke,
                &mut g.ujoint_limit,
                &mut d.platform_mass,
                &mut d.nut_mass,
                &mut d.leg_mass,
                &mut d.screw_lead,
                &mut d.screw_pitch_diameter,
                &mut d.screw_friction_coefficient,
                &mut d.gravity,
            ];
            for (slot, name) in slots.into_iter().zip(PARAMETER_NAMES) {
                if let Some(v) = lookup(name) {
                    *slot = v;
                }
            }
        }
        p.validate()?;
        Ok(p)
    }
}
