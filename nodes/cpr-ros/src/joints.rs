//! The robot's joints on /cpr/joint_states: `screw_1`, `screw_2`, `screw_3` (DESIGN.md §4,
//! the screw angles θ_i of eq 2), and reading one of a JointState's arrays in that order.

use cpr_msgs::sensor_msgs::JointState;

/// Joint names of the three screws, in limb order i = 0, 1, 2.
pub const SCREW_JOINTS: [&str; 3] = ["screw_1", "screw_2", "screw_3"];

/// One array of `state` (`values` is its position, velocity or effort; `what` names it in
/// errors) in screw_1..3 order: by name when the message names as many joints as the array
/// has values, else by index. Errors say which joint is missing, how many entries there
/// are, or that a value is not finite.
pub fn screw_values(state: &JointState, values: &[f64], what: &str) -> Result<[f64; 3], String> {
    let by_name = state.name.len() == values.len();
    let mut out = [0.0; 3];
    for (i, wanted) in SCREW_JOINTS.iter().enumerate() {
        let index = if by_name {
            state
                .name
                .iter()
                .position(|n| n == wanted)
                .ok_or_else(|| format!("joint state has no joint {wanted}"))?
        } else {
            i
        };
        out[i] = *values
            .get(index)
            .ok_or_else(|| format!("joint state {what} has {} entries", values.len()))?;
    }
    if out.iter().all(|v| v.is_finite()) {
        Ok(out)
    } else {
        Err(format!("joint state {what} is not finite"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(names: &[&str], position: &[f64]) -> JointState {
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: position.to_vec(),
            ..JointState::default()
        }
    }

    #[test]
    fn values_follow_the_names_when_given() {
        let s = state(&["screw_3", "screw_1", "screw_2"], &[3.0, 1.0, 2.0]);
        assert_eq!(
            screw_values(&s, &s.position, "position"),
            Ok([1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn values_follow_the_index_without_names() {
        let s = state(&[], &[1.0, 2.0, 3.0]);
        assert_eq!(
            screw_values(&s, &s.position, "position"),
            Ok([1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn missing_short_and_non_finite_are_errors_naming_the_cause() {
        let s = state(&["screw_1", "screw_2", "elbow"], &[1.0, 2.0, 3.0]);
        let e = screw_values(&s, &s.position, "position").unwrap_err();
        assert!(e.contains("screw_3"), "{e}");
        let s = state(&[], &[1.0, 2.0]);
        let e = screw_values(&s, &s.position, "position").unwrap_err();
        assert!(e.contains("position has 2 entries"), "{e}");
        let s = state(&[], &[1.0, f64::NAN, 3.0]);
        let e = screw_values(&s, &s.position, "velocity").unwrap_err();
        assert!(e.contains("velocity is not finite"), "{e}");
    }
}
