//! One dimensionless design n = [a/S, b/S, l/S, α] and its evaluation by the mixed index of
//! eq 19 (Section IV-B/C of Li & Xu).
//!
//! # How a design is evaluated (our reading of the paper)
//! 1. The geometry is built at a half stroke S with φ = 22°, twist θ = 0 and the home position
//!    at mid stroke (d_i = 0). A design with l ≤ |a − b| cannot hang below the base:
//!    infeasible.
//! 2. The usable cylinder U is eq 18 with R maximising V_U = π R² (z_1 − z_2)
//!    ([`cpr_model::workspace::usable_cylinder_closed_form`]). No cylinder: infeasible.
//! 3. μ ([`cpr_model::singularity::conditioning_index`], eq 15–16) is sampled on the two end
//!    planes of U (z_1 and z_2) in polar coordinates: radius in 5 segments (r = kR/5,
//!    k = 0…5, the centre counted once) and angle every 60°, i.e. 31 samples per plane,
//!    62 in all. At every sample the inverse kinematics must succeed and both joint limits
//!    (|d_i| ≤ S, U-joint angles within ±φ, see [`cpr_model::limits`]) must hold, with a
//!    tolerance of 1e-9 (relative to S, resp. in radians): eq 18's cylinder touches the
//!    prismatic limit exactly at six of the samples. Any violation: infeasible.
//! 4. GDI ε (eq 17) is the mean of μ over the 62 samples (the discrete form of ∫μ dV / V
//!    on the planes where the paper evaluates it). Eq 19's ε_i is read as this one global ε,
//!    so the objective is
//!    `f = min_i (w_c μ_i + (1 − w_c) ε) = w_c min_i μ_i + (1 − w_c) ε`.
//!
//! By the robot's 120° symmetry (and its mirror symmetry with θ = 0), μ and the limits at
//! angle ψ equal those at ψ + 120°, so the fast path evaluates only the angles 0° and 60° of
//! each ring (weights 3) and the centre (weight 1): 22 configurations instead of 62, with the
//! same mean and minimum (checked against the full sampling in the tests).
//!
//! The objective depends on a and b only through a − b: J_oh divides the moment columns
//! (b_i × l_i0) by b, leaving u_i × l_i0, and both the leg directions (through p + b_i − a_i)
//! and eq 18 depend on a − b. Designs with equal a − b tie (the optimiser reports the one with
//! b/S = 0.5, as the paper does).
//!
//! cpr-model's eq 18 ([`usable_cylinder_closed_form`]) also requires both square roots to be
//! real at R = 0, i.e. a − b + S cos α ≤ l (a nut at +S can reach the axis). The refined
//! optimum of eq 19 lies on that edge; beyond it the design is "infeasible" only because eq 18
//! is not evaluated there.
//!
//! Everything is dimensionless: μ is invariant under scaling of S (J_oh divides the moment
//! columns by b), so the objective does not depend on the S chosen for the evaluation.

use cpr_model::kinematics::inverse_kinematics;
use cpr_model::limits::limit_margins;
use cpr_model::singularity::conditioning_index;
use cpr_model::workspace::{usable_cylinder_closed_form, UsableCylinder};
use cpr_model::{DynamicParams, Geometry, ModelError, RobotModel, RobotParams};
use nalgebra::Vector3;
use serde::Serialize;
use std::f64::consts::PI;
use std::fmt;

/// U-joint limit φ of the optimisation (Section IV-B), degrees.
pub const UJOINT_LIMIT_DEG: f64 = 22.0;
/// Half stroke used for dimensionless evaluations (any value gives the same objective).
pub const REFERENCE_HALF_STROKE: f64 = 0.05;
/// Tolerance of the limit checks at the samples (relative to S for |d| ≤ S; radians for φ).
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// Lower and upper bounds of the design variables (Section IV-B):
/// a/S ∈ [0.5, 5], b/S ∈ [0.5, 5], l/S ∈ [1, 5], α ∈ [0°, 90°].
pub const LOWER: [f64; 4] = [0.5, 0.5, 1.0, 0.0];
pub const UPPER: [f64; 4] = [5.0, 5.0, 5.0, 90.0];
/// Names of the design variables, in order.
pub const VARIABLE_NAMES: [&str; 4] = ["a/S", "b/S", "l/S", "alpha_deg"];

/// Dimensionless design variables n = [a/S, b/S, l/S, α].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Design {
    pub a_over_s: f64,
    pub b_over_s: f64,
    pub l_over_s: f64,
    pub alpha_deg: f64,
}

impl Design {
    /// The paper's optimum for w_c = 0.5: a/S = 4.5, b/S = 0.5, l/S = 5.0, α = 30°.
    pub const PAPER: Design = Design {
        a_over_s: 4.5,
        b_over_s: 0.5,
        l_over_s: 5.0,
        alpha_deg: 30.0,
    };

