//! Parameter YAML as rcl reads it: node keys, wildcards, flattening, typing,
//! precedence and one-line errors.

use cpr_params::{ParamError, ParamValue, ParameterFile};

const CONTROLLER: &str = "/cpr/cpr_controller";

fn parse(text: &str) -> ParameterFile {
    match ParameterFile::parse(text, "test.yaml") {
        Ok(f) => f,
        Err(e) => panic!("unexpected error: {e}"),
    }
}

fn parse_err(text: &str) -> ParamError {
    match ParameterFile::parse(text, "bad.yaml") {
        Ok(f) => panic!("expected an error, got {f:?}"),
        Err(e) => e,
    }
}

fn get(file: &ParameterFile, node: &str, name: &str) -> Option<ParamValue> {
    file.parameters_for(node).get(name).cloned()
}

#[test]
fn prototype_file_gives_base_radius_to_the_controller() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/prototype.yaml");
    let file = ParameterFile::load(std::path::Path::new(path)).expect("prototype.yaml loads");
    let params = file.parameters_for(CONTROLLER);
    assert_eq!(
        params.get("geometry.base_radius"),
        Some(&ParamValue::Double(0.15))
    );
    assert_eq!(
        params.get("geometry.rail_angle"),
        Some(&ParamValue::Double(std::f64::consts::FRAC_PI_4))
    );
    assert_eq!(
        params.get("dynamics.gravity"),
        Some(&ParamValue::Double(9.80665))
    );
    assert_eq!(params.len(), 14, "{params:?}");
    assert_eq!(file.source(), path);
    // `/**` applies to every node.
    assert_eq!(
        get(&file, "/other_node", "geometry.leg_length"),
        Some(ParamValue::Double(0.18))
    );
}

#[test]
fn node_key_forms() {
    let file = parse(
        "plain:\n  ros__parameters:\n    k: 1\n\
         cpr/relative:\n  ros__parameters:\n    k: 2\n\
         /cpr/absolute:\n  ros__parameters:\n    k: 3\n\
         cpr:\n  nested:\n    ros__parameters:\n      k: 4\n",
    );
    assert_eq!(get(&file, "/plain", "k"), Some(ParamValue::Integer(1)));
    // rclcpp makes `plain` absolute: it is not `/cpr/plain`.
    assert_eq!(get(&file, "/cpr/plain", "k"), None);
    assert_eq!(
        get(&file, "/cpr/relative", "k"),
        Some(ParamValue::Integer(2))
    );
    assert_eq!(
        get(&file, "/cpr/absolute", "k"),
        Some(ParamValue::Integer(3))
    );
    assert_eq!(get(&file, "/cpr/nested", "k"), Some(ParamValue::Integer(4)));
    // A node name given without the leading slash is taken as absolute.
    assert_eq!(get(&file, "cpr/nested", "k"), Some(ParamValue::Integer(4)));
    assert!(file.parameters_for("/unknown").is_empty());
}

#[test]
fn wildcard_patterns() {
    let file = parse(
        "/**/cpr_controller:\n  ros__parameters:\n    any_ns: true\n\
         /cpr/*:\n  ros__parameters:\n    in_cpr: true\n",
    );
    assert_eq!(
        get(&file, CONTROLLER, "any_ns"),
        Some(ParamValue::Bool(true))
    );
    assert_eq!(
        get(&file, "/a/b/cpr_controller", "any_ns"),
        Some(ParamValue::Bool(true))
    );
    assert_eq!(get(&file, "/cpr/bridge", "any_ns"), None);
    assert_eq!(
        get(&file, "/cpr/bridge", "in_cpr"),
        Some(ParamValue::Bool(true))
    );
    assert_eq!(get(&file, "/cpr/sub/bridge", "in_cpr"), None);
    assert_eq!(get(&file, "/bridge", "in_cpr"), None);
}

#[test]
fn exact_node_beats_wildcard_regardless_of_order() {
    let exact_first = parse(
        "/cpr/cpr_controller:\n  ros__parameters:\n    rate: 1\n\
         /**/cpr_controller:\n  ros__parameters:\n    rate: 2\n\
         /**:\n  ros__parameters:\n    rate: 3\n    shared: 7\n",
    );
    let params = exact_first.parameters_for(CONTROLLER);
    assert_eq!(params.get("rate"), Some(&ParamValue::Integer(1)));
    assert_eq!(params.get("shared"), Some(&ParamValue::Integer(7)));
    // Other nodes only see the catch-all.
    assert_eq!(
        get(&exact_first, "/cpr/bridge", "rate"),
        Some(ParamValue::Integer(3))
    );
    // `/**/name` is more specific than `/**`.
    assert_eq!(
        get(&exact_first, "/x/cpr_controller", "rate"),
        Some(ParamValue::Integer(2))
    );
}

