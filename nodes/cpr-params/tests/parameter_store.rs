//! Declared, typed, validated parameters and the service-shaped operations.

use std::collections::BTreeMap;

use cpr_params::{
    ParamValue, ParameterDeclaration, ParameterStore, ParameterType, SetParametersResult,
};

fn store() -> ParameterStore {
    let mut s = ParameterStore::new();
    s.declare_all([
        ParameterDeclaration::new("rate", 100_i64)
            .description("control rate [Hz]")
            .integer_range(10, 1000, 10),
        ParameterDeclaration::new("geometry.base_radius", 0.15)
            .description("a [m]")
            .read_only()
            .float_range(0.01, 1.0, 0.0),
        ParameterDeclaration::new("depth", 0.05).float_range(0.0, 0.06, 0.01),
        ParameterDeclaration::new("port", "/dev/ttyUSB0"),
        ParameterDeclaration::new("enabled", false),
        ParameterDeclaration::new("gains", vec![1.0, 2.0]).float_range(0.0, 10.0, 0.0),
        ParameterDeclaration::new("ids", vec![1_i64, 2]),
    ])
    .unwrap();
    s
}

#[test]
fn defaults_and_getters() {
    let s = store();
    assert_eq!(s.get_i64("rate"), Some(100));
    assert_eq!(s.get_f64("geometry.base_radius"), Some(0.15));
    assert_eq!(s.get_str("port"), Some("/dev/ttyUSB0"));
    assert_eq!(s.get_bool("enabled"), Some(false));
    assert_eq!(s.get("missing"), None);
    assert!(s.is_declared("gains"));
    assert_eq!(s.names().count(), 7);
}

#[test]
fn set_accepts_valid_values() {
    let mut s = store();
    s.set("rate", ParamValue::Integer(200)).unwrap();
    assert_eq!(s.get_i64("rate"), Some(200));
    s.set("depth", ParamValue::Double(0.03)).unwrap();
    s.set("depth", ParamValue::Double(0.06)).unwrap();
    s.set("enabled", ParamValue::Bool(true)).unwrap();
    s.set("gains", ParamValue::DoubleArray(vec![0.5])).unwrap();
    assert_eq!(s.get("gains"), Some(&ParamValue::DoubleArray(vec![0.5])));
}

#[test]
fn an_integer_for_a_double_is_refused_as_rclcpp_refuses_it() {
    let mut s = store();
    s.set("depth", ParamValue::Double(0.04)).unwrap();
    // rclcpp: InvalidParameterTypeException "parameter 'depth' has invalid type: expected
    // [double] got [integer]"; the value is left as it was.
    let e = s.set("depth", ParamValue::Integer(0)).unwrap_err();
    assert!(
        e.reason
            .starts_with("parameter 'depth' has invalid type: expected [double] got [integer] 0"),
        "{e}"
    );
    assert_eq!(s.get("depth"), Some(&ParamValue::Double(0.04)));
    let e = s
        .set("gains", ParamValue::IntegerArray(vec![1, 3]))
        .unwrap_err();
    assert!(
        e.reason
            .contains("expected [double_array] got [integer_array]"),
        "{e}"
    );
    assert_eq!(
        s.get("gains"),
        Some(&ParamValue::DoubleArray(vec![1.0, 2.0]))
    );
}

#[test]
fn wrong_type_is_rejected_with_reason() {
    let mut s = store();
    let e = s.set("rate", ParamValue::Double(100.0)).unwrap_err();
    assert_eq!(
        e.reason,
        "parameter 'rate' has invalid type: expected [integer] got [double] 100.0 (write it without a decimal point)"
    );
    let e = s.set("port", ParamValue::Bool(true)).unwrap_err();
    assert!(e.reason.contains("booleans"), "{e}");
    let e = s
        .set("enabled", ParamValue::String("yes".into()))
        .unwrap_err();
    assert!(e.reason.contains("expected [bool] got [string]"), "{e}");
    assert_eq!(
        s.get_i64("rate"),
        Some(100),
        "rejected set must not change the value"
    );
}

