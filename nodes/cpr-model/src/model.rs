//! The robot model: parameters plus the constant vectors derived from them once.
//!
//! Like Pinocchio's `Model`, it is immutable and shared; every computation takes it by
//! reference and returns plain values on the stack.

use crate::error::ModelError;
use crate::params::{Geometry, RobotParams};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Constant vectors of limb i (i = 0, 1, 2 at azimuth 2πi/3), ARCHITECTURE.md §4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimbGeometry {
    /// A_i = a·u_i: where the rail crosses the base plane z = 0.
    pub rail_origin: Vector3<f64>,
    /// b_i = PB_i: platform joint relative to the platform centre P.
    pub platform_offset: Vector3<f64>,
    /// d_i0 = (cos α·u_i, sin α): unit rail direction; positive d_i moves up and outward.
    pub rail_direction: Vector3<f64>,
    /// s_2i = (−sin α·u_i, cos α): first U-joint axis, ⟂ rail, in the plane of OA_i and the rail.
    pub ujoint_axis: Vector3<f64>,
    /// Leg direction l_i0 at home (d = 0).
    pub home_leg_direction: Vector3<f64>,
}

/// Immutable model of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotModel {
    pub params: RobotParams,
    pub limbs: [LimbGeometry; 3],
    /// Platform height at home: P = (0, 0, −home_depth), home_depth = √(l² − |a − b|²).
    pub home_depth: f64,
    /// Nut travel per screw radian, p / (2π) (eq 2): d = k θ.
    pub nut_travel_per_radian: f64,
    /// Screw torque per nut force, μ_c d_s / 2 (eq 20): τ = r f.
    pub torque_per_nut_force: f64,
    /// m̂_s = m_s + m_l / 2 (simplifying hypothesis, Section V-A1).
    pub nut_equivalent_mass: f64,
    /// m̂_p = m_p + 3 m_l / 2.
    pub platform_equivalent_mass: f64,
}

impl RobotModel {
    /// Builds the model after validating the parameters.
    pub fn new(params: RobotParams) -> Result<Self, ModelError> {
        params.validate()?;
        let g: &Geometry = &params.geometry;
        let d = &params.dynamics;
        let home_depth = (g.leg_length.powi(2) - g.home_horizontal_offset().powi(2)).sqrt();
        let (sa, ca) = g.rail_angle.sin_cos();
        let limbs = [0usize, 1, 2].map(|i| {
            let azimuth = 2.0 * PI * i as f64 / 3.0;
            let u = Vector3::new(azimuth.cos(), azimuth.sin(), 0.0);
            let platform_azimuth = azimuth + g.twist_angle;
            let rail_origin = g.base_radius * u;
            let platform_offset = g.platform_radius
                * Vector3::new(platform_azimuth.cos(), platform_azimuth.sin(), 0.0);
            let rail_direction = Vector3::new(ca * u.x, ca * u.y, sa);
            let ujoint_axis = Vector3::new(-sa * u.x, -sa * u.y, ca);
            let home_leg = Vector3::new(0.0, 0.0, -home_depth) + platform_offset - rail_origin;
            LimbGeometry {
                rail_origin,
                platform_offset,
                rail_direction,
                ujoint_axis,
                home_leg_direction: home_leg / g.leg_length,
            }
        });
        Ok(RobotModel {
            params,
            limbs,
            home_depth,
            nut_travel_per_radian: d.screw_lead / (2.0 * PI),
            torque_per_nut_force: d.screw_friction_coefficient * d.screw_pitch_diameter / 2.0,
            nut_equivalent_mass: d.nut_mass + 0.5 * d.leg_mass,
            platform_equivalent_mass: d.platform_mass + 1.5 * d.leg_mass,
        })
    }

    /// The paper's prototype (Tables I and II).
    pub fn prototype() -> Self {
        // The prototype parameters are valid by construction (checked in tests).
        match RobotModel::new(RobotParams::prototype()) {
            Ok(m) => m,
            Err(e) => unreachable!("prototype parameters are valid: {e}"),
        }
    }

    pub fn geometry(&self) -> &Geometry {
        &self.params.geometry
    }

    /// Home position of the platform, all nuts at mid stroke.
    pub fn home_position(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, -self.home_depth)
    }

    /// Screw angles θ = 2π d / p (eq 2).
    pub fn screw_angles(&self, nut_displacements: &Vector3<f64>) -> Vector3<f64> {
        nut_displacements / self.nut_travel_per_radian
    }

    /// Nut displacements d = p θ / (2π) (eq 2).
    pub fn nut_displacements(&self, screw_angles: &Vector3<f64>) -> Vector3<f64> {
        screw_angles * self.nut_travel_per_radian
    }
}
