//! The IK node's core: a task-space setpoint becomes a joint setpoint, θ_d = 2π d/p by IK
//! (eq 1–2), θ̇_d = J ṗ/k, θ̈_d = (J p̈ + J̇ ṗ)/k (eq 5), once it is checked: finite values,
//! reachable, inside the joint limits, away from singularities (μ ≥ `min_conditioning_index`,
//! eq 15). A refused setpoint is counted and the last valid position is held (republished
//! with zero rate and acceleration) — or nothing is published while there is none yet. The
//! measured joints give the platform position by FK.

use cpr_model::control::TaskSetpoint;
use cpr_model::jacobian::{screw_motion, ScrewMotion};
use cpr_model::kinematics::forward_kinematics_from_screw_angles;
use cpr_model::kinematics::inverse_kinematics;
use cpr_model::limits::limit_margins;
use cpr_model::singularity::conditioning_index;
use cpr_model::RobotModel;
use nalgebra::Vector3;
use std::fmt;

cpr_params::parameters! {
    /// The IK node's parameters (`/cpr/cpr_ik`), besides the robot model's.
    pub struct IkParams {
        /// setpoints where mu (eq 15) is below this are rejected
        min_conditioning_index: f64 = 0.05 => [range(0.0, 1.0)];
    }
}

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
        cpr_model::ModelError::UnreachablePosition { limb } => {
            SetpointRejection::Unreachable { limb }
        }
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

/// What became of a task setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkOutcome {
    /// Accepted: publish this joint motion.
    Accepted(ScrewMotion),
    /// Refused: publish the last valid position at rest (the hold), report the reason.
    Held(ScrewMotion, SetpointRejection),
    /// Refused with no valid setpoint before it: publish nothing.
    Refused(SetpointRejection),
}

impl IkOutcome {
    /// The joint motion to publish, if any.
    pub fn motion(&self) -> Option<&ScrewMotion> {
        match self {
            IkOutcome::Accepted(m) | IkOutcome::Held(m, _) => Some(m),
            IkOutcome::Refused(_) => None,
        }
    }

    /// Why it was refused, if it was.
    pub fn rejection(&self) -> Option<SetpointRejection> {
        match self {
            IkOutcome::Accepted(_) => None,
            IkOutcome::Held(_, r) | IkOutcome::Refused(r) => Some(*r),
        }
    }
}

/// Counters for /diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkCounters {
    pub accepted: u64,
    pub rejected: u64,
    pub fk_failures: u64,
    pub min_conditioning_seen: f64,
    pub last_rejection: Option<SetpointRejection>,
}

/// The IK node between messages.
#[derive(Debug, Clone)]
pub struct IkCore {
    model: RobotModel,
    params: IkParams,
    last_valid: Option<ScrewMotion>,
    counters: IkCounters,
}

impl IkCore {
    pub fn new(model: RobotModel, params: IkParams) -> Self {
        IkCore {
            model,
            params,
            last_valid: None,
            counters: IkCounters {
                accepted: 0,
                rejected: 0,
                fk_failures: 0,
                min_conditioning_seen: 1.0,
                last_rejection: None,
            },
        }
    }

    pub fn set_params(&mut self, params: IkParams) {
        self.params = params;
    }

    pub fn params(&self) -> &IkParams {
        &self.params
    }

    pub fn counters(&self) -> IkCounters {
        self.counters
    }

    /// A task setpoint: accepted, or refused with the last valid position held.
    pub fn task_setpoint(&mut self, setpoint: &TaskSetpoint) -> IkOutcome {
        match check_task_setpoint(&self.model, setpoint, self.params.min_conditioning_index) {
            Ok(checked) => {
                self.counters.accepted += 1;
                self.counters.min_conditioning_seen = self
                    .counters
                    .min_conditioning_seen
                    .min(checked.conditioning_index);
                self.last_valid = Some(checked.motion);
                IkOutcome::Accepted(checked.motion)
            }
            Err(reason) => {
                self.counters.rejected += 1;
                self.counters.last_rejection = Some(reason);
                match self.last_valid.as_mut() {
                    Some(held) => {
                        held.rate = Vector3::zeros();
                        held.acceleration = Vector3::zeros();
                        IkOutcome::Held(*held, reason)
                    }
                    None => IkOutcome::Refused(reason),
                }
            }
        }
    }

    /// The platform position (m, cpr_base) of measured screw angles by FK; None (counted)
    /// when they have no FK solution.
    pub fn platform_position(&mut self, screw_angles: &Vector3<f64>) -> Option<Vector3<f64>> {
        match forward_kinematics_from_screw_angles(&self.model, screw_angles) {
            Ok(c) => Some(c.platform_position),
            Err(_) => {
                self.counters.fk_failures += 1;
                None
            }
        }
    }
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
