//! Robot parameters from a ROS 2 parameter file (`params/*.yaml`, `cpr-design export`).

use cpr_model::params::PARAMETER_NAMES;
use cpr_model::RobotParams;
use cpr_params::ParameterFile;

/// The node name the parameter file is read for (`/**` blocks apply to it too).
pub const NODE_NAME: &str = "/cpr_description";

/// Reads `geometry.*` and `dynamics.*` from parameter YAML; names left out keep the prototype's
/// value (Tables I, II). `source` names the text in the one-line error message.
pub fn params_from_yaml(yaml_text: &str, source: &str) -> Result<RobotParams, String> {
    let file = ParameterFile::parse(yaml_text, source).map_err(|e| e.to_string())?;
    let values = file.parameters_for(NODE_NAME);
    for name in PARAMETER_NAMES {
        if let Some(v) = values.get(name) {
            if v.as_f64().is_none() {
                return Err(format!("{source}: key '{name}': {v} is not a number"));
            }
        }
    }
    RobotParams::from_lookup(|name| values.get(name).and_then(|v| v.as_f64()))
        .map_err(|e| format!("{source}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_parameter_file_gives_the_prototype() {
        assert_eq!(params_from_yaml("", "x.yaml"), Ok(RobotParams::prototype()));
    }

    #[test]
    fn a_parameter_overrides_the_prototype() {
        let p = params_from_yaml(
            "/**:\n  ros__parameters:\n    geometry:\n      leg_length: 0.2\n",
            "x.yaml",
        )
        .unwrap();
        assert_eq!(p.geometry.leg_length, 0.2);
    }

    #[test]
    fn a_text_value_is_refused_naming_the_key() {
        let e = params_from_yaml(
            "/**:\n  ros__parameters:\n    geometry:\n      leg_length: long\n",
            "x.yaml",
        )
        .unwrap_err();
        assert!(
            e.contains("x.yaml") && e.contains("geometry.leg_length"),
            "{e}"
        );
    }

    #[test]
    fn an_unbuildable_geometry_is_refused_with_the_reason() {
        let e = params_from_yaml(
            "/**:\n  ros__parameters:\n    geometry:\n      leg_length: 0.1\n",
            "x.yaml",
        )
        .unwrap_err();
        assert!(
            e.contains("geometry.leg_length") && e.contains("|a − b|"),
            "{e}"
        );
    }
}
