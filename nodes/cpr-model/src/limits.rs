//! Joint limits: prismatic |d_i| ≤ S and the U-joint "pyramid" |ψ_1|, |ψ_2| ≤ φ (Section III-C).
//!
//! # The U-joint angles (our definition; the paper gives none)
//! The U joint at nut C_i has a first axis s_2i fixed to the nut carriage (⟂ rail, in the
//! plane of OA_i and the rail) and a second axis s_3i ⟂ s_2i and ⟂ the leg. Starting from the
//! home leg direction h_i:
//! - `ψ_2` (rotation about s_3i, the leg tilting toward s_2i) changes the leg's elevation
//!   over the plane ⟂ s_2i: ψ_2 = asin(l_i0·s_2i) − asin(h_i·s_2i);
//! - `ψ_1` (rotation of the cross about s_2i) turns the leg's projection w on that plane:
//!   ψ_1 = signed angle from w(h_i) to w(l_i0) about s_2i.
//!
//! Both are zero at home, and |ψ_1| ≤ φ, |ψ_2| ≤ φ is a four-sided pyramid around the home leg
//! direction. The platform U joint (s_5i = s_2i, s_4i = s_3i) has the same two angles because
//! the platform only translates, so one check per limb covers both U joints.

use crate::kinematics::Configuration;
use crate::model::RobotModel;
use nalgebra::Vector3;

/// The two U-joint angles of each limb (rad): `[ψ_1, ψ_2]`.
pub fn ujoint_angles(model: &RobotModel, configuration: &Configuration) -> [[f64; 2]; 3] {
    let mut angles = [[0.0; 2]; 3];
    for (i, limb) in model.limbs.iter().enumerate() {
        let s = limb.ujoint_axis;
        let leg = configuration.leg_directions[i];
        let home = limb.home_leg_direction;
        let elevation = |v: &Vector3<f64>| v.dot(&s).clamp(-1.0, 1.0).asin();
        let projection = |v: &Vector3<f64>| v - v.dot(&s) * s;
        let (w_home, w_leg) = (projection(&home), projection(&leg));
        let psi1 = w_home.cross(&w_leg).dot(&s).atan2(w_home.dot(&w_leg));
        let psi2 = elevation(&leg) - elevation(&home);
        angles[i] = [psi1, psi2];
    }
    angles
}

/// How far a configuration is inside its joint limits; negative means outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitMargins {
    /// min_i (S − |d_i|), metres.
    pub prismatic: f64,
    /// min over limbs and both angles of (φ − |ψ|), radians.
    pub ujoint: f64,
}

impl LimitMargins {
    pub fn within(&self) -> bool {
        self.prismatic >= 0.0 && self.ujoint >= 0.0
    }
}

/// Margins of a configuration to the prismatic and U-joint limits.
pub fn limit_margins(model: &RobotModel, configuration: &Configuration) -> LimitMargins {
    let g = model.geometry();
    let prismatic = configuration
        .nut_displacements
        .iter()
        .map(|d| g.half_stroke - d.abs())
        .fold(f64::INFINITY, f64::min);
    let ujoint = ujoint_angles(model, configuration)
        .iter()
        .flatten()
        .map(|psi| g.ujoint_limit - psi.abs())
        .fold(f64::INFINITY, f64::min);
    LimitMargins { prismatic, ujoint }
}

/// True when the configuration respects both kinds of limits.
pub fn within_limits(model: &RobotModel, configuration: &Configuration) -> bool {
    limit_margins(model, configuration).within()
}
