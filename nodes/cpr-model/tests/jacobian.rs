//! J and J̇ against central finite differences of the kinematics.

mod common;

use common::{direction, prototype, reachable_point};
use cpr_model::inverse_kinematics;
use cpr_model::jacobian::{screw_motion, velocity_jacobian, velocity_jacobian_derivative};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn jacobian_matches_finite_differences_of_ik(p in reachable_point(), v in direction()) {
        let model = prototype();
        let c = inverse_kinematics(model, &p).unwrap();
        let j = velocity_jacobian(model, &c).unwrap();
        let h = 1e-6;
        let (Ok(plus), Ok(minus)) = (inverse_kinematics(model, &(p + h * v)), inverse_kinematics(model, &(p - h * v))) else {
            return Ok(());
        };
        let fd = (plus.nut_displacements - minus.nut_displacements) / (2.0 * h);
        prop_assert!((j * v - fd).norm() < 1e-6 * (1.0 + fd.norm()), "{:?} vs {fd:?}", j * v);
    }

    #[test]
    fn jacobian_derivative_matches_finite_differences(p in reachable_point(), v in direction(), speed in 0.01f64..1.0) {
        let model = prototype();
        let pdot = v * speed;
        let c = inverse_kinematics(model, &p).unwrap();
        let j = velocity_jacobian(model, &c).unwrap();
        let jdot = velocity_jacobian_derivative(model, &c, &j, &pdot);
        let h = 1e-6;
        let jac_at = |q: nalgebra::Vector3<f64>| inverse_kinematics(model, &q).ok().and_then(|c| velocity_jacobian(model, &c).ok());
        let (Some(jp), Some(jm)) = (jac_at(p + h * pdot), jac_at(p - h * pdot)) else { return Ok(()); };
        let fd = (jp - jm) / (2.0 * h);
        prop_assert!((jdot - fd).norm() < 1e-5 * (1.0 + fd.norm()), "{jdot} vs {fd}");
    }

    #[test]
    fn screw_motion_is_the_time_derivative_of_ik(p in reachable_point(), v in direction(), a in direction()) {
        // Along p(t) = p + v t + a t²/2, θ(t) from IK; θ̇ and θ̈ by central differences.
        let model = prototype();
        let (pdot, pddot) = (v * 0.2, a * 3.0);
        let theta = |t: f64| inverse_kinematics(model, &(p + pdot * t + pddot * (t * t / 2.0)))
            .ok().map(|c| model.screw_angles(&c.nut_displacements));
        let h = 1e-4;
        let (Some(t_plus), Some(t0), Some(t_minus)) = (theta(h), theta(0.0), theta(-h)) else { return Ok(()); };
        let c = inverse_kinematics(model, &p).unwrap();
        let m = screw_motion(model, &c, &pdot, &pddot).unwrap();
        let rate = (t_plus - t_minus) / (2.0 * h);
        let acceleration = (t_plus - 2.0 * t0 + t_minus) / (h * h);
        prop_assert!((m.angle - t0).norm() < 1e-9);
        prop_assert!((m.rate - rate).norm() < 1e-5 * (1.0 + rate.norm()));
        prop_assert!((m.acceleration - acceleration).norm() < 1e-3 * (1.0 + acceleration.norm()), "{:?} vs {acceleration:?}", m.acceleration);
    }
}
