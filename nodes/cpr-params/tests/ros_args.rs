//! `--ros-args` parsing with rcl's syntax.

use std::path::PathBuf;

use cpr_params::{parse_ros_args, ArgsError, LogLevel, NodeParam, ParamValue, Remap, RosArgs};

fn argv(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

fn ok(args: &[&str]) -> RosArgs {
    match parse_ros_args(&argv(args)) {
        Ok(a) => a,
        Err(e) => panic!("unexpected error: {e}"),
    }
}

fn err(args: &[&str]) -> ArgsError {
    match parse_ros_args(&argv(args)) {
        Ok(a) => panic!("expected an error, got {a:?}"),
        Err(e) => e,
    }
}

#[test]
fn no_ros_args_means_all_user_args() {
    let a = ok(&["prog", "--mode", "cpr", "-p", "x"]);
    assert_eq!(a.user_args, argv(&["prog", "--mode", "cpr", "-p", "x"]));
    assert_eq!(
        a,
        RosArgs {
            user_args: a.user_args.clone(),
            ..RosArgs::default()
        }
    );
}

#[test]
fn full_example() {
    let a = ok(&[
        "cpr_controller",
        "--ros-args",
        "-r",
        "__node:=ctl",
        "--remap",
        "__ns:=/robot",
        "-r",
        "joint_states:=/robot/js",
        "-r",
        "ctl:cmd:=cmd2",
        "-p",
        "rate:=102",
        "--param",
        "gain:=102.0",
        "-p",
        "on:=true",
        "-p",
        "names:=[a,b]",
        "-p",
        "label:='42'",
        "-p",
        "ctl:local:=1",
        "--params-file",
        "a.yaml",
        "--params-file",
        "b.yaml",
        "--log-level",
        "debug",
        "--log-level",
        "rcl:=warn",
        "--disable-rosout-logs",
    ]);
    assert_eq!(a.user_args, argv(&["cpr_controller"]));
    assert_eq!(a.node_name.as_deref(), Some("ctl"));
    assert_eq!(a.namespace.as_deref(), Some("/robot"));
    assert_eq!(
        a.remaps,
        vec![
            Remap {
                node: None,
                from: "joint_states".into(),
                to: "/robot/js".into()
            },
            Remap {
                node: Some("ctl".into()),
                from: "cmd".into(),
                to: "cmd2".into()
            },
        ]
    );
    assert_eq!(a.identity_remaps.len(), 2);
    assert_eq!(
        a.params,
        vec![
            ("rate".to_owned(), ParamValue::Integer(102)),
            ("gain".to_owned(), ParamValue::Double(102.0)),
            ("on".to_owned(), ParamValue::Bool(true)),
            (
                "names".to_owned(),
                ParamValue::StringArray(vec!["a".into(), "b".into()])
            ),
            ("label".to_owned(), ParamValue::String("42".into())),
        ]
    );
    assert_eq!(
        a.node_params,
        vec![NodeParam {
            node: "ctl".into(),
            name: "local".into(),
            value: ParamValue::Integer(1)
        }]
    );
    assert_eq!(
        a.params_files,
        vec![PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
    );
    assert_eq!(a.log_level, Some(LogLevel::Debug));
    assert_eq!(a.logger_levels, vec![("rcl".to_owned(), LogLevel::Warn)]);
    assert_eq!(a.rosout_logs, Some(false));
}

#[test]
fn double_dash_ends_a_section_and_sections_repeat() {
    let a = ok(&[
        "prog",
        "--ros-args",
        "-p",
        "a:=1",
        "--",
        "-p",
        "--mode",
        "--ros-args",
        "-p",
        "b:=2",
    ]);
    assert_eq!(a.user_args, argv(&["prog", "-p", "--mode"]));
    assert_eq!(a.params.len(), 2);
    assert_eq!(a.params[1], ("b".to_owned(), ParamValue::Integer(2)));
    // A trailing `--` outside a section is a user argument.
    let a = ok(&["prog", "--"]);
    assert_eq!(a.user_args, argv(&["prog", "--"]));
    // `--ros-args --` is an empty section.
    let a = ok(&["prog", "--ros-args", "--", "x"]);
    assert_eq!(a.user_args, argv(&["prog", "x"]));
}

#[test]
fn first_node_and_namespace_rules_fill_the_shortcuts() {
    let a = ok(&[
        "p",
        "--ros-args",
        "-r",
        "__node:=a",
        "-r",
        "__name:=b",
        "-r",
        "__ns:=/x",
    ]);
    assert_eq!(a.node_name.as_deref(), Some("a"));
    assert_eq!(a.identity_remaps[1].from, "__node");
    assert_eq!(a.namespace.as_deref(), Some("/x"));
}

#[test]
fn unknown_flags_are_errors_naming_the_flag() {
    let e = err(&["p", "--ros-args", "--bogus"]);
    assert_eq!(e.argument, "--bogus");
    assert!(
        e.to_string()
            .starts_with("invalid ROS argument '--bogus': unknown flag"),
        "{e}"
    );
    let e = err(&["p", "--ros-args", "-x", "1"]);
    assert_eq!(e.argument, "-x");
    let e = err(&["p", "--ros-args", "-p", "a:=1", "stray"]);
    assert_eq!(e.argument, "stray");
    assert!(e.reason.contains("'--'"), "{e}");
}

#[test]
fn flags_missing_values_are_errors() {
    for flag in [
        "-r",
        "--remap",
        "-p",
        "--param",
        "--params-file",
        "--log-level",
    ] {
        let e = err(&["p", "--ros-args", flag]);
        assert_eq!(e.argument, flag);
        assert!(e.reason.starts_with("missing"), "{flag}: {e}");
        let e = err(&["p", "--ros-args", flag, "--"]);
        assert!(e.reason.starts_with("missing"), "{flag}: {e}");
    }
}

#[test]
fn bad_rules_are_errors() {
    let cases: [(&[&str], &str); 14] = [
        (&["-r", "a=b"], "from:=to"),
        (&["-r", ":=b"], "nothing before"),
        (&["-r", "a:="], "empty name"),
        (&["-r", "__ns:=relative"], "start with '/'"),
        (&["-r", "__node:=9x"], "digit"),
        (&["-r", "__node:=a/b"], "'/'"),
        (&["-r", "a//b:=c"], "'//'"),
        (&["-r", "rostopic://a:=b"], "not supported"),
        (&["-p", "a"], "name:=value"),
        (&["-p", "a:="], "no value"),
        (&["-p", "a..b:=1"], "empty part"),
        (&["-p", "a:=[1, 2.0]"], "mixed types"),
        (&["-p", "a:={x: 1}"], "map"),
        (&["--log-level", "loud"], "unknown log level"),
    ];
    for (rest, reason) in cases {
        let mut args = vec!["p", "--ros-args"];
        args.extend_from_slice(rest);
        let e = err(&args);
        assert_eq!(e.argument, rest[0]);
        assert!(e.reason.contains(reason), "{rest:?}: {e}");
        assert!(!e.to_string().contains('\n'));
    }
}

#[test]
fn unsupported_features_say_so() {
    let e = err(&["p", "--ros-args", "--enclave", "/e"]);
    assert!(e.reason.contains("not supported"), "{e}");
    let e = err(&["p", "--ros-args", "-e", "/e"]);
    assert!(e.reason.contains("not supported"), "{e}");
    let e = err(&["p", "--ros-args", "--log-config-file", "f"]);
    assert!(e.reason.contains("not supported"), "{e}");
}

#[test]
fn param_values_are_yaml() {
    let cases = [
        ("x:=-5", ParamValue::Integer(-5)),
        ("x:=1e-3", ParamValue::Double(1e-3)),
        ("x:=off", ParamValue::Bool(false)),
        ("x:=hello", ParamValue::String("hello".into())),
        ("x:=\"true\"", ParamValue::String("true".into())),
        ("x:=[1, 2]", ParamValue::IntegerArray(vec![1, 2])),
        ("x:=[0.5, 1.5]", ParamValue::DoubleArray(vec![0.5, 1.5])),
        ("x:=[true]", ParamValue::BoolArray(vec![true])),
        ("x:=a:b", ParamValue::String("a:b".into())),
    ];
    for (rule, value) in cases {
        let a = ok(&["p", "--ros-args", "-p", rule]);
        assert_eq!(a.params, vec![("x".to_owned(), value)], "{rule}");
    }
    // `group.name` is allowed, node prefix is split off at the first ':'.
    let a = ok(&["p", "--ros-args", "-p", "geometry.base_radius:=0.2"]);
    assert_eq!(a.params[0].0, "geometry.base_radius");
}

#[test]
fn log_levels_are_case_insensitive_and_last_wins() {
    let a = ok(&[
        "p",
        "--ros-args",
        "--log-level",
        "INFO",
        "--log-level",
        "Error",
    ]);
    assert_eq!(a.log_level, Some(LogLevel::Error));
    assert_eq!(LogLevel::parse("fatal"), Some(LogLevel::Fatal));
    assert_eq!(LogLevel::Warn.to_string(), "warn");
}