    pub fn new(a_over_s: f64, b_over_s: f64, l_over_s: f64, alpha_deg: f64) -> Design {
        Design {
            a_over_s,
            b_over_s,
            l_over_s,
            alpha_deg,
        }
    }

    pub fn to_array(self) -> [f64; 4] {
        [self.a_over_s, self.b_over_s, self.l_over_s, self.alpha_deg]
    }

    pub fn from_array(v: [f64; 4]) -> Design {
        Design::new(v[0], v[1], v[2], v[3])
    }

    /// The geometry at half stroke S (φ = 22°, θ = 0).
    pub fn geometry(&self, half_stroke: f64) -> Geometry {
        Geometry {
            base_radius: self.a_over_s * half_stroke,
            platform_radius: self.b_over_s * half_stroke,
            leg_length: self.l_over_s * half_stroke,
            rail_angle: self.alpha_deg.to_radians(),
            twist_angle: 0.0,
            half_stroke,
            ujoint_limit: UJOINT_LIMIT_DEG.to_radians(),
        }
    }

    /// The dimensionless design of a geometry (its φ and θ are not part of the design).
    pub fn from_geometry(g: &Geometry) -> Design {
        let s = g.half_stroke;
        Design::new(
            g.base_radius / s,
            g.platform_radius / s,
            g.leg_length / s,
            g.rail_angle.to_degrees(),
        )
    }

    /// True when every variable lies within [`LOWER`], [`UPPER`] (inclusive).
    pub fn within_bounds(&self) -> bool {
        self.to_array()
            .iter()
            .zip(LOWER.iter().zip(UPPER.iter()))
            .all(|(v, (lo, hi))| *v >= *lo && *v <= *hi)
    }
}

impl fmt::Display for Design {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a/S = {:.3}, b/S = {:.3}, l/S = {:.3}, α = {:.2}°",
            self.a_over_s, self.b_over_s, self.l_over_s, self.alpha_deg
        )
    }
}

/// Why a design gets no objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Infeasible {
    /// l ≤ |a − b| or another parameter out of its domain.
    Geometry(ModelError),
    /// Eq 18 gives no cylinder of positive volume.
    NoUsableCylinder,
    /// Inverse kinematics fails at a sample.
    Unreachable,
    /// |d_i| > S at a sample.
    PrismaticLimit,
    /// A U-joint angle beyond ±φ at a sample.
    UJointLimit,
    /// The usable cylinder is smaller than a required minimum (constrained search).
    TooSmall,
}

impl fmt::Display for Infeasible {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Infeasible::Geometry(e) => write!(f, "{e}"),
            Infeasible::NoUsableCylinder => write!(f, "eq 18 gives no usable cylinder"),
            Infeasible::Unreachable => {
                write!(f, "a sample of the usable cylinder is out of reach")
            }
            Infeasible::PrismaticLimit => write!(f, "|d_i| > S at a sample"),
            Infeasible::UJointLimit => write!(f, "U-joint angle beyond ±φ at a sample"),
            Infeasible::TooSmall => write!(f, "usable cylinder below the required size"),
        }
    }
}

/// How the end planes of the usable cylinder are sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    /// Radius segments (the paper: 5).
    pub rings: usize,
    /// Points per ring (the paper: 6, every 60°).
    pub angles: usize,
    /// Use the 120° symmetry (only valid with `angles` = 6): 22 instead of 62 evaluations.
    pub symmetric: bool,
}

impl Sampling {
    /// The paper's sampling, evaluated through the symmetry.
    pub const PAPER: Sampling = Sampling {
        rings: 5,
        angles: 6,
        symmetric: true,
    };
    /// The paper's sampling, all 62 points evaluated.
    pub const PAPER_FULL: Sampling = Sampling {
        rings: 5,
        angles: 6,
        symmetric: false,
    };

    /// Samples as (radius fraction, angle rad, weight) on one plane.
    fn points(&self) -> Vec<(f64, f64, f64)> {
        let mut points = vec![(0.0, 0.0, 1.0)];
        let symmetric = self.symmetric && self.angles == 6;
        for ring in 1..=self.rings {
            let r = ring as f64 / self.rings as f64;
            if symmetric {
                points.push((r, 0.0, 3.0));
                points.push((r, PI / 3.0, 3.0));
            } else {
                for k in 0..self.angles {
                    points.push((r, 2.0 * PI * k as f64 / self.angles as f64, 1.0));
                }
            }
        }
        points
    }
}

/// The result of evaluating one feasible design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    pub design: Design,
    /// Usable cylinder of eq 18 at the evaluation's half stroke.
    pub cylinder: UsableCylinder,
    pub half_stroke: f64,
    /// min μ over the samples.
    pub min_mu: f64,
    /// GDI ε: mean μ over the samples.
    pub gdi: f64,
    /// Number of samples (62 for the paper's sampling).
    pub samples: usize,
}

