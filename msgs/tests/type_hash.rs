//! RIHS01 type hashes against the values ROS 2 Jazzy published (the `hash_string`s of
//! the type description files its packages install, collected with their origin in
//! `tests/fixtures/rosidl/jazzy_hashes.txt`), for the standard types of this crate and
//! for every type of ROS 2's `test_msgs` (every field kind: arrays, bounded and
//! unbounded sequences, bounded strings, wstrings, defaults, constants, empty messages,
//! services and actions; its texts are in `tests/fixtures/rosidl/test_msgs/`).

use cpr_msgs::type_hash::{
    field_type, interface_types, parse_field_type, parse_msg_fields, type_description,
    type_description_with, type_hash, type_names, TypeHashError,
};
use cpr_msgs::RosMessage;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rosidl")
}

/// The published hashes: type name → hash.
fn published() -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(fixtures().join("jazzy_hashes.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (name, hash) = l.split_once(' ').unwrap();
            (name.to_string(), hash.to_string())
        })
        .collect()
}

/// The interface texts of the fixture folder (`pkg/kind/Name.ext`), by `pkg/kind/Name`,
/// leaked so they can be handed out as `&'static str` like the crate's own.
fn fixture_sources() -> BTreeMap<String, &'static str> {
    let mut out = BTreeMap::new();
    for pkg in std::fs::read_dir(fixtures()).unwrap() {
        let pkg = pkg.unwrap().path();
        if !pkg.is_dir() {
            continue;
        }
        for kind in std::fs::read_dir(&pkg).unwrap() {
            let kind = kind.unwrap().path();
            for file in std::fs::read_dir(&kind).unwrap() {
                let file = file.unwrap().path();
                let name = format!(
                    "{}/{}/{}",
                    pkg.file_name().unwrap().to_str().unwrap(),
                    kind.file_name().unwrap().to_str().unwrap(),
                    file.file_stem().unwrap().to_str().unwrap()
                );
                let text: &'static str =
                    Box::leak(std::fs::read_to_string(&file).unwrap().into_boxed_str());
                out.insert(name, text);
            }
        }
    }
    out
}

