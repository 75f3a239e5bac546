//! The cases of parameter files and `-p` that rcl / rclcpp resolve, each end to end (file
//! text and command line → the node's declared parameters), as listed in this crate's
//! README: what a node ends up with, or the one line it is refused with.

use cpr_params::{
    parse_ros_args, resolve_parameters, NodeIdentity, ParamValue, ParameterDeclaration,
    ParameterFile, ParameterStore, UndeclaredPolicy,
};

const FILE: &str = "params.yaml";

fn node() -> NodeIdentity {
    NodeIdentity::new("cpr_controller", "/cpr").unwrap()
}

fn store() -> ParameterStore {
    let mut s = ParameterStore::new();
    s.declare_all([
        ParameterDeclaration::new("kp", 625.0),
        ParameterDeclaration::new("rate", 1000_i64),
        ParameterDeclaration::new("gains", vec![1.0, 2.0]),
        ParameterDeclaration::new("ids", vec![1_i64, 2]),
        ParameterDeclaration::new("names", vec!["a".to_string()]),
        ParameterDeclaration::new("flags", vec![false]),
        ParameterDeclaration::new("mode", "idle"),
    ])
    .unwrap();
    s
}

/// Resolves `yaml` (one file) and `-p` items for /cpr/cpr_controller.
fn resolve(yaml: &str, params: &[&str]) -> Result<ParameterStore, String> {
    let file = ParameterFile::parse(yaml, FILE).map_err(|e| e.to_string())?;
    let mut argv = vec!["node".to_string(), "--ros-args".to_string()];
    for p in params {
        argv.push("-p".into());
        argv.push((*p).into());
    }
    let args = parse_ros_args(&argv).map_err(|e| e.to_string())?;
    let mut s = store();
    resolve_parameters(&mut s, &node(), &[file], &args, UndeclaredPolicy::Reject)
        .map_err(|e| e.to_string())?;
    Ok(s)
}

fn kp(yaml: &str) -> Option<f64> {
    resolve(yaml, &[]).ok()?.get_f64("kp")
}

#[test]
fn an_integer_for_a_double_in_a_file_is_refused_naming_file_line_parameter_and_types() {
    let e = resolve("/**:\n  ros__parameters:\n    kp: 5\n", &[]).unwrap_err();
    assert_eq!(
        e,
        "params.yaml:3: key 'kp': parameter 'kp' has invalid type: expected [double] got \
         [integer] 5 (write it with a decimal point, e.g. 10.0)"
    );
    assert!(!e.contains('\n'));
    // As a double it is taken.
    assert_eq!(kp("/**:\n  ros__parameters:\n    kp: 5.0\n"), Some(5.0));
}

#[test]
fn an_integer_for_a_double_on_the_command_line_is_refused_naming_p() {
    let e = resolve("", &["kp:=5"]).unwrap_err();
    assert!(
        e.starts_with("command line (-p): key 'kp': parameter 'kp' has invalid type: expected [double] got [integer] 5"),
        "{e}"
    );
    assert_eq!(
        resolve("", &["kp:=5.0"]).unwrap().get("kp"),
        Some(&ParamValue::Double(5.0))
    );
    assert_eq!(
        resolve("", &["kp:=5e2"]).unwrap().get("kp"),
        Some(&ParamValue::Double(500.0))
    );
}

#[test]
fn a_double_for_an_integer_and_integer_arrays_for_double_arrays_are_refused() {
    let e = resolve("/**:\n  ros__parameters:\n    rate: 1000.0\n", &[]).unwrap_err();
    assert!(
        e.contains("expected [integer] got [double]") && e.contains("params.yaml:3"),
        "{e}"
    );
    let e = resolve("/**:\n  ros__parameters:\n    gains: [1, 2]\n", &[]).unwrap_err();
    assert!(
        e.contains("expected [double_array] got [integer_array]"),
        "{e}"
    );
    let e = resolve("", &["gains:=[1, 2]"]).unwrap_err();
    assert!(
        e.contains("command line (-p)") && e.contains("got [integer_array]"),
        "{e}"
    );
}

