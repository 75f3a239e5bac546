//! Inverse kinematics (eq 1–2, closed form) and forward kinematics (intersection of three
//! spheres, closed form).
//!
//! Assembly mode (ARCHITECTURE.md §4): the platform hangs below the nuts. In IK this is the root of
//! eq 1 with l_i0 · d_i0 < 0 (the leg points away from the up-rail direction; d = 0 at home);
//! in FK it is the lower of the two sphere intersections.

use crate::error::ModelError;
use crate::model::RobotModel;
use nalgebra::Vector3;

/// Where everything is for one platform position: the data the Jacobians, limits and dynamics
/// are computed from (Pinocchio's `Data`, for this robot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    /// p = OP, platform centre in `cpr_base` (m).
    pub platform_position: Vector3<f64>,
    /// d_i: nut displacements along the rails (m).
    pub nut_displacements: Vector3<f64>,
    /// l_i0: unit leg directions from nut C_i to platform joint B_i.
    pub leg_directions: [Vector3<f64>; 3],
}

#[inline]
fn finite3(v: &Vector3<f64>) -> bool {
    // x · 0 is 0 for every finite x and NaN for ±∞ and NaN: one test for all three.
    (v.x * 0.0 + v.y * 0.0 + v.z * 0.0) == 0.0
}

/// Inverse kinematics: platform position → configuration (eq 1).
///
/// With e_i = p + b_i − a_i, eq 1 gives d_i² − 2 d_i (e_i·d_i0) + |e_i|² − l² = 0; the root
/// d_i = e_i·d_i0 + √((e_i·d_i0)² − |e_i|² + l²) keeps the platform below the nut.
/// Joint limits are not checked here (see [`crate::limits`]).
pub fn inverse_kinematics(
    model: &RobotModel,
    platform_position: &Vector3<f64>,
) -> Result<Configuration, ModelError> {
    if !finite3(platform_position) {
        return Err(ModelError::NonFiniteInput {
            what: "platform position",
        });
    }
    let l = model.params.geometry.leg_length;
    let mut nut_displacements = Vector3::zeros();
    let mut leg_directions = [Vector3::zeros(); 3];
    for (i, limb) in model.limbs.iter().enumerate() {
        let e = platform_position + limb.platform_offset - limb.rail_origin;
        let along = e.dot(&limb.rail_direction);
        let discriminant = along * along - e.norm_squared() + l * l;
        if discriminant < 0.0 {
            return Err(ModelError::UnreachablePosition { limb: i });
        }
        let d = along + discriminant.sqrt();
        nut_displacements[i] = d;
        leg_directions[i] = (e - d * limb.rail_direction) / l;
    }
    Ok(Configuration {
        platform_position: *platform_position,
        nut_displacements,
        leg_directions,
    })
}

/// Inverse kinematics to screw angles θ_i = 2π d_i / p (eq 1 then eq 2).
pub fn screw_angles_at(
    model: &RobotModel,
    platform_position: &Vector3<f64>,
) -> Result<Vector3<f64>, ModelError> {
    inverse_kinematics(model, platform_position).map(|c| model.screw_angles(&c.nut_displacements))
}

/// Forward kinematics: nut displacements → configuration.
///
/// The platform centre P lies at distance l from each Q_i = C_i − b_i. Instead of eliminating
/// two coordinates (the usual formula, which divides by a determinant that vanishes for
/// symmetric nut positions), P is found as the circumcentre O_c of triangle Q_0 Q_1 Q_2 plus
/// h·n along the triangle's normal, h = √(l² − r_c²): this only divides by |u × v|², which is
/// zero only if the Q_i are collinear (impossible while every nut stays outside the axis).
#[inline]
pub fn forward_kinematics(
    model: &RobotModel,
    nut_displacements: &Vector3<f64>,
) -> Result<Configuration, ModelError> {
    if !finite3(nut_displacements) {
        return Err(ModelError::NonFiniteInput {
            what: "nut displacements",
        });
    }
    let l = model.params.geometry.leg_length;
    let centre = |i: usize| {
        let limb = &model.limbs[i];
        limb.rail_origin + nut_displacements[i] * limb.rail_direction - limb.platform_offset
    };
    let (q0, q1, q2) = (centre(0), centre(1), centre(2));
    let u = q1 - q0;
    let v = q2 - q0;
    let w = u.cross(&v);
    let w2 = w.norm_squared();
    let scale = u.norm_squared().max(v.norm_squared());
    if w2 <= 1e-24 * scale * scale || w2 == 0.0 {
        return Err(ModelError::DegenerateConfiguration);
    }
    // Circumcentre relative to q0: (|u|² (v × w) + |v|² (w × u)) / (2 |w|²).
    let to_circumcentre =
        (u.norm_squared() * v.cross(&w) + v.norm_squared() * w.cross(&u)) / (2.0 * w2);
    let h2 = l * l - to_circumcentre.norm_squared();
    if h2 < 0.0 {
        return Err(ModelError::UnreachableJoints);
    }
    let mut normal = w / w2.sqrt();
    if normal.z > 0.0 {
        normal = -normal;
    }
    let p = q0 + to_circumcentre + h2.sqrt() * normal;
    let inv_l = 1.0 / l;
    let leg_directions = [q0, q1, q2].map(|q| (p - q) * inv_l);
    Ok(Configuration {
        platform_position: p,
        nut_displacements: *nut_displacements,
        leg_directions,
    })
}

/// Forward kinematics from screw angles (eq 2 then the sphere intersection).
#[inline]
pub fn forward_kinematics_from_screw_angles(
    model: &RobotModel,
    screw_angles: &Vector3<f64>,
) -> Result<Configuration, ModelError> {
    if !finite3(screw_angles) {
        return Err(ModelError::NonFiniteInput {
            what: "screw angles",
        });
    }
    forward_kinematics(model, &model.nut_displacements(screw_angles))
}