#[test]
fn standard_types_hash_as_jazzy_published_them() {
    let published = published();
    let mut checked = 0;
    let mut wrong = Vec::new();
    for name in type_names() {
        if name.starts_with("cpr_msgs/") || name == "tf2_msgs/msg/TFMessage" {
            continue;
        }
        let expected = published
            .get(&name)
            .unwrap_or_else(|| panic!("no published hash for {name}"));
        let got = type_hash(&name).unwrap();
        if &got != expected {
            wrong.push(format!("{name}: {got}, Jazzy {expected}"));
        }
        checked += 1;
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // 19 messages, 6 services with their 3 parts each, and ServiceEventInfo.
    assert_eq!(checked, 57);
}

#[test]
fn test_msgs_hash_as_jazzy_published_them() {
    let sources = fixture_sources();
    let lookup = |name: &str| {
        sources
            .get(name)
            .copied()
            .or_else(|| cpr_msgs::definition::interface_text(name))
    };
    let published = published();
    let mut wrong = Vec::new();
    let checked: Vec<&String> = published
        .keys()
        .filter(|n| n.starts_with("test_msgs/") || n.as_str() == "builtin_interfaces/msg/Duration")
        .collect();
    for name in &checked {
        let got = type_description_with(name, lookup)
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .rihs01();
        if got != published[*name] {
            wrong.push(format!("{name}: {got}, Jazzy {}", published[*name]));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // The types rosidl generated for test_msgs are exactly the ones derived here from
    // its 13 .msg, 3 .srv (4 types each) and 2 .action files (13 types each).
    let mut derived: Vec<String> = Vec::new();
    for (interface, text) in sources.iter().filter(|(n, _)| n.starts_with("test_msgs/")) {
        derived.extend(
            interface_types(interface, text)
                .unwrap()
                .into_iter()
                .map(|t| t.type_name),
        );
    }
    derived.sort();
    let published_test_msgs: Vec<&String> = checked
        .into_iter()
        .filter(|n| n.starts_with("test_msgs/"))
        .collect();
    assert_eq!(derived.len(), 13 + 3 * 4 + 2 * 13);
    assert_eq!(derived.iter().collect::<Vec<_>>(), published_test_msgs);
}

/// rosbags 0.11.9 (its built-in ROS 2 Jazzy type store) gives tf2_msgs/msg/TFMessage
/// this hash; no Jazzy type description file of tf2_msgs was at hand.
#[test]
fn tf_message_hash_as_rosbags_computes_it() {
    assert_eq!(
        cpr_msgs::tf2_msgs::TFMessage::type_hash(),
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
    );
}

#[test]
fn hashable_json_is_rosidls_canonical_form() {
    let time = type_description("builtin_interfaces/msg/Time").unwrap();
    assert_eq!(
        time.hashable_json(),
        "{\"type_description\": {\"type_name\": \"builtin_interfaces/msg/Time\", \"fields\": [\
         {\"name\": \"sec\", \"type\": {\"type_id\": 6, \"capacity\": 0, \"string_capacity\": 0, \
         \"nested_type_name\": \"\"}}, {\"name\": \"nanosec\", \"type\": {\"type_id\": 7, \
         \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}, \
         \"referenced_type_descriptions\": []}"
    );
    assert_eq!(
        time.rihs01(),
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
    );
    // Referenced types follow, sorted, each once although Header appears twice below.
    let names: Vec<String> = type_description("diagnostic_msgs/msg/DiagnosticArray")
        .unwrap()
        .referenced_type_descriptions
        .into_iter()
        .map(|t| t.type_name)
        .collect();
    assert_eq!(
        names,
        [
            "builtin_interfaces/msg/Time",
            "diagnostic_msgs/msg/DiagnosticStatus",
            "diagnostic_msgs/msg/KeyValue",
            "std_msgs/msg/Header",
        ]
    );
}

/// A text whose lookup answers only `t/msg/A` (and the crate's own types).
fn hash_of(text: &'static str) -> String {
    type_description_with("t/msg/A", |name| {
        if name == "t/msg/A" {
            Some(text)
        } else {
            cpr_msgs::definition::interface_text(name)
        }
    })
    .unwrap()
    .rihs01()
}

#[test]
fn only_names_and_layout_change_the_hash() {
    let base = hash_of("float64 x\nstd_msgs/Header h\n");
    // Comments, blank lines, constants, defaults and tabs leave it as it is.
    assert_eq!(
        hash_of("# c\n\nfloat64 x 1.5  # m\nint8 K=3\nstd_msgs/Header\th\n"),
        base
    );
    // A renamed, retyped, reordered or resized field changes it.
    for changed in [
        "float64 y\nstd_msgs/Header h\n",
        "float32 x\nstd_msgs/Header h\n",
        "std_msgs/Header h\nfloat64 x\n",
        "float64[2] x\nstd_msgs/Header h\n",
        "float64 x\nbuiltin_interfaces/Time h\n",
    ] {
        assert_ne!(hash_of(changed), base, "{changed}");
    }
    // An empty message is rosidl's one uint8 member, written out or not.
    assert_eq!(
        hash_of("# nothing\n"),
        hash_of("uint8 structure_needs_at_least_one_member\n")
    );
}

#[test]
fn field_types_follow_rosidl() {
    use field_type::*;
    let t = |s: &str| parse_field_type(s, "pkg").unwrap();
    let ids = |s: &str| {
        let f = t(s);
        (f.type_id, f.capacity, f.string_capacity, f.nested_type_name)
    };
    assert_eq!(ids("char"), (UINT8, 0, 0, String::new()));
    assert_eq!(ids("byte[]"), (BYTE + 144, 0, 0, String::new()));
    assert_eq!(ids("bool[3]"), (BOOLEAN + 48, 3, 0, String::new()));
    assert_eq!(
        ids("string<=5[<=3]"),
        (BOUNDED_STRING + 96, 3, 5, String::new())
    );
    assert_eq!(ids("wstring<=7"), (BOUNDED_WSTRING, 0, 7, String::new()));
    assert_eq!(ids("Header"), (NESTED_TYPE, 0, 0, "pkg/msg/Header".into()));
    assert_eq!(
        ids("geometry_msgs/Point[<=2]"),
        (NESTED_TYPE + 96, 2, 0, "geometry_msgs/msg/Point".into())
    );
    for bad in [
        "float64[0]",
        "float64[x]",
        "int8<=3",
        "string<=0",
        "a/msg/B",
        "pkg/lower",
    ] {
        assert!(parse_field_type(bad, "pkg").is_err(), "{bad}");
    }
    // rosidl makes every line whose rest holds a `=` a constant, even a default.
    let fields = parse_msg_fields("string s \"a=b\"\nint32 n\n", "pkg/msg/X").unwrap();
    assert_eq!(fields.len(), 1);
    assert_eq!(fields[0].name, "n");
}

#[test]
fn errors_name_the_type_and_the_line() {
    let err =
        type_description_with("t/msg/A", |n| (n == "t/msg/A").then_some("t/B b\n")).unwrap_err();
    assert_eq!(
        err,
        TypeHashError::UnknownType {
            type_name: "t/msg/B".into(),
            referenced_by: Some("t/msg/A".into())
        }
    );
    assert_eq!(err.to_string(), "unknown type t/msg/B (used by t/msg/A)");
    let err = type_description_with("t/msg/A", |_| Some("float64\n")).unwrap_err();
    assert_eq!(err.to_string(), "t/msg/A: no field name: \"float64\"");
    let err = type_description_with("t/srv/S", |_| Some("bool a\n")).unwrap_err();
    assert!(matches!(err, TypeHashError::BadSections { found: 0, .. }));
    assert!(type_hash("nopackage").is_err());
    assert!(type_hash("std_msgs/msg/Nothing").is_err());
}

#[test]
fn a_service_hash_covers_its_event_message() {
    let trigger = type_description("std_srvs/srv/Trigger").unwrap();
    let fields: Vec<(&str, &str)> = trigger
        .type_description
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.field_type.nested_type_name.as_str()))
        .collect();
    assert_eq!(
        fields,
        [
            ("request_message", "std_srvs/srv/Trigger_Request"),
            ("response_message", "std_srvs/srv/Trigger_Response"),
            ("event_message", "std_srvs/srv/Trigger_Event"),
        ]
    );
    let names: Vec<&str> = trigger
        .referenced_type_descriptions
        .iter()
        .map(|t| t.type_name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "builtin_interfaces/msg/Time",
            "service_msgs/msg/ServiceEventInfo",
            "std_srvs/srv/Trigger_Event",
            "std_srvs/srv/Trigger_Request",
            "std_srvs/srv/Trigger_Response",
        ]
    );
    let event = &trigger.referenced_type_descriptions[2];
    for f in &event.fields[1..] {
        assert_eq!(
            (f.field_type.type_id, f.field_type.capacity),
            (field_type::NESTED_TYPE + 96, 1),
            "{} is a sequence of at most one",
            f.name
        );
    }
    // ServiceEventInfo's `char[16] client_gid` is uint8[16], as in Jazzy.
    let info = &trigger.referenced_type_descriptions[1];
    assert_eq!(info.fields[2].name, "client_gid");
    assert_eq!(
        (
            info.fields[2].field_type.type_id,
            info.fields[2].field_type.capacity
        ),
        (field_type::UINT8 + 48, 16)
    );
}

