//! The robot-model parameters every node that does kinematics or dynamics declares
//! (`geometry.*`, `dynamics.*` of params/prototype.yaml), and the model built from them.

use cpr_model::params::PARAMETER_NAMES;
use cpr_model::{ModelError, RobotModel, RobotParams};
use cpr_params::ParameterDeclaration;

/// The prototype's largest screw torque (N·m per screw): the default `torque_limit` of the
/// controller, the bridge and the trajectory's chest probe.
pub const PROTOTYPE_TORQUE_LIMIT: f64 = 0.5;

/// The supervisor's default force limit (N): `max_force` of the supervisor and of the
/// trajectory's chest probe.
pub const DEFAULT_MAX_FORCE: f64 = 1000.0;

/// Read-only declarations of the 14 model parameters, with the prototype's values as defaults.
pub fn robot_parameter_declarations() -> Vec<ParameterDeclaration> {
    let p = RobotParams::prototype();
    let (g, d) = (p.geometry, p.dynamics);
    let defaults = [
        g.base_radius,
        g.platform_radius,
        g.leg_length,
        g.rail_angle,
        g.twist_angle,
        g.half_stroke,
        g.ujoint_limit,
        d.platform_mass,
        d.nut_mass,
        d.leg_mass,
        d.screw_lead,
        d.screw_pitch_diameter,
        d.screw_friction_coefficient,
        d.gravity,
    ];
    PARAMETER_NAMES
        .iter()
        .zip(defaults)
        .map(|(name, default)| {
            ParameterDeclaration::new(*name, default)
                .description("robot model (SI units; see params/prototype.yaml)")
                .read_only()
        })
        .collect()
}

/// The robot model from parameter values (`get` returns a parameter by name), validated.
pub fn robot_model(get: impl Fn(&str) -> Option<f64>) -> Result<RobotModel, ModelError> {
    RobotModel::new(RobotParams::from_lookup(get)?)
}
