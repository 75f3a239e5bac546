//! defaults < parameter files (in order) < `-p`, for one node.

use std::path::PathBuf;

use cpr_params::{
    configure_node, parse_ros_args, resolve_parameters, ParamValue, ParameterDeclaration,
    ParameterFile, ParameterStore, SetupError, UndeclaredPolicy, COMMAND_LINE_SOURCE,
};

fn argv(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn declarations() -> Vec<ParameterDeclaration> {
    vec![
        ParameterDeclaration::new("rate", 100_i64).integer_range(1, 1000, 0),
        ParameterDeclaration::new("geometry.base_radius", 0.1).read_only(),
        ParameterDeclaration::new("label", "default"),
    ]
}

fn store() -> ParameterStore {
    let mut s = ParameterStore::new();
    s.declare_all(declarations()).unwrap();
    s
}

fn file(text: &str, name: &str) -> ParameterFile {
    ParameterFile::parse(text, name).unwrap()
}

#[test]
fn defaults_then_files_in_order_then_command_line() {
    let first = file(
        "/**:\n  ros__parameters:\n    rate: 10\n    label: first\n    geometry:\n      base_radius: 0.15\n",
        "first.yaml",
    );
    let second = file("/**:\n  ros__parameters:\n    rate: 20\n", "second.yaml");
    let args = parse_ros_args(&argv(&["p", "--ros-args", "-p", "label:=cli"])).unwrap();
    let node = args.node_identity("cpr_controller", "/cpr").unwrap();

    let mut s = store();
    resolve_parameters(
        &mut s,
        &node,
        std::slice::from_ref(&first),
        &parse_ros_args(&[]).unwrap(),
        UndeclaredPolicy::Reject,
    )
    .unwrap();
    assert_eq!(s.get_i64("rate"), Some(10));

    let mut s = store();
    resolve_parameters(
        &mut s,
        &node,
        &[first, second],
        &args,
        UndeclaredPolicy::Reject,
    )
    .unwrap();
    assert_eq!(s.get_i64("rate"), Some(20), "later file wins");
    assert_eq!(s.get_f64("geometry.base_radius"), Some(0.15));
    assert_eq!(s.get_str("label"), Some("cli"), "-p wins over files");
}

#[test]
fn later_file_wins_even_over_an_earlier_exact_block() {
    let first = file(
        "/cpr/cpr_controller:\n  ros__parameters:\n    rate: 10\n",
        "a.yaml",
    );
    let second = file("/**:\n  ros__parameters:\n    rate: 20\n", "b.yaml");
    let args = parse_ros_args(&[]).unwrap();
    let node = args.node_identity("cpr_controller", "/cpr").unwrap();
    let mut s = store();
    resolve_parameters(
        &mut s,
        &node,
        &[first, second],
        &args,
        UndeclaredPolicy::Reject,
    )
    .unwrap();
    assert_eq!(s.get_i64("rate"), Some(20));
}

#[test]
fn node_prefixed_command_line_params() {
    let args = parse_ros_args(&argv(&[
        "p",
        "--ros-args",
        "-p",
        "cpr_controller:rate:=300",
        "-p",
        "rate:=200",
        "-p",
        "other_node:rate:=999",
    ]))
    .unwrap();
    let node = args.node_identity("cpr_controller", "/cpr").unwrap();
    let mut s = store();
    resolve_parameters(&mut s, &node, &[], &args, UndeclaredPolicy::Reject).unwrap();
    assert_eq!(
        s.get_i64("rate"),
        Some(300),
        "node-specific -p beats global -p"
    );
}

#[test]
fn resolution_uses_the_remapped_name() {
    let f = file(
        "/robot/ctl:\n  ros__parameters:\n    rate: 7\n/cpr/cpr_controller:\n  ros__parameters:\n    rate: 8\n",
        "f.yaml",
    );
    let args = parse_ros_args(&argv(&[
        "p",
        "--ros-args",
        "-r",
        "__node:=ctl",
        "-r",
        "__ns:=/robot",
    ]))
    .unwrap();
    let node = args.node_identity("cpr_controller", "/cpr").unwrap();
    let mut s = store();
    resolve_parameters(&mut s, &node, &[f], &args, UndeclaredPolicy::Reject).unwrap();
    assert_eq!(s.get_i64("rate"), Some(7));
}

#[test]
fn unknown_parameter_errors_name_file_line_and_key() {
    let f = file(
        "/**:\n  ros__parameters:\n    rate: 10\n    geometry:\n      base_raduis: 0.2\n",
        "params/robot.yaml",
    );
    let args = parse_ros_args(&[]).unwrap();
    let node = args.node_identity("cpr_controller", "/cpr").unwrap();
    let mut s = store();
    let e = resolve_parameters(
        &mut s,
        &node,
        std::slice::from_ref(&f),
        &args,
        UndeclaredPolicy::Reject,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "params/robot.yaml:5: key 'geometry.base_raduis': unknown parameter \
         'geometry.base_raduis' in params/robot.yaml"
    );
    assert_eq!(
        s.get_i64("rate"),
        Some(100),
        "a rejected file applies nothing"
    );

    // Shared wildcard blocks may carry other nodes' parameters when asked.
    let mut s = store();
    resolve_parameters(
        &mut s,
        &node,
        &[f],
        &args,
        UndeclaredPolicy::IgnoreFromWildcardBlocks,
    )
    .unwrap();
    assert_eq!(s.get_i64("rate"), Some(10));

    // ...but not a block naming the node exactly.
    let exact = file(
        "/cpr/cpr_controller:\n  ros__parameters:\n    typo: 1\n",
        "exact.yaml",
    );
    let mut s = store();
    let e = resolve_parameters(
        &mut s,
        &node,
        &[exact],
        &args,
        UndeclaredPolicy::IgnoreFromWildcardBlocks,
    )
    .unwrap_err();
    assert_eq!(e.line, Some(3));
    assert!(e.reason.contains("unknown parameter 'typo'"), "{e}");
}

#[test]
fn command_line_errors_name_the_command_line() {
    let args = parse_ros_args(&argv(&["p", "--ros-args", "-p", "rate:=abc"])).unwrap();
    let node = args.node_identity("cpr_controller", "/").unwrap();
    let mut s = store();
    let e = resolve_parameters(&mut s, &node, &[], &args, UndeclaredPolicy::Reject).unwrap_err();
    assert_eq!(e.source, COMMAND_LINE_SOURCE);
    assert_eq!(
        e.to_string(),
        "command line (-p): key 'rate': parameter 'rate' has invalid type: expected [integer] got [string] \"abc\""
    );
    let args = parse_ros_args(&argv(&["p", "--ros-args", "-p", "nope:=1"])).unwrap();
    let e = resolve_parameters(
        &mut s,
        &node,
        &[],
        &args,
        UndeclaredPolicy::IgnoreFromWildcardBlocks,
    )
    .unwrap_err();
    assert!(e.reason.contains("unknown parameter 'nope'"), "{e}");
}

#[test]
fn configure_node_end_to_end_with_prototype_file() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/prototype.yaml");
    let decls = vec![
        ParameterDeclaration::new("geometry.base_radius", 0.1).read_only(),
        ParameterDeclaration::new("rate", 100_i64),
    ];
    let configured = configure_node(
        &argv(&[
            "cpr_controller",
            "--ros-args",
            "--params-file",
            path,
            "-r",
            "__ns:=/cpr",
            "-p",
            "rate:=250",
            "--",
            "--mode",
            "cpr",
        ]),
        "cpr_controller",
        "/",
        decls.clone(),
        UndeclaredPolicy::IgnoreFromWildcardBlocks,
    )
    .unwrap();
    assert_eq!(
        configured.identity.fully_qualified_name(),
        "/cpr/cpr_controller"
    );
    assert_eq!(configured.store.get_f64("geometry.base_radius"), Some(0.15));
    assert_eq!(configured.store.get_i64("rate"), Some(250));
    assert_eq!(
        configured.args.user_args,
        argv(&["cpr_controller", "--mode", "cpr"])
    );
    assert_eq!(configured.args.params_files, vec![PathBuf::from(path)]);

    // Strict policy: prototype.yaml has parameters this node does not declare.
    let e = configure_node(
        &argv(&["x", "--ros-args", "--params-file", path]),
        "cpr_controller",
        "/cpr",
        decls.clone(),
        UndeclaredPolicy::Reject,
    )
    .unwrap_err();
    assert!(matches!(e, SetupError::Param(_)));
    assert!(e.to_string().contains("unknown parameter"), "{e}");

    let e = configure_node(
        &argv(&["x", "--ros-args", "--params-file", "/nonexistent.yaml"]),
        "cpr_controller",
        "/cpr",
        decls.clone(),
        UndeclaredPolicy::Reject,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent.yaml: cannot read file"),
        "{e}"
    );

    let e = configure_node(
        &argv(&["x", "--ros-args", "--wat"]),
        "n",
        "/",
        decls,
        UndeclaredPolicy::Reject,
    )
    .unwrap_err();
    assert!(matches!(e, SetupError::Args(_)));
    assert!(e.to_string().contains("'--wat'"), "{e}");
}

#[test]
fn read_only_parameters_take_overrides_but_not_run_time_sets() {
    let f = file(
        "/**:\n  ros__parameters:\n    geometry: {base_radius: 0.2}\n",
        "f.yaml",
    );
    let args = parse_ros_args(&[]).unwrap();
    let node = args.node_identity("n", "/").unwrap();
    let mut s = store();
    resolve_parameters(&mut s, &node, &[f], &args, UndeclaredPolicy::Reject).unwrap();
    assert_eq!(s.get_f64("geometry.base_radius"), Some(0.2));
    let e = s
        .set("geometry.base_radius", ParamValue::Double(0.3))
        .unwrap_err();
    assert!(e.reason.contains("cannot be changed while running"));
}
