//! Holds every Rust message struct against its `.msg` text: field names, field types
//! and field order must match, recursively through nested messages.
//!
//! The Rust side is read with a tiny serde `Deserializer` that drives a type's
//! `Deserialize` impl and records what it asks for: struct field names (in
//! declaration order, which is the order serde reads them from a sequence and the
//! order CDR puts them on the wire) and the primitive kind of each field; a sequence
//! is offered one element to learn its element type.

use cpr_msgs::definition::{interface_text, kind_of, msg_text, resolve_type_name, split_sections};
use cpr_msgs::RosMessage;
use serde::de::{self, DeserializeSeed, SeqAccess, Visitor};
use serde::Deserialize;
use std::fmt;

// ---------------------------------------------------------------- Rust side

#[derive(Debug, Clone, PartialEq)]
enum Shape {
    Prim(&'static str),
    Struct {
        name: &'static str,
        fields: Vec<(&'static str, Shape)>,
    },
    Seq(Box<Shape>),
    Array(Box<Shape>, usize),
}

#[derive(Debug)]
struct WalkError(String);
impl fmt::Display for WalkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for WalkError {}
impl de::Error for WalkError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        WalkError(msg.to_string())
    }
}

#[derive(Default)]
struct Walker {
    shape: Option<Shape>,
}

fn walk_seed<'de, S: DeserializeSeed<'de>>(seed: S) -> Result<(S::Value, Shape), WalkError> {
    let mut w = Walker::default();
    let v = seed.deserialize(&mut w)?;
    let shape = w
        .shape
        .ok_or_else(|| WalkError("nothing was deserialized".into()))?;
    Ok((v, shape))
}

/// The recorded shape of a Rust type.
fn shape_of<T: for<'de> Deserialize<'de>>() -> Shape {
    walk_seed(std::marker::PhantomData::<T>)
        .map(|(_, s)| s)
        .unwrap_or_else(|e| panic!("walking {}: {e}", std::any::type_name::<T>()))
}

/// Yields the fields of a struct in order, recording their shapes.
struct Fields<'a> {
    names: &'static [&'static str],
    index: usize,
    out: &'a mut Vec<(&'static str, Shape)>,
}
impl<'de> SeqAccess<'de> for Fields<'_> {
    type Error = WalkError;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, WalkError> {
        if self.index >= self.names.len() {
            return Ok(None);
        }
        let (v, shape) = walk_seed(seed)?;
        self.out.push((self.names[self.index], shape));
        self.index += 1;
        Ok(Some(v))
    }
}

/// Yields `count` elements, recording the shape of the first.
struct Elements<'a> {
    count: usize,
    index: usize,
    out: &'a mut Option<Shape>,
}
impl<'de> SeqAccess<'de> for Elements<'_> {
    type Error = WalkError;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, WalkError> {
        if self.index >= self.count {
            return Ok(None);
        }
        let (v, shape) = walk_seed(seed)?;
        if self.out.is_none() {
            *self.out = Some(shape);
        }
        self.index += 1;
        Ok(Some(v))
    }
}

macro_rules! prim {
    ($($method:ident => $visit:ident($value:expr), $kind:literal;)*) => {
        $(fn $method<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
            self.shape = Some(Shape::Prim($kind));
            visitor.$visit($value)
        })*
    };
}

macro_rules! unsupported {
    ($($method:ident),*) => {
        $(fn $method<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, WalkError> {
            Err(WalkError(format!("{} is not a ROS message field type", stringify!($method))))
        })*
    };
}

impl<'de> de::Deserializer<'de> for &mut Walker {
    type Error = WalkError;

    prim! {
        deserialize_bool => visit_bool(false), "bool";
        deserialize_i8 => visit_i8(0), "int8";
        deserialize_u8 => visit_u8(0), "uint8";
        deserialize_i16 => visit_i16(0), "int16";
        deserialize_u16 => visit_u16(0), "uint16";
        deserialize_i32 => visit_i32(0), "int32";
        deserialize_u32 => visit_u32(0), "uint32";
        deserialize_i64 => visit_i64(0), "int64";
        deserialize_u64 => visit_u64(0), "uint64";
        deserialize_f32 => visit_f32(0.0), "float32";
        deserialize_f64 => visit_f64(0.0), "float64";
        deserialize_str => visit_str(""), "string";
        deserialize_string => visit_string(String::new()), "string";
    }

