//! Screw-theory singularity analysis (Section III-D, eq 6–16) and the conditioning index μ.
//!
//! All screws are written about the platform centre P, as the paper does (b_i = PB_i,
//! c_i = b_i − l l_i0). Twists are in axis coordinates T = [v; ω], wrenches in ray
//! coordinates [f; m]; their reciprocal product is f·v + m·ω.

use crate::jacobian::actuation_diagonal;
use crate::kinematics::Configuration;
use crate::model::RobotModel;
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};

/// 3×6 matrix type of J_c and J_a.
pub type Matrix3x6 = SMatrix<f64, 3, 6>;

/// Unit axes of the five joints of limb `i` (eq 6): T̂_1 = [d_i0; 0] (prismatic), then the
/// two U joints at C_i (s_2, s_3) and at B_i (s_4 = s_3, s_5 = s_2), as unit twists about P.
pub fn limb_joint_twists(
    model: &RobotModel,
    configuration: &Configuration,
    limb: usize,
) -> [Vector6<f64>; 5] {
    let geometry = &model.limbs[limb];
    let l = model.params.geometry.leg_length;
    let leg = configuration.leg_directions[limb];
    let b = geometry.platform_offset;
    let c = b - l * leg;
    let s2 = geometry.ujoint_axis;
    let s3 = cross_axis(&s2, &leg);
    let twist = |point: &Vector3<f64>, axis: &Vector3<f64>| {
        let v = point.cross(axis);
        Vector6::new(v.x, v.y, v.z, axis.x, axis.y, axis.z)
    };
    let d0 = geometry.rail_direction;
    [
        Vector6::new(d0.x, d0.y, d0.z, 0.0, 0.0, 0.0),
        twist(&c, &s2),
        twist(&c, &s3),
        twist(&b, &s3),
        twist(&b, &s2),
    ]
}

/// s_3 = unit(s_2 × l_i0): the U-joint's second axis, ⟂ the first axis and the leg.
fn cross_axis(s2: &Vector3<f64>, leg: &Vector3<f64>) -> Vector3<f64> {
    let s3 = s2.cross(leg);
    let n = s3.norm();
    if n > 0.0 {
        s3 / n
    } else {
        // Leg along s_2: the U joint is at its own singularity; any ⟂ axis will do.
        let helper = if s2.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        s2.cross(&helper).normalize()
    }
}

/// r_i = s_2i × s_3i: direction of the constraint couple of limb i (eq 7).
pub fn constraint_directions(
    model: &RobotModel,
    configuration: &Configuration,
) -> [Vector3<f64>; 3] {
    [0, 1, 2].map(|i| {
        let s2 = model.limbs[i].ujoint_axis;
        s2.cross(&cross_axis(&s2, &configuration.leg_directions[i]))
    })
}

/// J_c (eq 9): rows [0ᵀ, r_iᵀ]; J_c T = 0 for every feasible twist (eq 8).
pub fn constraint_jacobian(model: &RobotModel, configuration: &Configuration) -> Matrix3x6 {
    let r = constraint_directions(model, configuration);
    let mut jc = Matrix3x6::zeros();
    for (i, ri) in r.iter().enumerate() {
        jc.fixed_view_mut::<1, 3>(i, 3).copy_from(&ri.transpose());
    }
    jc
}

/// J_a (eq 12): rows [l_i0ᵀ, (b_i × l_i0)ᵀ]; J_a T = J_q q̇ (eq 11).
pub fn actuation_jacobian(model: &RobotModel, configuration: &Configuration) -> Matrix3x6 {
    let mut ja = Matrix3x6::zeros();
    for i in 0..3 {
        let leg = configuration.leg_directions[i];
        let moment = model.limbs[i].platform_offset.cross(&leg);
        ja.fixed_view_mut::<1, 3>(i, 0).copy_from(&leg.transpose());
        ja.fixed_view_mut::<1, 3>(i, 3)
            .copy_from(&moment.transpose());
    }
    ja
}