#[test]
fn later_block_of_equal_specificity_wins() {
    let file = parse(
        "/**:\n  ros__parameters:\n    rate: 1\n    other: 1\n\
         /**:\n  ros__parameters:\n    rate: 2\n\
         ---\n\
         /**:\n  ros__parameters:\n    other: 3\n",
    );
    let params = file.parameters_for(CONTROLLER);
    assert_eq!(params.get("rate"), Some(&ParamValue::Integer(2)));
    assert_eq!(params.get("other"), Some(&ParamValue::Integer(3)));
}

#[test]
fn repeated_name_in_one_block_later_wins() {
    let file = parse("/**:\n  ros__parameters:\n    a: 1\n    a: 2\n");
    assert_eq!(get(&file, CONTROLLER, "a"), Some(ParamValue::Integer(2)));
}

#[test]
fn nested_maps_flatten_to_dotted_names() {
    let file = parse(
        "/**:\n  ros__parameters:\n    geometry:\n      a: 0.15\n      inner:\n        deep: 1\n    \
         dotted.key: 2\n    flow: {x: 1.5, y: [1, 2]}\n    empty_group: {}\n",
    );
    let p = file.parameters_for(CONTROLLER);
    assert_eq!(p.get("geometry.a"), Some(&ParamValue::Double(0.15)));
    assert_eq!(p.get("geometry.inner.deep"), Some(&ParamValue::Integer(1)));
    assert_eq!(p.get("dotted.key"), Some(&ParamValue::Integer(2)));
    assert_eq!(p.get("flow.x"), Some(&ParamValue::Double(1.5)));
    assert_eq!(p.get("flow.y"), Some(&ParamValue::IntegerArray(vec![1, 2])));
    assert_eq!(p.len(), 5);
}

#[test]
fn values_are_typed_like_rcl() {
    let file = parse(
        r#"/**:
  ros__parameters:
    b_true: true
    b_on: on
    b_no: no
    i: 42
    neg: -3
    hex: 0x10
    d1: 1.0
    d2: 1e-3
    d3: -2.5E+2
    s_plain: hello world
    s_quoted_num: "1.5"
    s_quoted_bool: 'true'
    s_tagged: !!str 12
    s_empty: ""
    bools: [true, false]
    ints: [1, 2, 3]
    doubles: [1.0, 2.5]
    strings: [a, "b", 'c d']
    block_list:
      - left
      - right
"#,
    );
    let p = file.parameters_for(CONTROLLER);
    let expect = [
        ("b_true", ParamValue::Bool(true)),
        ("b_on", ParamValue::Bool(true)),
        ("b_no", ParamValue::Bool(false)),
        ("i", ParamValue::Integer(42)),
        ("neg", ParamValue::Integer(-3)),
        ("hex", ParamValue::Integer(16)),
        ("d1", ParamValue::Double(1.0)),
        ("d2", ParamValue::Double(1e-3)),
        ("d3", ParamValue::Double(-250.0)),
        ("s_plain", ParamValue::String("hello world".into())),
        ("s_quoted_num", ParamValue::String("1.5".into())),
        ("s_quoted_bool", ParamValue::String("true".into())),
        ("s_tagged", ParamValue::String("12".into())),
        ("s_empty", ParamValue::String(String::new())),
        ("bools", ParamValue::BoolArray(vec![true, false])),
        ("ints", ParamValue::IntegerArray(vec![1, 2, 3])),
        ("doubles", ParamValue::DoubleArray(vec![1.0, 2.5])),
        (
            "strings",
            ParamValue::StringArray(vec!["a".into(), "b".into(), "c d".into()]),
        ),
        (
            "block_list",
            ParamValue::StringArray(vec!["left".into(), "right".into()]),
        ),
    ];
    for (name, value) in expect {
        assert_eq!(p.get(name), Some(&value), "parameter {name}");
    }
}

#[test]
fn empty_file_and_comment_only_file_have_no_parameters() {
    assert!(parse("").parameters_for(CONTROLLER).is_empty());
    assert!(parse("# nothing\n").parameters_for(CONTROLLER).is_empty());
    assert!(parse("---\n").blocks().is_empty());
}

#[test]
fn malformed_yaml_names_file_and_line() {
    let e = parse_err("/**:\n  ros__parameters:\n    a: [1, 2\n    b: 3\n");
    assert_eq!(e.source, "bad.yaml");
    assert!(e.line.is_some_and(|l| l >= 3), "{e:?}");
    let text = e.to_string();
    assert!(text.starts_with("bad.yaml:"), "{text}");
    assert!(text.contains("malformed YAML"), "{text}");
    assert!(!text.contains('\n'));

    let e = parse_err("/**:\n  ros__parameters:\n    a: 1\n   b: 2\n");
    assert!(e.to_string().contains("malformed YAML"), "{e}");
}