    unsupported!(
        deserialize_any,
        deserialize_char,
        deserialize_bytes,
        deserialize_byte_buf,
        deserialize_option,
        deserialize_unit,
        deserialize_map,
        deserialize_identifier,
        deserialize_ignored_any
    );

    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _visitor: V,
    ) -> Result<V::Value, WalkError> {
        Err(WalkError("unit structs are not ROS types".into()))
    }
    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _visitor: V,
    ) -> Result<V::Value, WalkError> {
        Err(WalkError("newtype structs are not ROS types".into()))
    }
    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _len: usize,
        _visitor: V,
    ) -> Result<V::Value, WalkError> {
        Err(WalkError("tuple structs are not ROS types".into()))
    }
    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, WalkError> {
        Err(WalkError("enums are not ROS types".into()))
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        let mut elem = None;
        let v = visitor.visit_seq(Elements {
            count: 1,
            index: 0,
            out: &mut elem,
        })?;
        let elem = elem.ok_or_else(|| WalkError("sequence element not read".into()))?;
        self.shape = Some(Shape::Seq(Box::new(elem)));
        Ok(v)
    }

    fn deserialize_tuple<V: Visitor<'de>>(
        self,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, WalkError> {
        let mut elem = None;
        let v = visitor.visit_seq(Elements {
            count: len,
            index: 0,
            out: &mut elem,
        })?;
        let elem = elem.ok_or_else(|| WalkError("array element not read".into()))?;
        self.shape = Some(Shape::Array(Box::new(elem), len));
        Ok(v)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, WalkError> {
        let mut out = Vec::new();
        let v = visitor.visit_seq(Fields {
            names: fields,
            index: 0,
            out: &mut out,
        })?;
        self.shape = Some(Shape::Struct { name, fields: out });
        Ok(v)
    }
}

// ---------------------------------------------------------------- .msg side

#[derive(Debug, Clone, PartialEq)]
struct MsgField {
    /// Element type as written, e.g. `float64`, `std_msgs/Header`, `Point`.
    base: String,
    /// `None`: a single value; `Some(None)`: `T[]` or `T[<=N]`; `Some(Some(n))`: `T[n]`.
    array: Option<Option<usize>>,
    name: String,
}

/// Field lines of a `.msg` text: `type name [default]`; comments and constants
/// (`type NAME=value`) are skipped.
fn parse_fields(text: &str) -> Vec<MsgField> {
    let mut out = Vec::new();
    for raw in text.lines() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (ty, rest) = line
            .split_once(char::is_whitespace)
            .unwrap_or_else(|| panic!("bad .msg line {raw:?}"));
        let rest = rest.trim_start();
        let name_end = rest
            .find(|c: char| c.is_whitespace() || c == '=' || c == '#')
            .unwrap_or(rest.len());
        let name = &rest[..name_end];
        if rest[name_end..].trim_start().starts_with('=') {
            continue; // a constant
        }
        assert!(!name.is_empty(), "no field name in {raw:?}");
        let (base, array) = match ty.split_once('[') {
            None => (ty, None),
            Some((base, dims)) => {
                let dims = dims.trim_end_matches(']');
                if dims.is_empty() || dims.starts_with("<=") {
                    (base, Some(None))
                } else {
                    (base, Some(Some(dims.parse().expect("array size"))))
                }
            }
        };
        // Bounded strings are strings.
        let base = base.split("<=").next().unwrap_or(base);
        out.push(MsgField {
            base: base.to_string(),
            array,
            name: name.to_string(),
        });
    }
    out
}

fn primitive_kind(ros_type: &str) -> Option<&'static str> {
    Some(match ros_type {
        "bool" => "bool",
        // byte (octet) and char map to u8 in Rust, as in rosidl's Rust generator.
        "byte" | "char" | "uint8" => "uint8",
        "int8" => "int8",
        "int16" => "int16",
        "uint16" => "uint16",
        "int32" => "int32",
        "uint32" => "uint32",
        "int64" => "int64",
        "uint64" => "uint64",
        "float32" => "float32",
        "float64" => "float64",
        "string" | "wstring" => "string",
        _ => return None,
    })
}

