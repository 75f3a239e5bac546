//! Checking a task-space setpoint before it becomes a joint setpoint (the IK node's core):
//! finite values, reachable, inside the joint limits, and away from singularities.

use crate::control::TaskSetpoint;
use crate::jacobian::{screw_motion, ScrewMotion};
use crate::kinematics::inverse_kinematics;
use crate::limits::limit_margins;
use crate::model::RobotModel;
use crate::singularity::conditioning_index;
use std::fmt;

/// Why a setpoint was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SetpointRejection {
    /// NaN or infinite position, velocity or acceleration.
    NonFinite,
    /// Eq 1 has no root for this limb.
    Unreachable { limb: usize },
    /// A nut beyond ±S (margin in m, negative).
    PrismaticLimit { margin: f64 },
    /// A U-joint angle beyond ±φ (margin in rad, negative).
    UJointLimit { margin: f64 },
    /// μ below the threshold.
    NearSingular {
        conditioning_index: f64,
        threshold: f64,
    },
    /// The Jacobian could not be inverted.
    Singular,
}

impl fmt::Display for SetpointRejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetpointRejection::NonFinite => write!(f, "setpoint has NaN or infinite values"),
            SetpointRejection::Unreachable { limb } => {
                write!(f, "setpoint out of reach of limb {}", limb + 1)
            }
            SetpointRejection::PrismaticLimit { margin } => {
                write!(
                    f,
                    "setpoint beyond the prismatic limit by {:.2} mm",
                    -margin * 1e3
                )
            }
            SetpointRejection::UJointLimit { margin } => {
                write!(
                    f,
                    "setpoint beyond the U-joint limit by {:.2} deg",
                    -margin.to_degrees()
                )
            }
            SetpointRejection::NearSingular {
                conditioning_index,
                threshold,
            } => write!(
                f,
                "setpoint near a singularity: mu = {conditioning_index:.4} < {threshold}"
            ),
            SetpointRejection::Singular => write!(f, "setpoint at a singularity"),
        }
    }
}

/// A checked joint setpoint and the conditioning index where it lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckedSetpoint {
    pub motion: ScrewMotion,
    pub conditioning_index: f64,
}

/// IK + J + J̇ of a task setpoint, refused when it is not safe to track.
pub fn check_task_setpoint(
    model: &RobotModel,
    setpoint: &TaskSetpoint,
    min_conditioning_index: f64,
) -> Result<CheckedSetpoint, SetpointRejection> {
    let finite = setpoint
        .position
        .iter()
        .chain(setpoint.velocity.iter())
        .chain(setpoint.acceleration.iter())
        .all(|c| c.is_finite());
    if !finite {
        return Err(SetpointRejection::NonFinite);
    }
    let configuration = inverse_kinematics(model, &setpoint.position).map_err(|e| match e {
        crate::ModelError::UnreachablePosition { limb } => SetpointRejection::Unreachable { limb },
        _ => SetpointRejection::NonFinite,
    })?;
    let margins = limit_margins(model, &configuration);
    if margins.prismatic < 0.0 {
        return Err(SetpointRejection::PrismaticLimit {
            margin: margins.prismatic,
        });
    }
    if margins.ujoint < 0.0 {
        return Err(SetpointRejection::UJointLimit {
            margin: margins.ujoint,
        });
    }
    let mu = conditioning_index(model, &configuration);
    if mu < min_conditioning_index {
        return Err(SetpointRejection::NearSingular {
            conditioning_index: mu,
            threshold: min_conditioning_index,
        });
    }
    let motion = screw_motion(
        model,
        &configuration,
        &setpoint.velocity,
        &setpoint.acceleration,
    )
    .map_err(|_| SetpointRejection::Singular)?;
    Ok(CheckedSetpoint {
        motion,
        conditioning_index: mu,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn setpoint(p: Vector3<f64>) -> TaskSetpoint {
        TaskSetpoint {
            position: p,
            velocity: Vector3::new(0.0, 0.0, -0.1),
            acceleration: Vector3::zeros(),
        }
    }

    #[test]
    fn accepts_the_home_position_and_rejects_bad_ones() {
        let model = RobotModel::prototype();
        let ok = check_task_setpoint(&model, &setpoint(model.home_position()), 0.05).unwrap();
        assert!(ok.motion.angle.norm() < 1e-9 && ok.conditioning_index > 0.05);
        let nan = setpoint(Vector3::new(f64::NAN, 0.0, -0.12));
        assert_eq!(
            check_task_setpoint(&model, &nan, 0.05),
            Err(SetpointRejection::NonFinite)
        );
        let far = setpoint(Vector3::new(0.0, 0.0, -0.5));
        assert!(matches!(
            check_task_setpoint(&model, &far, 0.05),
            Err(SetpointRejection::Unreachable { .. })
        ));
        let low = setpoint(Vector3::new(0.0, 0.0, -0.19));
        assert!(matches!(
            check_task_setpoint(&model, &low, 0.05),
            Err(SetpointRejection::PrismaticLimit { .. })
        ));
        let side = setpoint(Vector3::new(0.09, 0.0, -0.12));
        assert!(check_task_setpoint(&model, &side, 0.05).is_err());
        let strict = check_task_setpoint(&model, &setpoint(model.home_position()), 0.999);
        assert!(matches!(
            strict,
            Err(SetpointRejection::NearSingular { .. })
        ));
        assert!(strict.unwrap_err().to_string().contains("mu ="));
    }
}
