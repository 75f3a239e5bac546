//! Feasibility of a motion before it starts: every sampled position must have an IK solution
//! (eq 1), lie within the prismatic and U-joint limits ([`crate::limits`]) and have a
//! conditioning index μ (eq 15, [`crate::singularity`]) of at least `min_conditioning`.
//!
//! A stroke is vertical: it covers the segment from the start position down to
//! start − depth·ẑ and back, so it is checked on that segment sampled every ≤ 0.25 mm
//! (both ends included). The largest feasible depth from a start position is found by
//! bisection on the depth (to 0.01 mm); it is what a refusal reports.

use crate::kinematics::inverse_kinematics;
use crate::limits::limit_margins;
use crate::model::RobotModel;
use crate::singularity::conditioning_index;
use nalgebra::Vector3;
use std::fmt;

/// Sample spacing along a stroke (m).
pub const STROKE_SAMPLE_SPACING: f64 = 0.000_25;
/// Resolution of the maximum-depth bisection (m).
pub const DEPTH_RESOLUTION: f64 = 0.000_01;

/// Why a position cannot be commanded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Infeasibility {
    /// Eq 1 has no real root for `limb`.
    Unreachable { position: Vector3<f64>, limb: usize },
    /// Outside a joint limit: margins (m for the prismatic joints, rad for the U joints).
    JointLimit {
        position: Vector3<f64>,
        prismatic_margin: f64,
        ujoint_margin: f64,
    },
    /// Conditioning index below the threshold.
    Conditioning {
        position: Vector3<f64>,
        index: f64,
        min: f64,
    },
    /// NaN or infinity.
    NonFinite,
}

fn mm(p: &Vector3<f64>) -> String {
    format!("({:.1}, {:.1}, {:.1}) mm", p.x * 1e3, p.y * 1e3, p.z * 1e3)
}

impl fmt::Display for Infeasibility {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Infeasibility::Unreachable { position, limb } => {
                write!(f, "limb {limb} cannot reach {}", mm(position))
            }
            Infeasibility::JointLimit {
                position,
                prismatic_margin,
                ujoint_margin,
            } => {
                if *prismatic_margin < 0.0 {
                    write!(
                        f,
                        "prismatic limit exceeded by {:.2} mm at {}",
                        -prismatic_margin * 1e3,
                        mm(position)
                    )
                } else {
                    write!(
                        f,
                        "U-joint limit exceeded by {:.2}° at {}",
                        (-ujoint_margin).to_degrees(),
                        mm(position)
                    )
                }
            }
            Infeasibility::Conditioning {
                position,
                index,
                min,
            } => write!(
                f,
                "conditioning index {index:.4} < min_conditioning_index {min} at {}",
                mm(position)
            ),
            Infeasibility::NonFinite => f.write_str("position is NaN or infinite"),
        }
    }
}

/// Checks one position.
pub fn check_position(
    model: &RobotModel,
    position: &Vector3<f64>,
    min_conditioning: f64,
) -> Result<(), Infeasibility> {
    if !position.iter().all(|c| c.is_finite()) {
        return Err(Infeasibility::NonFinite);
    }
    let configuration = match inverse_kinematics(model, position) {
        Ok(c) => c,
        Err(crate::ModelError::UnreachablePosition { limb }) => {
            return Err(Infeasibility::Unreachable {
                position: *position,
                limb,
            })
        }
        Err(_) => return Err(Infeasibility::NonFinite),
    };
    let margins = limit_margins(model, &configuration);
    if !margins.within() {
        return Err(Infeasibility::JointLimit {
            position: *position,
            prismatic_margin: margins.prismatic,
            ujoint_margin: margins.ujoint,
        });
    }
    let index = conditioning_index(model, &configuration);
    if index < min_conditioning {
        return Err(Infeasibility::Conditioning {
            position: *position,
            index,
            min: min_conditioning,
        });
    }
    Ok(())
}

/// Checks every position of a sampled path; the first failure is returned.
pub fn check_path(
    model: &RobotModel,
    positions: impl IntoIterator<Item = Vector3<f64>>,
    min_conditioning: f64,
) -> Result<(), Infeasibility> {
    positions
        .into_iter()
        .try_for_each(|p| check_position(model, &p, min_conditioning))
}

/// Checks a vertical stroke of `depth` below `start`.
pub fn check_stroke(
    model: &RobotModel,
    start: &Vector3<f64>,
    depth: f64,
    min_conditioning: f64,
) -> Result<(), Infeasibility> {
    if !depth.is_finite() || depth < 0.0 {
        return Err(Infeasibility::NonFinite);
    }
    let n = ((depth / STROKE_SAMPLE_SPACING).ceil() as usize).max(1);
    check_path(
        model,
        (0..=n).map(|k| start - depth * (k as f64 / n as f64) * Vector3::z()),
        min_conditioning,
    )
}

/// The largest depth ≤ `upper` whose stroke from `start` is feasible (0 if `start` is not).
pub fn max_stroke_depth(
    model: &RobotModel,
    start: &Vector3<f64>,
    min_conditioning: f64,
    upper: f64,
) -> f64 {
    if check_stroke(model, start, 0.0, min_conditioning).is_err() {
        return 0.0;
    }
    if check_stroke(model, start, upper, min_conditioning).is_ok() {
        return upper;
    }
    let (mut ok, mut bad) = (0.0, upper);
    while bad - ok > DEPTH_RESOLUTION {
        let mid = 0.5 * (ok + bad);
        if check_stroke(model, start, mid, min_conditioning).is_ok() {
            ok = mid;
        } else {
            bad = mid;
        }
    }
    ok
}

/// A refused compression depth, with the largest depth that would work from there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeRefusal {
    pub start: Vector3<f64>,
    pub depth: f64,
    pub max_depth: f64,
    pub reason: Infeasibility,
}

impl fmt::Display for StrokeRefusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a {:.1} mm stroke from {} is not feasible ({}); the largest feasible depth from this start position is {:.1} mm",
            self.depth * 1e3,
            mm(&self.start),
            self.reason,
            // Rounded down, so the reported depth is always feasible.
            (self.max_depth * 1e4).floor() / 10.0
        )
    }
}

impl std::error::Error for StrokeRefusal {}

/// Checks a compression stroke; a refusal carries the largest feasible depth.
pub fn check_compression(
    model: &RobotModel,
    start: &Vector3<f64>,
    depth: f64,
    min_conditioning: f64,
) -> Result<(), StrokeRefusal> {
    check_stroke(model, start, depth, min_conditioning).map_err(|reason| StrokeRefusal {
        start: *start,
        depth,
        max_depth: max_stroke_depth(model, start, min_conditioning, depth),
        reason,
    })
}