/// Compares a Rust shape with the `.msg` text of `ros_name`, recursively.
fn check_struct(ros_name: &str, shape: &Shape, path: &str) -> Result<(), String> {
    let text = msg_text(ros_name).ok_or_else(|| format!("{path}: no .msg text for {ros_name}"))?;
    let mut fields = parse_fields(text);
    if fields.is_empty() {
        // rosidl gives an empty struct this one member.
        fields.push(MsgField {
            base: "uint8".into(),
            array: None,
            name: "structure_needs_at_least_one_member".into(),
        });
    }
    let Shape::Struct {
        fields: rust_fields,
        ..
    } = shape
    else {
        return Err(format!("{path}: Rust type is not a struct but {shape:?}"));
    };
    let msg_names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    let rust_names: Vec<&str> = rust_fields.iter().map(|(n, _)| *n).collect();
    if msg_names != rust_names {
        return Err(format!(
            "{path} ({ros_name}): fields differ: .msg {msg_names:?}, Rust {rust_names:?}"
        ));
    }
    for (f, (_, s)) in fields.iter().zip(rust_fields) {
        let fpath = format!("{path}.{}", f.name);
        let elem = match (&f.array, s) {
            (None, s) => s,
            (Some(None), Shape::Seq(e)) => e.as_ref(),
            (Some(Some(n)), Shape::Array(e, m)) if n == m => e.as_ref(),
            (a, s) => {
                return Err(format!(
                    "{fpath}: .msg array {a:?} against Rust {s:?} (sequence → Vec, [N] → array)"
                ))
            }
        };
        check_elem(&f.base, ros_name, elem, &fpath)?;
    }
    Ok(())
}

/// Checks a field's element type, written `base` in the text of `owner`.
fn check_elem(base: &str, owner: &str, shape: &Shape, path: &str) -> Result<(), String> {
    if let Some(kind) = primitive_kind(base) {
        return match shape {
            Shape::Prim(k) if *k == kind => Ok(()),
            other => Err(format!(
                "{path}: .msg {base} ({kind}) against Rust {other:?}"
            )),
        };
    }
    let ros_name = resolve_type_name(base, owner);
    // The Rust name of `Compress_Goal` is `CompressGoal`.
    let type_name = ros_name
        .rsplit('/')
        .next()
        .unwrap_or_default()
        .replace('_', "");
    match shape {
        Shape::Struct { name, .. } if *name == type_name => check_struct(&ros_name, shape, path),
        other => Err(format!("{path}: .msg {ros_name} against Rust {other:?}")),
    }
}

fn check<T: RosMessage>() -> Result<(), String> {
    check_struct(T::ROS_NAME, &shape_of::<T>(), T::ROS_NAME)
}

// ---------------------------------------------------------------- tests

macro_rules! check_all {
    ($($t:ty),* $(,)?) => {{
        let mut names: Vec<&'static str> = Vec::new();
        let mut errors: Vec<String> = Vec::new();
        $(
            names.push(<$t as RosMessage>::ROS_NAME);
            if let Err(e) = check::<$t>() { errors.push(e); }
        )*
        (names, errors)
    }};
}

fn all_types() -> (Vec<&'static str>, Vec<String>) {
    use cpr_msgs::*;
    check_all!(
        builtin_interfaces::Time,
        std_msgs::Header,
        std_msgs::Bool,
        std_msgs::MultiArrayDimension,
        std_msgs::MultiArrayLayout,
        std_msgs::Float64MultiArray,
        std_msgs::String,
        sensor_msgs::JointState,
        geometry_msgs::Point,
        geometry_msgs::Vector3,
        geometry_msgs::PointStamped,
        geometry_msgs::Twist,
        geometry_msgs::Quaternion,
        geometry_msgs::Transform,
        geometry_msgs::TransformStamped,
        tf2_msgs::TFMessage,
        rosgraph_msgs::Clock,
        unique_identifier_msgs::UUID,
        service_msgs::ServiceEventInfo,
        diagnostic_msgs::KeyValue,
        diagnostic_msgs::DiagnosticStatus,
        diagnostic_msgs::DiagnosticArray,
        rcl_interfaces::Log,
        action_msgs::GoalInfo,
        action_msgs::GoalStatus,
        action_msgs::GoalStatusArray,
        action_msgs::CancelGoalRequest,
        action_msgs::CancelGoalResponse,
        lifecycle_msgs::State,
        lifecycle_msgs::Transition,
        lifecycle_msgs::TransitionDescription,
        lifecycle_msgs::TransitionEvent,
        lifecycle_msgs::ChangeStateRequest,
        lifecycle_msgs::ChangeStateResponse,
        lifecycle_msgs::GetStateRequest,
        lifecycle_msgs::GetStateResponse,
        lifecycle_msgs::GetAvailableStatesRequest,
        lifecycle_msgs::GetAvailableStatesResponse,
        lifecycle_msgs::GetAvailableTransitionsRequest,
        lifecycle_msgs::GetAvailableTransitionsResponse,
        std_srvs::TriggerRequest,
        std_srvs::TriggerResponse,
        std_srvs::SetBoolRequest,
        std_srvs::SetBoolResponse,
        cpr::TaskSetpoint,
        cpr::JointSetpoint,
        cpr::ControllerState,
        cpr::CprStatus,
        cpr::SetModeRequest,
        cpr::SetModeResponse,
        cpr::CompressGoal,
        cpr::CompressResult,
        cpr::CompressFeedback,
        cpr::CompressSendGoalRequest,
        cpr::CompressSendGoalResponse,
        cpr::CompressGetResultRequest,
        cpr::CompressGetResultResponse,
        cpr::CompressFeedbackMessage,
    )
}

