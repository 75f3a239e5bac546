//! The `cpr-description` command line: the URDF on stdout, bad input as one line and exit 2.

use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpr-description"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap()
}

fn refused(args: &[&str], naming: &str) {
    let out = run(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    assert!(out.stdout.is_empty());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("cpr-description: ") && err.contains(naming),
        "{err}"
    );
}

#[test]
fn urdf_of_a_parameter_file_is_printed_on_stdout() {
    let out = run(&["urdf", "--params", "params/guideline.yaml"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let yaml = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../params/guideline.yaml"
    ))
    .unwrap();
    let params = cpr_description::params_from_yaml(&yaml, "guideline").unwrap();
    assert_eq!(text, cpr_description::urdf(&params).unwrap());
    assert!(text.contains("a = 0.2706 m"), "the guideline's base radius");
}

#[test]
fn without_params_the_urdf_is_the_prototypes() {
    let out = run(&["urdf"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let expected = cpr_description::urdf(&cpr_model::RobotParams::prototype()).unwrap();
    assert_eq!(text, expected);
}

#[test]
fn a_missing_parameter_file_is_one_line_and_exit_2() {
    refused(&["urdf", "--params", "no/such.yaml"], "no/such.yaml");
}

#[test]
fn a_parameter_file_with_an_unbuildable_robot_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.yaml");
    std::fs::write(
        &path,
        "/**:\n  ros__parameters:\n    geometry:\n      half_stroke: -0.01\n",
    )
    .unwrap();
    refused(
        &["urdf", "--params", path.to_str().unwrap()],
        "geometry.half_stroke",
    );
}

#[test]
fn malformed_yaml_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.yaml");
    std::fs::write(&path, "/**:\n  ros__parameters: [\n").unwrap();
    refused(&["urdf", "--params", path.to_str().unwrap()], "broken.yaml");
}

#[test]
fn unknown_commands_and_arguments_are_one_line_and_exit_2() {
    refused(&[], "missing command");
    refused(&["sdf"], "'sdf'");
    refused(&["urdf", "--param", "x"], "'--param'");
    refused(&["urdf", "--params"], "--params needs a file");
}

#[test]
fn help_is_printed_with_exit_0() {
    let out = run(&["--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8(out.stdout)
        .unwrap()
        .contains("usage: cpr-description urdf"));
}
