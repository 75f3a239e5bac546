//! Interop with URDF software this project did not write: `yourdfpy`
//! (tests/support/urdf_check.py) parses our URDF, finds the expected links, joints, limits and
//! masses, and its own forward kinematics, given our joint values, puts the platform and the
//! leg ends where our transforms and the model do (1e-9 m).

#[path = "../examples/support/cases.rs"]
mod cases;

use cpr_description::{params_from_yaml, Description};
use cpr_model::{RobotModel, RobotParams};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

const PIP: &str = "pip install yourdfpy==0.0.60";

fn check_with_yourdfpy(params: RobotParams, count: usize) -> Value {
    let description = Description::new(RobotModel::new(params).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("robot.urdf");
    let json = dir.path().join("cases.json");
    std::fs::write(&urdf, description.urdf()).unwrap();
    let angles = cases::reachable_screw_angles(&description, 7, count);
    std::fs::write(&json, cases::cases_json(&description, &angles).to_string()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/support/urdf_check.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&urdf)
        .arg(&json)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): install Python 3 and `{PIP}`"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(3) {
        panic!("Python package yourdfpy missing: `{PIP}`\n{stderr}");
    }
    assert!(out.status.success(), "urdf_check.py failed: {stderr}");
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["cases"].as_u64(), Some(count as u64 + 1));
    assert_eq!(summary["links"].as_u64(), Some(16));
    assert_eq!(summary["joints"].as_u64(), Some(15));
    assert_eq!(summary["movable_joints"].as_u64(), Some(12));
    assert!(summary["max_position_error"].as_f64().unwrap() < 1e-9);
    summary
}

#[test]
fn yourdfpy_places_the_prototype_where_our_transforms_do() {
    let summary = check_with_yourdfpy(RobotParams::prototype(), 24);
    // Table II: m_p + 3 m_s + 3 m_l.
    assert!((summary["total_mass"].as_f64().unwrap() - 2.2).abs() < 1e-12);
}

#[test]
fn yourdfpy_places_the_guideline_design_where_our_transforms_do() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/guideline.yaml");
    let params = params_from_yaml(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    check_with_yourdfpy(params, 24);
}