#[test]
fn read_only_is_rejected_at_run_time() {
    let mut s = store();
    let e = s
        .set("geometry.base_radius", ParamValue::Double(0.2))
        .unwrap_err();
    assert_eq!(
        e.reason,
        "parameter 'geometry.base_radius' is read-only: it cannot be changed while running"
    );
    assert!(e.to_string().contains("cannot be changed while running"));
    assert_eq!(s.get_f64("geometry.base_radius"), Some(0.15));
}

#[test]
fn range_violations_are_rejected_with_reason() {
    let mut s = store();
    let e = s.set("rate", ParamValue::Integer(5)).unwrap_err();
    assert_eq!(
        e.reason,
        "parameter 'rate': value 5 is out of range [10, 1000]"
    );
    let e = s.set("rate", ParamValue::Integer(105)).unwrap_err();
    assert!(e.reason.contains("multiple of the step 10"), "{e}");
    let e = s.set("depth", ParamValue::Double(0.07)).unwrap_err();
    assert!(e.reason.contains("out of range [0.0, 0.06]"), "{e}");
    let e = s.set("depth", ParamValue::Double(0.025)).unwrap_err();
    assert!(e.reason.contains("step"), "{e}");
    let e = s
        .set("gains", ParamValue::DoubleArray(vec![1.0, 11.0]))
        .unwrap_err();
    assert!(e.reason.contains("out of range"), "{e}");
    let e = s.set("depth", ParamValue::Double(f64::NAN)).unwrap_err();
    assert!(e.reason.contains("NaN"), "{e}");
}

#[test]
fn undeclared_set_is_rejected() {
    let mut s = store();
    let e = s.set("nope", ParamValue::Integer(1)).unwrap_err();
    assert_eq!(e.reason, "parameter 'nope' is not declared");
}

#[test]
fn bad_declarations_are_errors() {
    let mut s = store();
    let e = s
        .declare(ParameterDeclaration::new("rate", 1_i64))
        .unwrap_err();
    assert!(e.to_string().contains("already declared"), "{e}");
    let e = s
        .declare(ParameterDeclaration::new("x", 5.0).float_range(0.0, 1.0, 0.0))
        .unwrap_err();
    assert!(e.reason.contains("invalid default"), "{e}");
    let e = s
        .declare(ParameterDeclaration::new("y", 5.0).integer_range(0, 10, 1))
        .unwrap_err();
    assert!(e.reason.contains("does not apply to a double"), "{e}");
    let e = s
        .declare(ParameterDeclaration::new("z", 0.5).float_range(1.0, 0.0, 0.0))
        .unwrap_err();
    assert!(e.reason.contains("invalid range"), "{e}");
    assert!(s.declare(ParameterDeclaration::new("", 1_i64)).is_err());
    assert!(s
        .declare(ParameterDeclaration::new("w", f64::INFINITY))
        .is_err());
}

