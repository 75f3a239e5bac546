//! No panics on any input; values survive a print/parse round trip.

use cpr_params::{parse_ros_args, resolve_topic, ParamValue, ParameterFile};
use proptest::prelude::*;

fn yaml_like() -> impl Strategy<Value = String> {
    // Text built from YAML-significant pieces, so the parser gets past the first line.
    let piece = prop::sample::select(vec![
        "/**:",
        "ros__parameters:",
        "\n",
        "  ",
        "    ",
        "a: ",
        "b.c: ",
        "[",
        "]",
        "{",
        "}",
        ",",
        "1",
        "1.5",
        "-",
        "~",
        "'x'",
        "\"y\"",
        "&a ",
        "*a",
        "!!str ",
        ": ",
        "#c",
        "---\n",
        ".inf",
        "0x1F",
        "true",
        "/ns/node:",
        "/**/n:",
        "*",
        "?",
        "|\n",
        ">\n",
    ]);
    prop::collection::vec(piece, 0..40).prop_map(|v| v.concat())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn parse_never_panics_on_yaml_like_text(text in yaml_like()) {
        if let Ok(file) = ParameterFile::parse(&text, "fuzz.yaml") {
            let _ = file.parameters_for("/ns/node");
        } else if let Err(e) = ParameterFile::parse(&text, "fuzz.yaml") {
            let line = e.to_string();
            prop_assert!(!line.contains('\n'));
            prop_assert!(line.starts_with("fuzz.yaml"));
        }
    }

    #[test]
    fn parse_never_panics_on_any_text(text in any::<String>()) {
        let _ = ParameterFile::parse(&text, "fuzz.yaml");
    }

    #[test]
    fn args_never_panic(args in prop::collection::vec(
        prop::sample::select(vec![
            "--ros-args", "--", "-r", "-p", "--params-file", "--log-level", "a:=b",
            "__node:=n", "__ns:=/x", "n:a:=b", "x:=[1,2]", "x:=", ":=", "debug", "~/a:=b",
            "--enclave", "weird", "",
        ]).prop_map(str::to_owned), 0..12)) {
        if let Err(e) = parse_ros_args(&args) {
            prop_assert!(!e.to_string().contains('\n'));
        }
    }

    #[test]
    fn topic_resolution_never_panics(name in "[a-z~/{}_0-9 ]{0,12}", ns in "[a-z/]{0,6}") {
        let _ = resolve_topic(&name, &ns, "node", &[]);
    }

    #[test]
    fn doubles_round_trip_through_command_line(x in -1e300f64..1e300) {
        let args = vec!["p".to_owned(), "--ros-args".to_owned(), "-p".to_owned(),
            format!("x:={}", ParamValue::Double(x))];
        let parsed = parse_ros_args(&args).unwrap();
        prop_assert_eq!(&parsed.params[0].1, &ParamValue::Double(x));
    }

    #[test]
    fn integers_round_trip_through_files(i in any::<i64>()) {
        let text = format!("/**:\n  ros__parameters:\n    i: {i}\n");
        let file = ParameterFile::parse(&text, "t.yaml").unwrap();
        let params = file.parameters_for("/n");
        prop_assert_eq!(params.get("i"), Some(&ParamValue::Integer(i)));
    }

    #[test]
    fn string_arrays_round_trip(items in prop::collection::vec("[ -~]{0,8}", 1..4)) {
        let value = ParamValue::StringArray(items);
        let args = vec!["p".to_owned(), "--ros-args".to_owned(), "-p".to_owned(),
            format!("x:={value}")];
        let parsed = parse_ros_args(&args).unwrap();
        prop_assert_eq!(&parsed.params[0].1, &value);
    }
}

#[test]
fn deep_nesting_is_a_clean_error() {
    let mut block = String::from("/**:\n  ros__parameters:\n");
    for depth in 0..5000 {
        block.push_str(&" ".repeat(4 + 2 * depth));
        block.push_str("a:\n");
    }
    let flow_maps = format!(
        "/**: {{ros__parameters: {}1{}}}",
        "{a: ".repeat(5000),
        "}".repeat(5000)
    );
    let flow_lists = format!(
        "/**: {{ros__parameters: {{a: {}1{}}}}}",
        "[".repeat(5000),
        "]".repeat(5000)
    );
    let block_lists = format!(
        "/**:\n  ros__parameters:\n    a:\n{}",
        (0..3000)
            .map(|d| format!("{}-\n", " ".repeat(6 + 2 * d)))
            .collect::<String>()
    );
    for text in [block, flow_maps, flow_lists, block_lists] {
        let e = ParameterFile::parse(&text, "deep.yaml").unwrap_err();
        assert!(e.to_string().starts_with("deep.yaml:"), "{e}");
    }
    // Nesting within the limit is fine.
    let ok = format!(
        "/**: {{ros__parameters: {}1{}}}",
        "{a: ".repeat(40),
        "}".repeat(40)
    );
    let file = ParameterFile::parse(&ok, "ok.yaml").unwrap();
    let name = vec!["a"; 40].join(".");
    assert_eq!(
        file.parameters_for("/n").get(&name),
        Some(&ParamValue::Integer(1))
    );
}