impl Evaluation {
    /// Eq 19: f = w_c min μ + (1 − w_c) ε.
    pub fn objective(&self, wc: f64) -> f64 {
        mixed_index(self.min_mu, self.gdi, wc)
    }
    pub fn radius_over_s(&self) -> f64 {
        self.cylinder.radius / self.half_stroke
    }
    pub fn height_over_s(&self) -> f64 {
        self.cylinder.height / self.half_stroke
    }
}

/// Eq 19 from its two ingredients.
pub fn mixed_index(min_mu: f64, gdi: f64, wc: f64) -> f64 {
    wc * min_mu + (1.0 - wc) * gdi
}

/// Builds the model of a geometry with the prototype's dynamics (dynamics play no role here).
pub fn model_of(geometry: Geometry) -> Result<RobotModel, ModelError> {
    RobotModel::new(RobotParams {
        geometry,
        dynamics: DynamicParams::prototype(),
    })
}

/// Evaluates a design at half stroke S with the paper's sampling (fast path).
pub fn evaluate(design: &Design, half_stroke: f64) -> Result<Evaluation, Infeasible> {
    evaluate_with(design, half_stroke, Sampling::PAPER)
}

/// Evaluates a design at half stroke S.
pub fn evaluate_with(
    design: &Design,
    half_stroke: f64,
    sampling: Sampling,
) -> Result<Evaluation, Infeasible> {
    let geometry = design.geometry(half_stroke);
    let model = model_of(geometry).map_err(Infeasible::Geometry)?;
    evaluate_model(&model, sampling).map(|(cylinder, min_mu, gdi, samples)| Evaluation {
        design: *design,
        cylinder,
        half_stroke,
        min_mu,
        gdi,
        samples,
    })
}

/// The usable cylinder of eq 18 and the μ statistics on its end planes for any model
/// (its own φ and S): (cylinder, min μ, mean μ, number of samples).
pub fn evaluate_model(
    model: &RobotModel,
    sampling: Sampling,
) -> Result<(UsableCylinder, f64, f64, usize), Infeasible> {
    let cylinder = usable_cylinder_closed_form(model.geometry()).map_err(|e| match e {
        ModelError::InvalidParameter { .. } => Infeasible::Geometry(e),
        _ => Infeasible::NoUsableCylinder,
    })?;
    evaluate_cylinder(model, cylinder, sampling)
}

/// μ statistics on the end planes of a given cylinder, with the feasibility checks of
/// [`evaluate_model`].
pub fn evaluate_cylinder(
    model: &RobotModel,
    cylinder: UsableCylinder,
    sampling: Sampling,
) -> Result<(UsableCylinder, f64, f64, usize), Infeasible> {
    let g = model.geometry();
    if !(cylinder.radius > 0.0 && cylinder.height > 0.0) {
        return Err(Infeasible::NoUsableCylinder);
    }
    let points = sampling.points();
    let planes = [cylinder.z_top, cylinder.z_bottom];
    // Feasibility of every sample first (cheap), then μ.
    let mut configurations = Vec::with_capacity(2 * points.len());
    for z in planes {
        for &(fraction, angle, weight) in &points {
            let r = fraction * cylinder.radius;
            let p = Vector3::new(r * angle.cos(), r * angle.sin(), z);
            let c = inverse_kinematics(model, &p).map_err(|_| Infeasible::Unreachable)?;
            let margins = limit_margins(model, &c);
            if margins.prismatic < -LIMIT_TOLERANCE * g.half_stroke {
                return Err(Infeasible::PrismaticLimit);
            }
            if margins.ujoint < -LIMIT_TOLERANCE {
                return Err(Infeasible::UJointLimit);
            }
            configurations.push((c, weight));
        }
    }
    let mut min_mu = f64::INFINITY;
    let mut sum = 0.0;
    let mut weights = 0.0;
    for (c, weight) in &configurations {
        let mu = conditioning_index(model, c);
        min_mu = min_mu.min(mu);
        sum += weight * mu;
        weights += weight;
    }
    Ok((cylinder, min_mu, sum / weights, weights.round() as usize))
}

/// The polar sample positions of the paper on the end planes of a cylinder (all 62 points),
/// for plotting and reports.
pub fn sample_positions(cylinder: &UsableCylinder) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for z in [cylinder.z_top, cylinder.z_bottom] {
        for (fraction, angle, _) in Sampling::PAPER_FULL.points() {
            let r = fraction * cylinder.radius;
            out.push(Vector3::new(r * angle.cos(), r * angle.sin(), z));
        }
    }
    out
}