#[test]
fn apply_overrides_checks_names_types_and_ranges() {
    let mut s = store();
    let mut ok = BTreeMap::new();
    ok.insert("geometry.base_radius".to_owned(), ParamValue::Double(0.2));
    ok.insert("rate".to_owned(), ParamValue::Integer(50));
    s.apply_overrides(&ok, "f.yaml").unwrap();
    // Read-only parameters can be overridden at start-up.
    assert_eq!(s.get_f64("geometry.base_radius"), Some(0.2));
    assert_eq!(s.get_i64("rate"), Some(50));

    let mut unknown = BTreeMap::new();
    unknown.insert("rate".to_owned(), ParamValue::Integer(60));
    unknown.insert("geometry.base_raduis".to_owned(), ParamValue::Double(0.3));
    let e = s.apply_overrides(&unknown, "f.yaml").unwrap_err();
    assert_eq!(e.key, "geometry.base_raduis");
    assert_eq!(
        e.to_string(),
        "f.yaml: key 'geometry.base_raduis': unknown parameter 'geometry.base_raduis' in f.yaml"
    );
    assert_eq!(s.get_i64("rate"), Some(50), "overrides are all-or-nothing");

    let mut typo_leaf = BTreeMap::new();
    typo_leaf.insert("base_radius".to_owned(), ParamValue::Double(0.3));
    let e = s.apply_overrides(&typo_leaf, "f.yaml").unwrap_err();
    assert!(
        e.reason.contains("did you mean 'geometry.base_radius'"),
        "{e}"
    );

    let mut wrong = BTreeMap::new();
    wrong.insert("port".to_owned(), ParamValue::Integer(3));
    let e = s.apply_overrides(&wrong, "f.yaml").unwrap_err();
    assert!(
        e.reason.contains("expected [string] got [integer] 3"),
        "{e}"
    );

    let mut out_of_range = BTreeMap::new();
    out_of_range.insert("rate".to_owned(), ParamValue::Integer(5000));
    let e = s.apply_overrides(&out_of_range, "f.yaml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "f.yaml: key 'rate': parameter 'rate': value 5000 is out of range [10, 1000]"
    );
}

#[test]
fn service_shapes() {
    let mut s = store();
    let d = &s.describe(&["geometry.base_radius", "nope"]);
    assert_eq!(d[0].type_, ParameterType::Double);
    assert!(d[0].read_only);
    assert_eq!(d[0].description, "a [m]");
    assert_eq!(d[0].floating_point_range.map(|r| r.to), Some(1.0));
    assert!(d[0].integer_range.is_none());
    assert_eq!(d[1].type_, ParameterType::NotSet);
    assert_eq!(
        s.types(&["rate", "nope"]),
        vec![ParameterType::Integer, ParameterType::NotSet]
    );

    let results = s.set_parameters(&[
        ("rate".to_owned(), ParamValue::Integer(20)),
        ("rate".to_owned(), ParamValue::Integer(21)),
    ]);
    assert!(results[0].successful);
    assert!(!results[1].successful);
    assert!(results[1].reason.contains("step"));
    assert_eq!(s.get_i64("rate"), Some(20));

    let atomic = s.set_parameters_atomically(&[
        ("rate".to_owned(), ParamValue::Integer(30)),
        ("geometry.base_radius".to_owned(), ParamValue::Double(0.3)),
    ]);
    assert_eq!(
        atomic,
        SetParametersResult {
            successful: false,
            reason:
                "parameter 'geometry.base_radius' is read-only: it cannot be changed while running"
                    .to_owned()
        }
    );
    assert_eq!(
        s.get_i64("rate"),
        Some(20),
        "atomic set applies nothing on failure"
    );
    assert!(
        s.set_parameters_atomically(&[("rate".to_owned(), ParamValue::Integer(30))])
            .successful
    );
    assert_eq!(s.get_i64("rate"), Some(30));
}

#[test]
fn list_like_rclcpp() {
    let mut s = ParameterStore::new();
    s.declare_all([
        ParameterDeclaration::new("a", 1_i64),
        ParameterDeclaration::new("g.x", 1_i64),
        ParameterDeclaration::new("g.y", 1_i64),
        ParameterDeclaration::new("g.h.z", 1_i64),
    ])
    .unwrap();
    let all = s.list(&[], 0);
    assert_eq!(all.names, vec!["a", "g.h.z", "g.x", "g.y"]);
    assert_eq!(all.prefixes, vec!["g.h", "g"]);
    assert_eq!(s.list(&[], 1).names, vec!["a"]);
    assert_eq!(s.list(&["g"], 1).names, vec!["g.x", "g.y"]);
    assert_eq!(s.list(&["g"], 0).names, vec!["g.h.z", "g.x", "g.y"]);
    assert_eq!(s.list(&["g.x"], 0).names, vec!["g.x"]);
}