#[test]
fn rust_fields_match_msg_files() {
    let (_, errors) = all_types();
    assert!(errors.is_empty(), "mismatches:\n{}", errors.join("\n"));
}

#[test]
fn every_msg_srv_and_action_file_has_rust_types() {
    let (names, _) = all_types();
    for source in cpr_msgs::definition::source_names() {
        let parts: &[&str] = match kind_of(source) {
            "srv" => &["_Request", "_Response"],
            "action" => &[
                "_Goal",
                "_Result",
                "_Feedback",
                "_SendGoal_Request",
                "_SendGoal_Response",
                "_GetResult_Request",
                "_GetResult_Response",
                "_FeedbackMessage",
            ],
            _ => &[""],
        };
        for part in parts {
            let n = format!("{source}{part}");
            assert!(names.contains(&n.as_str()), "no Rust type for {n}");
        }
    }
}

#[test]
fn parser_reads_fields_constants_defaults_and_arrays() {
    let text = "# comment\nbyte OK=0\nstring S = \"a=b\"\nfloat64 x 0 # default\n\
                float64[36] covariance\nstd_msgs/Header[] headers\nstring<=5[<=3] names\n\
                string s \"a=b\"\n";
    let fields = parse_fields(text);
    let got: Vec<(&str, &str, Option<Option<usize>>)> = fields
        .iter()
        .map(|f| (f.name.as_str(), f.base.as_str(), f.array))
        .collect();
    assert_eq!(
        got,
        vec![
            ("x", "float64", None),
            ("covariance", "float64", Some(Some(36))),
            ("headers", "std_msgs/Header", Some(None)),
            ("names", "string", Some(None)),
            ("s", "string", None),
        ]
    );
}