/// The 6×6 overall Jacobian J_o = [J_q⁻¹ J_a; J_c] (eq 14), `scale_rotation` = 1, or its
/// homogenised form J_oh (eq 16) with the last three columns of J_q⁻¹ J_a divided by b.
/// Returns `None` at an inverse singularity, where J_q⁻¹ does not exist.
fn overall(
    model: &RobotModel,
    configuration: &Configuration,
    homogenise: bool,
) -> Option<Matrix6<f64>> {
    let jq = actuation_diagonal(model, configuration);
    if jq.iter().any(|c| c.abs() < 1e-300) {
        return None;
    }
    let ja = actuation_jacobian(model, configuration);
    let jc = constraint_jacobian(model, configuration);
    let rotation_scale = if homogenise {
        1.0 / model.params.geometry.platform_radius
    } else {
        1.0
    };
    let mut jo = Matrix6::zeros();
    for i in 0..3 {
        for c in 0..6 {
            let column_scale = if c < 3 { 1.0 } else { rotation_scale };
            jo[(i, c)] = ja[(i, c)] / jq[i] * column_scale;
            jo[(i + 3, c)] = jc[(i, c)];
        }
    }
    Some(jo)
}

/// J_o (eq 14), or `None` at an inverse singularity.
pub fn overall_jacobian(model: &RobotModel, configuration: &Configuration) -> Option<Matrix6<f64>> {
    overall(model, configuration, false)
}

/// J_oh (eq 16), or `None` at an inverse singularity.
pub fn homogeneous_overall_jacobian(
    model: &RobotModel,
    configuration: &Configuration,
) -> Option<Matrix6<f64>> {
    overall(model, configuration, true)
}

/// Conditioning index μ = 1/κ(J_oh) = σ_min / σ_max (eq 15), in [0, 1]; 0 at any singularity.
///
/// σ² are the eigenvalues of the symmetric 6×6 Gram matrix J_ohᵀ J_oh (several times faster
/// than a 6×6 SVD; relative accuracy of μ is ~1e-8 / μ, ample for μ-based limits).
pub fn conditioning_index(model: &RobotModel, configuration: &Configuration) -> f64 {
    match homogeneous_overall_jacobian(model, configuration) {
        None => 0.0,
        Some(joh) => conditioning_of(&joh),
    }
}

/// σ_min / σ_max of a 6×6 matrix, from the eigenvalues of its Gram matrix.
pub fn conditioning_of(matrix: &Matrix6<f64>) -> f64 {
    let eigenvalues = (matrix.transpose() * matrix).symmetric_eigenvalues();
    let (min, max) = eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &s| {
            (lo.min(s), hi.max(s))
        });
    if max > 0.0 && min.is_finite() {
        (min.max(0.0) / max).sqrt().clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Which singularities a configuration is at (several may hold at once).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SingularityKinds {
    /// det J_q = 0: a leg ⟂ its rail; the platform loses a DOF.
    pub inverse: bool,
    /// The leg directions l_i0 are linearly dependent (coplanar or parallel legs): with the
    /// actuators locked the platform can still translate.
    pub architecture: bool,
    /// The constraint couples r_i are linearly dependent: the platform gains a rotation.
    pub constraint: bool,
}

impl SingularityKinds {
    pub fn is_regular(&self) -> bool {
        !(self.inverse || self.architecture || self.constraint)
    }
}

/// Singularity classification with the margin to each kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularityReport {
    /// min_i |l_i0 · d_i0| ∈ [0, 1]: distance to an inverse singularity.
    pub inverse_margin: f64,
    /// |det [l_10 l_20 l_30]| ∈ [0, 1]: distance to an architecture singularity.
    pub architecture_margin: f64,
    /// |det [r_1 r_2 r_3]| ∈ [0, 1]: distance to a constraint singularity.
    pub constraint_margin: f64,
    /// μ of eq 15 on J_oh.
    pub conditioning_index: f64,
    /// Kinds whose margin is below the threshold given to [`classify`].
    pub kinds: SingularityKinds,
}

/// Classifies a configuration; a margin below `threshold` counts as that singularity.
pub fn classify(
    model: &RobotModel,
    configuration: &Configuration,
    threshold: f64,
) -> SingularityReport {
    let jq = actuation_diagonal(model, configuration);
    let inverse_margin = jq.iter().fold(f64::INFINITY, |m, c| m.min(c.abs()));
    let [l0, l1, l2] = configuration.leg_directions;
    let architecture_margin = Matrix3::from_columns(&[l0, l1, l2]).determinant().abs();
    let [r0, r1, r2] = constraint_directions(model, configuration);
    let constraint_margin = Matrix3::from_columns(&[r0, r1, r2]).determinant().abs();
    SingularityReport {
        inverse_margin,
        architecture_margin,
        constraint_margin,
        conditioning_index: conditioning_index(model, configuration),
        kinds: SingularityKinds {
            inverse: inverse_margin < threshold,
            architecture: architecture_margin < threshold,
            constraint: constraint_margin < threshold,
        },
    }
}
