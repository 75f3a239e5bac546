//! The one error type of the model. Every failure is a value, never a panic or a NaN.

use std::fmt;

/// Why a model computation could not produce a result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// A parameter value describes no buildable robot.
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// An input contained NaN or an infinity.
    NonFiniteInput { what: &'static str },
    /// Inverse kinematics: limb `limb` cannot reach the platform position (eq 1 has no real root).
    UnreachablePosition { limb: usize },
    /// Forward kinematics: the three spheres do not intersect (nut displacements out of reach).
    UnreachableJoints,
    /// Forward kinematics: the sphere centres are collinear; no unique assembly.
    DegenerateConfiguration,
    /// The 3×3 Jacobian (eq 5) cannot be inverted here: the robot is at a singularity.
    Singular,
    /// An operation needs a feature of the geometry it does not have (e.g. eq 18 needs θ = 0).
    Unsupported { reason: &'static str },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::InvalidParameter {
                name,
                value,
                reason,
            } => write!(f, "invalid parameter {name} = {value}: {reason}"),
            ModelError::NonFiniteInput { what } => write!(f, "{what} is NaN or infinite"),
            ModelError::UnreachablePosition { limb } => write!(
                f,
                "platform position out of reach of limb {} (no real solution of eq 1)",
                limb + 1
            ),
            ModelError::UnreachableJoints => write!(
                f,
                "nut displacements out of reach: the three leg spheres do not intersect"
            ),
            ModelError::DegenerateConfiguration => {
                write!(
                    f,
                    "degenerate configuration: the leg sphere centres are collinear"
                )
            }
            ModelError::Singular => {
                write!(f, "singular configuration: the Jacobian is not invertible")
            }
            ModelError::Unsupported { reason } => write!(f, "unsupported: {reason}"),
        }
    }
}

impl std::error::Error for ModelError {}