// Deliberately wrong types: the check must catch each.
mod wrong {
    use serde::Deserialize;

    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct Reordered {
        pub x: f64,
        pub z: f64,
        pub y: f64,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct Renamed {
        pub x: f64,
        pub y: f64,
        pub zz: f64,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct WrongKind {
        pub x: f64,
        pub y: f64,
        pub z: f32,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct Missing {
        pub x: f64,
        pub y: f64,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct Time {
        pub sec: i32,
        pub nanosec: i32,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct Header {
        pub stamp: Time,
        pub frame_id: String,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct NestedWrong {
        pub header: Header,
        pub name: Vec<String>,
        pub position: Vec<f64>,
        pub velocity: Vec<f64>,
        pub effort: Vec<f64>,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct WrongPart {
        pub goal_id: cpr_msgs::unique_identifier_msgs::UUID,
        pub feedback: cpr_msgs::cpr::CompressResult,
    }
    #[derive(Deserialize, Default, Clone, PartialEq, Debug, serde::Serialize)]
    pub struct NotASequence {
        pub header: cpr_msgs::std_msgs::Header,
        pub name: Vec<String>,
        pub position: Vec<f64>,
        pub velocity: Vec<f64>,
        pub effort: [f64; 3],
    }
}

#[test]
fn check_catches_wrong_fields() {
    let point = "geometry_msgs/msg/Point";
    let js = "sensor_msgs/msg/JointState";
    let cases = [
        (point, shape_of::<wrong::Reordered>(), "fields differ"),
        (point, shape_of::<wrong::Renamed>(), "fields differ"),
        (point, shape_of::<wrong::Missing>(), "fields differ"),
        (point, shape_of::<wrong::WrongKind>(), "float64"),
        (js, shape_of::<wrong::NestedWrong>(), "nanosec"),
        (js, shape_of::<wrong::NotASequence>(), "effort"),
        (
            "cpr_msgs/action/Compress_FeedbackMessage",
            shape_of::<wrong::WrongPart>(),
            "cpr_msgs/action/Compress_Feedback against Rust",
        ),
    ];
    for (ros_name, shape, expect) in cases {
        let err = check_struct(ros_name, &shape, ros_name).expect_err("must fail");
        assert!(err.contains(expect), "{err}");
    }
    // And the right types pass.
    assert_eq!(
        check_struct(point, &shape_of::<cpr_msgs::geometry_msgs::Point>(), point),
        Ok(())
    );
}

#[test]
fn walker_records_shapes() {
    assert_eq!(
        shape_of::<cpr_msgs::builtin_interfaces::Time>(),
        Shape::Struct {
            name: "Time",
            fields: vec![
                ("sec", Shape::Prim("int32")),
                ("nanosec", Shape::Prim("uint32"))
            ],
        }
    );
    #[derive(Deserialize)]
    #[allow(dead_code)]
    struct A {
        a: [f64; 9],
        b: Vec<Vec<u8>>,
    }
    assert_eq!(
        shape_of::<A>(),
        Shape::Struct {
            name: "A",
            fields: vec![
                ("a", Shape::Array(Box::new(Shape::Prim("float64")), 9)),
                (
                    "b",
                    Shape::Seq(Box::new(Shape::Seq(Box::new(Shape::Prim("uint8")))))
                ),
            ],
        }
    );
}

/// Field names of cpr_msgs must not be keywords of OMG IDL 4.2 (rosidl turns every
/// .msg into .idl, and DDS IDL compilers such as Cyclone's idlc and Fast-DDS-Gen
/// reject keywords, case-insensitively), nor of C++ or Python, rosidl's main targets;
/// and they follow rosidl's naming rule.
#[test]
fn cpr_field_names_are_valid() {
    const IDL: &[&str] = &[
        "abstract",
        "any",
        "alias",
        "attribute",
        "bitfield",
        "bitmask",
        "bitset",
        "boolean",
        "case",
        "char",
        "component",
        "connector",
        "const",
        "consumes",
        "context",
        "custom",
        "default",
        "double",
        "exception",
        "emits",
        "enum",
        "eventtype",
        "factory",
        "false",
        "finder",
        "fixed",
        "float",
        "getraises",
        "getter",
        "home",
        "import",
        "in",
        "inout",
        "interface",
        "local",
        "long",
        "manages",
        "map",
        "mirrorport",
        "module",
        "multiple",
        "native",
        "object",
        "octet",
        "oneway",
        "out",
        "primarykey",
        "private",
        "port",
        "porttype",
        "provides",
        "public",
        "publishes",
        "raises",
        "readonly",
        "setraises",
        "setter",
        "sequence",
        "short",
        "string",
        "struct",
        "supports",
        "switch",
        "true",
        "truncatable",
        "typedef",
        "typeid",
        "typename",
        "typeprefix",
        "unsigned",
        "union",
        "uses",
        "valuebase",
        "valuetype",
        "void",
        "wchar",
        "wstring",
        "int8",
        "uint8",
        "int16",
        "int32",
        "int64",
        "uint16",
        "uint32",
        "uint64",
    ];
    const OTHER: &[&str] = &[
        "and", "as", "assert", "async", "await", "break", "class", "continue", "def", "del",
        "delete", "do", "elif", "else", "except", "finally", "for", "from", "global", "if", "is",
        "lambda", "new", "none", "nonlocal", "not", "operator", "or", "pass", "raise", "return",
        "self", "template", "this", "try", "type", "while", "with", "yield",
    ];
    for name in cpr_msgs::definition::source_names().filter(|n| n.starts_with("cpr_msgs/")) {
        let text: String = split_sections(interface_text(name).unwrap()).concat();
        for f in parse_fields(&text) {
            // rosidl's rule: ^(?!.*__)(?!.*_$)[a-z][a-z0-9_]*$
            let n = &f.name;
            assert!(
                n.starts_with(|c: char| c.is_ascii_lowercase())
                    && n.chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                    && !n.contains("__")
                    && !n.ends_with('_'),
                "{name}: field name {n} breaks rosidl's naming rule"
            );
            let lower = f.name.to_ascii_lowercase();
            assert!(
                !IDL.contains(&lower.as_str()) && !OTHER.contains(&lower.as_str()),
                "{name}: field {} is a keyword",
                f.name
            );
        }
    }
}