#[test]
fn arrays_of_each_scalar_type_resolve_and_mixed_arrays_are_refused() {
    let s = resolve(
        "/**:\n  ros__parameters:\n    gains: [0.5, 1.5]\n    ids: [3, 4]\n    names: [x, 'y']\n    flags: [true, false]\n",
        &[],
    )
    .unwrap();
    assert_eq!(
        s.get("gains"),
        Some(&ParamValue::DoubleArray(vec![0.5, 1.5]))
    );
    assert_eq!(s.get("ids"), Some(&ParamValue::IntegerArray(vec![3, 4])));
    assert_eq!(
        s.get("names"),
        Some(&ParamValue::StringArray(vec!["x".into(), "y".into()]))
    );
    assert_eq!(
        s.get("flags"),
        Some(&ParamValue::BoolArray(vec![true, false]))
    );
    // rcl: the type of an array is that of its first element, and the rest must match.
    let e = resolve("/**:\n  ros__parameters:\n    gains: [1, 2.5]\n", &[]).unwrap_err();
    assert!(e.contains("params.yaml:3") && e.contains("gains"), "{e}");
    // Empty arrays have no type (rcl refuses them too).
    assert!(resolve("/**:\n  ros__parameters:\n    gains: []\n", &[]).is_err());
}

#[test]
fn every_node_key_form_that_names_the_node_applies_and_others_do_not() {
    let with_key = |key: &str| kp(&format!("{key}:\n  ros__parameters:\n    kp: 7.0\n"));
    // Wildcards: `/**` every node; `/*` one token (a node in the root namespace only);
    // `/**/name` the name in any namespace; `/ns/*` any node directly in /ns.
    assert_eq!(with_key("/**"), Some(7.0));
    assert_eq!(
        with_key("/*"),
        Some(625.0),
        "/* is a root-namespace node only"
    );
    assert_eq!(with_key("/*/*"), Some(7.0));
    assert_eq!(with_key("/**/cpr_controller"), Some(7.0));
    assert_eq!(with_key("/cpr/*"), Some(7.0));
    assert_eq!(with_key("/other/*"), Some(625.0));
    // Exact blocks: the fully qualified name, with or without the leading '/'.
    assert_eq!(with_key("/cpr/cpr_controller"), Some(7.0));
    assert_eq!(with_key("cpr/cpr_controller"), Some(7.0));
    assert_eq!(with_key("/cpr/cpr_ik"), Some(625.0));
    // The bare name means /cpr_controller (root namespace), not this node.
    assert_eq!(with_key("cpr_controller"), Some(625.0));
    // Namespaced blocks: nested maps of namespaces down to the node.
    assert_eq!(
        kp("cpr:\n  cpr_controller:\n    ros__parameters:\n      kp: 8.0\n"),
        Some(8.0)
    );
    assert_eq!(
        kp("/cpr:\n  cpr_controller:\n    ros__parameters:\n      kp: 8.0\n"),
        Some(8.0)
    );
}

#[test]
fn malformed_node_keys_and_blocks_are_refused_with_one_line() {
    for (yaml, needle) in [
        (
            "/cpr//x:\n  ros__parameters:\n    kp: 1.0\n",
            "empty name token",
        ),
        ("/cpr/9x:\n  ros__parameters:\n    kp: 1.0\n", "9x"),
        ("/**:\n  kp: 1.0\n", "ros__parameters"),
        ("/**:\n  ros__parameters:\n    kp: ~\n", "kp"),
        ("/**:\n  ros__parameters:\n    kp: .inf\n", "kp"),
    ] {
        let e = resolve(yaml, &[]).unwrap_err();
        assert!(
            e.contains(FILE) && e.contains(needle) && !e.contains('\n'),
            "{yaml:?}: {e}"
        );
    }
}

#[test]
fn undeclared_parameters_and_strings_for_numbers_are_refused() {
    let e = resolve("/**:\n  ros__parameters:\n    kd: 50.0\n", &[]).unwrap_err();
    assert!(e.contains("unknown parameter 'kd'"), "{e}");
    let e = resolve("", &["kp:=fast"]).unwrap_err();
    assert!(e.contains("expected [double] got [string]"), "{e}");
    // A quoted number is text (rcl: a string), refused for a double.
    let e = resolve("/**:\n  ros__parameters:\n    kp: '5.0'\n", &[]).unwrap_err();
    assert!(e.contains("got [string]"), "{e}");
}

#[test]
fn precedence_exact_over_wildcard_then_command_line_over_file() {
    let yaml = "/cpr/cpr_controller:\n  ros__parameters:\n    kp: 9.0\n/**:\n  ros__parameters:\n    kp: 7.0\n";
    assert_eq!(kp(yaml), Some(9.0));
    assert_eq!(
        resolve(yaml, &["kp:=11.0"]).unwrap().get_f64("kp"),
        Some(11.0)
    );
    assert_eq!(
        resolve(yaml, &["cpr_controller:kp:=12.0"])
            .unwrap()
            .get_f64("kp"),
        Some(12.0)
    );
}