#[test]
fn an_action_hash_covers_every_derived_type() {
    let compress = type_description("cpr_msgs/action/Compress").unwrap();
    let fields: Vec<&str> = compress
        .type_description
        .fields
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    assert_eq!(
        fields,
        [
            "goal",
            "result",
            "feedback",
            "send_goal_service",
            "get_result_service",
            "feedback_message"
        ]
    );
    let names: Vec<&str> = compress
        .referenced_type_descriptions
        .iter()
        .map(|t| t.type_name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "builtin_interfaces/msg/Time",
            "cpr_msgs/action/Compress_Feedback",
            "cpr_msgs/action/Compress_FeedbackMessage",
            "cpr_msgs/action/Compress_GetResult",
            "cpr_msgs/action/Compress_GetResult_Event",
            "cpr_msgs/action/Compress_GetResult_Request",
            "cpr_msgs/action/Compress_GetResult_Response",
            "cpr_msgs/action/Compress_Goal",
            "cpr_msgs/action/Compress_Result",
            "cpr_msgs/action/Compress_SendGoal",
            "cpr_msgs/action/Compress_SendGoal_Event",
            "cpr_msgs/action/Compress_SendGoal_Request",
            "cpr_msgs/action/Compress_SendGoal_Response",
            "service_msgs/msg/ServiceEventInfo",
            "unique_identifier_msgs/msg/UUID",
        ]
    );
}

#[test]
fn trait_methods_give_the_hash_of_their_ros_name() {
    fn message<T: RosMessage>() {
        assert_eq!(
            T::type_hash(),
            type_hash(T::ROS_NAME).unwrap(),
            "{}",
            T::ROS_NAME
        );
    }
    fn service<S: RosService>() {
        message::<S::Request>();
        message::<S::Response>();
        assert_eq!(S::type_hash(), type_hash(S::ROS_NAME).unwrap());
        assert_eq!(S::event_type_name(), format!("{}_Event", S::ROS_NAME));
        assert_eq!(
            S::event_type_hash(),
            type_hash(&S::event_type_name()).unwrap()
        );
    }
    use cpr_msgs::*;
    message::<std_msgs::String>();
    message::<rosgraph_msgs::Clock>();
    message::<tf2_msgs::TFMessage>();
    message::<lifecycle_msgs::TransitionEvent>();
    message::<action_msgs::GoalStatusArray>();
    service::<std_srvs::Trigger>();
    service::<lifecycle_msgs::GetAvailableTransitions>();
    service::<action_msgs::CancelGoal>();
    service::<cpr::SetMode>();
    service::<cpr::CompressSendGoal>();
    service::<cpr::CompressGetResult>();
    message::<cpr::CompressFeedbackMessage>();
    assert_eq!(
        Compress::type_hash(),
        type_hash("cpr_msgs/action/Compress").unwrap()
    );
    // Published Jazzy values through the traits.
    assert_eq!(
        std_msgs::String::type_hash(),
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    );
    assert_eq!(
        action_msgs::CancelGoal::type_hash(),
        "RIHS01_573d8b0a534451d7bc2ac8c5ffde8ac14b8593b7001175d0cd6516dcbeb8689a"
    );
}