#[test]
fn missing_ros_parameters_is_an_error() {
    let e = parse_err("/cpr/cpr_controller:\n  rate: 100\n");
    assert_eq!(e.line, Some(2));
    assert_eq!(e.key, "/cpr/cpr_controller/rate");
    assert!(e.reason.contains("missing 'ros__parameters'"), "{e}");
    let text = e.to_string();
    assert_eq!(
        text,
        "bad.yaml:2: key '/cpr/cpr_controller/rate': missing 'ros__parameters': \
         expected `/cpr/cpr_controller/rate: ros__parameters: {name: value}`"
    );

    let e = parse_err("/cpr/cpr_controller:\n");
    assert!(e.reason.contains("missing 'ros__parameters'"), "{e}");
    let e = parse_err("/**: {}\n");
    assert!(e.reason.contains("missing 'ros__parameters'"), "{e}");
    let e = parse_err("ros__parameters:\n  a: 1\n");
    assert!(e.reason.contains("under a node name"), "{e}");
    let e = parse_err("/**:\n  ros__parameters:\n");
    assert!(e.reason.contains("must be a map"), "{e}");
    let e = parse_err("/**:\n  ros__parameters:\n    a: 1\n  rate: 2\n");
    assert!(e.reason.contains("next to 'ros__parameters'"), "{e}");
    let e = parse_err("- a\n- b\n");
    assert!(e.reason.contains("top level"), "{e}");
}

#[test]
fn invalid_node_names_are_errors() {
    let e = parse_err("/cpr/9lives:\n  ros__parameters:\n    a: 1\n");
    assert_eq!(e.key, "/cpr/9lives");
    assert!(e.reason.contains("digit"), "{e}");
    let e = parse_err("/cpr//x:\n  ros__parameters:\n    a: 1\n");
    assert!(e.reason.contains("empty name token"), "{e}");
    let e = parse_err("/cpr/ctl*:\n  ros__parameters:\n    a: 1\n");
    assert!(e.reason.contains("wildcard"), "{e}");
}

#[test]
fn unsupported_values_name_key_and_reason() {
    let cases = [
        ("a: [[1, 2], [3]]", "a", "nested list"),
        ("a: [{x: 1}]", "a", "map"),
        ("a: [1, 2.5]", "a", "mixed types in array"),
        ("a: [1, x]", "a", "mixed types in array"),
        // rcl's YAML 1.1 booleans: unquoted `y` is `true`.
        ("axes: [x, y, z]", "axes", "element 1 (true) is bool"),
        ("a: []", "a", "empty arrays"),
        ("a: ~", "a", "null"),
        ("a: null", "a", "null"),
        ("a:", "a", "no value"),
        ("g: {a: .inf}", "g.a", "finite"),
        ("a: .nan", "a", "finite"),
        ("a: [1.0, -.inf]", "a", "finite"),
        ("a: 99999999999999999999", "a", "64 bits"),
        ("a: 1e400", "a", "range"),
    ];
    for (body, key, reason) in cases {
        let text = format!("/**:\n  ros__parameters:\n    {body}\n");
        let e = parse_err(&text);
        assert_eq!(e.key, key, "{body}: {e}");
        assert!(e.reason.contains(reason), "{body}: {e}");
        assert_eq!(e.line, Some(3), "{body}: {e}");
        let line = e.to_string();
        assert!(
            line.starts_with(&format!("bad.yaml:3: key '{key}': ")),
            "{body}: {line}"
        );
        assert!(!line.contains('\n'));
    }
}

#[test]
fn mixed_array_message_is_specific() {
    let e = parse_err("/**:\n  ros__parameters:\n    gains: [1, 2, 0.5]\n");
    assert_eq!(
        e.to_string(),
        "bad.yaml:3: key 'gains': mixed types in array: element 0 is integer but element 2 (0.5) \
         is double; arrays must hold one type"
    );
}

#[test]
fn aliases_are_rejected_like_rcl() {
    let e = parse_err("/**:\n  ros__parameters:\n    a: &x 1\n    b: *x\n");
    assert_eq!(e.key, "b");
    assert!(e.reason.contains("aliases"), "{e}");
}

#[test]
fn load_reports_missing_file() {
    let e = ParameterFile::load(std::path::Path::new("/nonexistent/params.yaml")).unwrap_err();
    assert_eq!(e.source, "/nonexistent/params.yaml");
    assert!(
        e.to_string()
            .starts_with("/nonexistent/params.yaml: cannot read file"),
        "{e}"
    );
}

#[test]
fn resolved_parameters_carry_lines_and_origin() {
    let file = parse(
        "/**:\n  ros__parameters:\n    a: 1\n/cpr/cpr_controller:\n  ros__parameters:\n    b: 2\n",
    );
    let resolved = file.resolved_for(CONTROLLER);
    assert_eq!(resolved.len(), 2);
    assert_eq!((resolved[0].name.as_str(), resolved[0].line), ("a", 3));
    assert!(resolved[0].from_wildcard);
    assert_eq!(resolved[1].node_key, "/cpr/cpr_controller");
    assert!(!resolved[1].from_wildcard);
}
