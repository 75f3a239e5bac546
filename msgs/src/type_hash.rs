//! RIHS01 type hashes (REP 2011), as ROS 2 Jazzy's rosidl computes them and
//! `ros2 topic info -v`, the DDS discovery data of rmw and rosbag2's metadata show them
//! (`RIHS01_<64 hex digits>`).
//!
//! The hash is the SHA-256 of a canonical JSON text of the type's *type description*
//! (`type_description_interfaces/msg/TypeDescription`): the type's own description and,
//! sorted by name, the description of every type it refers to, directly or through
//! others. An individual description is the type name and its fields in order; a field
//! is its name and its type: a type id (`FieldType.msg`), a capacity (the size of a
//! `T[N]` array or the bound of a `T[<=N]` sequence, else 0), a string capacity (`N` of
//! `string<=N`, else 0) and the name of the nested type (`pkg/msg/Type`, else empty).
//! Constants, comments and default values are left out, so only the wire layout and the
//! names count. The JSON is Python's `json.dumps` output with `", "` and `": "` as
//! separators and the keys in the order
//! `{"type_description": {"type_name", "fields": [{"name", "type": {"type_id",
//! "capacity", "string_capacity", "nested_type_name"}}]}, "referenced_type_descriptions"}`.
//!
//! The `.msg` syntax is read as rosidl's `rosidl_adapter` reads it on its way to IDL: a
//! `#` starts a comment, the first space ends the type, a `=` after the name makes a
//! constant, `char` is `uint8` and `byte` is `octet`, a bare type name is in the
//! message's own package, and a message without fields gets the one field
//! `uint8 structure_needs_at_least_one_member`.
//!
//! A service `pkg/srv/Name` is a type of its own with the fields `request_message`,
//! `response_message` and `event_message` (types `Name_Request`, `Name_Response`,
//! `Name_Event`). Since Jazzy every service has the event message `Name_Event`
//! (`service_msgs/ServiceEventInfo info`, `Name_Request[<=1] request`,
//! `Name_Response[<=1] response`), which service introspection publishes on
//! `<service>/_service_event`; so every service hash covers `ServiceEventInfo` too. An
//! action `pkg/action/Name` has the fields `goal`, `result`, `feedback`,
//! `send_goal_service`, `get_result_service` and `feedback_message`, and rosidl derives
//! the two services `Name_SendGoal` (request `unique_identifier_msgs/UUID goal_id`,
//! `Name_Goal goal`; response `bool accepted`, `builtin_interfaces/Time stamp`) and
//! `Name_GetResult` (request `goal_id`; response `int8 status`, `Name_Result result`),
//! each with its event message, and `Name_FeedbackMessage` (`goal_id`,
//! `Name_Feedback feedback`).

use crate::definition;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::fmt;

/// Prefix of a RIHS01 hash string.
pub const RIHS01_PREFIX: &str = "RIHS01_";

/// Type ids of `type_description_interfaces/msg/FieldType` (the ones `.msg` files use).
pub mod field_type {
    pub const NESTED_TYPE: u8 = 1;
    pub const INT8: u8 = 2;
    pub const UINT8: u8 = 3;
    pub const INT16: u8 = 4;
    pub const UINT16: u8 = 5;
    pub const INT32: u8 = 6;
    pub const UINT32: u8 = 7;
    pub const INT64: u8 = 8;
    pub const UINT64: u8 = 9;
    pub const FLOAT: u8 = 10;
    pub const DOUBLE: u8 = 11;
    pub const BOOLEAN: u8 = 15;
    pub const BYTE: u8 = 16;
    pub const STRING: u8 = 17;
    pub const WSTRING: u8 = 18;
    pub const BOUNDED_STRING: u8 = 21;
    pub const BOUNDED_WSTRING: u8 = 22;
    /// Added to the element's id for `T[N]`.
    pub const ARRAY_OFFSET: u8 = 48;
    /// Added to the element's id for `T[<=N]`.
    pub const BOUNDED_SEQUENCE_OFFSET: u8 = 96;
    /// Added to the element's id for `T[]`.
    pub const UNBOUNDED_SEQUENCE_OFFSET: u8 = 144;
}

/// The type of a field (`type_description_interfaces/msg/FieldType`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldType {
    pub type_id: u8,
    pub capacity: u64,
    pub string_capacity: u64,
    pub nested_type_name: String,
}

/// A field (`type_description_interfaces/msg/Field`, without its default value, which
/// the hash leaves out).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    pub field_type: FieldType,
}

/// One type and its fields (`type_description_interfaces/msg/IndividualTypeDescription`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IndividualTypeDescription {
    pub type_name: String,
    pub fields: Vec<Field>,
}

/// A type with every type it refers to (`type_description_interfaces/msg/TypeDescription`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeDescription {
    pub type_description: IndividualTypeDescription,
    /// Sorted by type name.
    pub referenced_type_descriptions: Vec<IndividualTypeDescription>,
}

/// Why a type description could not be made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TypeHashError {
    /// No `.msg` / `.srv` / `.action` text defines the type (`referenced_by` names the
    /// type whose field uses it).
    UnknownType {
        type_name: String,
        referenced_by: Option<String>,
    },
    /// A line of a text is not a valid field or constant.
    BadLine {
        interface: String,
        line: String,
        reason: String,
    },
    /// A `.srv` without exactly one `---` line, an `.action` without exactly two.
    BadSections { interface: String, found: usize },
    /// A name that is not `pkg/msg/Type`, `pkg/srv/Type` or `pkg/action/Type`.
    BadName(String),
}

impl fmt::Display for TypeHashError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TypeHashError::UnknownType {
                type_name,
                referenced_by: Some(by),
            } => write!(f, "unknown type {type_name} (used by {by})"),
            TypeHashError::UnknownType { type_name, .. } => write!(f, "unknown type {type_name}"),
            TypeHashError::BadLine {
                interface,
                line,
                reason,
            } => write!(f, "{interface}: {reason}: {line:?}"),
            TypeHashError::BadSections { interface, found } => {
                write!(f, "{interface}: wrong number of `---` lines ({found})")
            }
            TypeHashError::BadName(name) => {
                write!(f, "{name:?} is not a type name pkg/msg|srv|action/Type")
            }
        }
    }
}

impl std::error::Error for TypeHashError {}

// ------------------------------------------------------------------ .msg parsing

/// The id of a primitive `.msg` type (`char` is `uint8`, as rosidl_adapter maps it).
fn primitive_id(name: &str) -> Option<u8> {
    use field_type::*;
    Some(match name {
        "bool" => BOOLEAN,
        "byte" => BYTE,
        "char" | "uint8" => UINT8,
        "int8" => INT8,
        "int16" => INT16,
        "uint16" => UINT16,
        "int32" => INT32,
        "uint32" => UINT32,
        "int64" => INT64,
        "uint64" => UINT64,
        "float32" => FLOAT,
        "float64" => DOUBLE,
        "string" => STRING,
        "wstring" => WSTRING,
        _ => return None,
    })
}

/// A positive integer (array sizes, bounds).
fn positive(s: &str) -> Option<u64> {
    s.parse::<u64>().ok().filter(|&n| n > 0)
}

/// rosidl's rule for package names and message names.
fn valid_package(s: &str) -> bool {
    s.starts_with(|c: char| c.is_ascii_lowercase())
        && s.chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !s.contains("__")
        && !s.ends_with('_')
}

fn valid_type_name(s: &str) -> bool {
    s.starts_with(|c: char| c.is_ascii_uppercase()) && s.chars().all(|c| c.is_ascii_alphanumeric())
}

fn valid_field_name(s: &str) -> bool {
    s.starts_with(|c: char| c.is_ascii_alphabetic())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// The field type of a `.msg` type string (`float64`, `string<=8[<=3]`, `Header[]`,
/// `geometry_msgs/Point[3]`) in the text of a message of `package`.
pub fn parse_field_type(type_string: &str, package: &str) -> Result<FieldType, String> {
    use field_type::*;
    let (base, offset, capacity) = match type_string.strip_suffix(']') {
        None => (type_string, 0, 0),
        Some(head) => {
            let open = head
                .rfind('[')
                .ok_or_else(|| "a `]` without `[`".to_string())?;
            let (base, size) = (&head[..open], &head[open + 1..]);
            if size.is_empty() {
                (base, UNBOUNDED_SEQUENCE_OFFSET, 0)
            } else if let Some(bound) = size.strip_prefix("<=") {
                let n = positive(bound).ok_or_else(|| format!("bad sequence bound {bound:?}"))?;
                (base, BOUNDED_SEQUENCE_OFFSET, n)
            } else {
                let n = positive(size).ok_or_else(|| format!("bad array size {size:?}"))?;
                (base, ARRAY_OFFSET, n)
            }
        }
    };
    let (element, string_capacity, nested_type_name) = if let Some(id) = primitive_id(base) {
        (id, 0, String::new())
    } else if let Some((string, bound)) = base.split_once("<=") {
        let id = match string {
            "string" => BOUNDED_STRING,
            "wstring" => BOUNDED_WSTRING,
            _ => return Err(format!("a bound on {string:?}, which is not a string")),
        };
        let n = positive(bound).ok_or_else(|| format!("bad string bound {bound:?}"))?;
        (id, n, String::new())
    } else {
        let (pkg, name) = match base.split('/').collect::<Vec<_>>().as_slice() {
            [name] => (package, *name),
            [pkg, name] => (*pkg, *name),
            _ => return Err(format!("type {base:?} is not Type or pkg/Type")),
        };
        if !valid_package(pkg) || !valid_type_name(name) {
            return Err(format!("type {base:?} is not a valid type name"));
        }
        (NESTED_TYPE, 0, format!("{pkg}/msg/{name}"))
    };
    Ok(FieldType {
        type_id: element + offset,
        capacity,
        string_capacity,
        nested_type_name,
    })
}

fn uint8_member() -> Field {
    Field {
        name: "structure_needs_at_least_one_member".into(),
        field_type: FieldType {
            type_id: field_type::UINT8,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        },
    }
}

/// The fields of a `.msg` text (of the type `interface`, whose package resolves bare
/// type names), as rosidl reads them; constants, comments and defaults are dropped, and
/// an empty message gets `uint8 structure_needs_at_least_one_member`.
pub fn parse_msg_fields(text: &str, interface: &str) -> Result<Vec<Field>, TypeHashError> {
    let package = definition::package_of(interface);
    let mut fields = Vec::new();
    for raw in text.lines() {
        let line = raw.replace('\t', " ");
        let line = line.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let bad = |reason: String| TypeHashError::BadLine {
            interface: interface.to_string(),
            line: raw.to_string(),
            reason,
        };
        let (type_string, rest) = line
            .split_once(' ')
            .ok_or_else(|| bad("no field name".into()))?;
        let rest = rest.trim_start();
        if rest.contains('=') {
            continue; // a constant: `TYPE NAME=value`, `TYPE NAME = value`
        }
        let name = rest.split(' ').next().unwrap_or_default();
        if !valid_field_name(name) {
            return Err(bad(format!("bad field name {name:?}")));
        }
        let field_type = parse_field_type(type_string, package).map_err(bad)?;
        fields.push(Field {
            name: name.to_string(),
            field_type,
        });
    }
    if fields.is_empty() {
        fields.push(uint8_member());
    }
    Ok(fields)
}

// ------------------------------------------------------------------ interfaces

fn nested(name: &str, type_name: String) -> Field {
    nested_with(name, type_name, field_type::NESTED_TYPE, 0)
}

fn nested_with(name: &str, type_name: String, type_id: u8, capacity: u64) -> Field {
    Field {
        name: name.to_string(),
        field_type: FieldType {
            type_id,
            capacity,
            string_capacity: 0,
            nested_type_name: type_name,
        },
    }
}

fn individual(type_name: String, fields: Vec<Field>) -> IndividualTypeDescription {
    IndividualTypeDescription { type_name, fields }
}

/// The descriptions of a service `name` (`pkg/srv/Name` or an action's
/// `pkg/action/Name_SendGoal`) with the given request and response fields: the service
/// itself, `_Request`, `_Response` and `_Event`.
fn service_types(
    name: &str,
    request: Vec<Field>,
    response: Vec<Field>,
) -> Vec<IndividualTypeDescription> {
    let part = |suffix: &str| format!("{name}{suffix}");
    let one = field_type::NESTED_TYPE + field_type::BOUNDED_SEQUENCE_OFFSET;
    vec![
        individual(
            name.to_string(),
            vec![
                nested("request_message", part("_Request")),
                nested("response_message", part("_Response")),
                nested("event_message", part("_Event")),
            ],
        ),
        individual(part("_Request"), request),
        individual(part("_Response"), response),
        individual(
            part("_Event"),
            vec![
                nested("info", "service_msgs/msg/ServiceEventInfo".into()),
                nested_with("request", part("_Request"), one, 1),
                nested_with("response", part("_Response"), one, 1),
            ],
        ),
    ]
}

/// The type descriptions one interface file defines: for `pkg/msg/Name` its message;
/// for `pkg/srv/Name` the service and its request, response and event messages; for
/// `pkg/action/Name` the action, its goal, result and feedback, the services
/// `Name_SendGoal` and `Name_GetResult` (each with its parts) and `Name_FeedbackMessage`
/// (see the module docs).
pub fn interface_types(
    interface: &str,
    text: &str,
) -> Result<Vec<IndividualTypeDescription>, TypeHashError> {
    let sections = definition::split_sections(text);
    let expect = |n: usize| {
        if sections.len() == n {
            Ok(())
        } else {
            Err(TypeHashError::BadSections {
                interface: interface.to_string(),
                found: sections.len() - 1,
            })
        }
    };
    let part = |suffix: &str| format!("{interface}{suffix}");
    let parse = |i: usize| parse_msg_fields(sections[i], interface);
    match definition::kind_of(interface) {
        "msg" => {
            expect(1)?;
            Ok(vec![individual(interface.to_string(), parse(0)?)])
        }
        "srv" => {
            expect(2)?;
            Ok(service_types(interface, parse(0)?, parse(1)?))
        }
        "action" => {
            expect(3)?;
            let uuid = || nested("goal_id", "unique_identifier_msgs/msg/UUID".into());
            let scalar = |name: &str, type_id: u8| Field {
                name: name.to_string(),
                field_type: FieldType {
                    type_id,
                    capacity: 0,
                    string_capacity: 0,
                    nested_type_name: String::new(),
                },
            };
            let mut out = vec![
                individual(
                    interface.to_string(),
                    vec![
                        nested("goal", part("_Goal")),
                        nested("result", part("_Result")),
                        nested("feedback", part("_Feedback")),
                        nested("send_goal_service", part("_SendGoal")),
                        nested("get_result_service", part("_GetResult")),
                        nested("feedback_message", part("_FeedbackMessage")),
                    ],
                ),
                individual(part("_Goal"), parse(0)?),
                individual(part("_Result"), parse(1)?),
                individual(part("_Feedback"), parse(2)?),
            ];
            out.extend(service_types(
                &part("_SendGoal"),
                vec![uuid(), nested("goal", part("_Goal"))],
                vec![
                    scalar("accepted", field_type::BOOLEAN),
                    nested("stamp", "builtin_interfaces/msg/Time".into()),
                ],
            ));
            out.extend(service_types(
                &part("_GetResult"),
                vec![uuid()],
                vec![
                    scalar("status", field_type::INT8),
                    nested("result", part("_Result")),
                ],
            ));
            out.push(individual(
                part("_FeedbackMessage"),
                vec![uuid(), nested("feedback", part("_Feedback"))],
            ));
            Ok(out)
        }
        _ => Err(TypeHashError::BadName(interface.to_string())),
    }
}

/// The interface files that may define `type_name`: the name itself, then with its last
/// `_Part`s cut off (`pkg/action/Name_SendGoal_Request` → `pkg/action/Name_SendGoal` →
/// `pkg/action/Name`).
fn candidate_interfaces(type_name: &str) -> Vec<&str> {
    let mut out = vec![type_name];
    let start = type_name.rfind('/').map_or(0, |i| i + 1);
    let mut end = type_name.len();
    while let Some(i) = type_name[start..end].rfind('_') {
        end = start + i;
        out.push(&type_name[..end]);
    }
    out
}

/// Finds the descriptions of types in interface texts given by `sources` (interface
/// name `pkg/kind/Name` → text), each file parsed once.
struct Resolver<'a, F: Fn(&str) -> Option<&'a str>> {
    sources: F,
    types: HashMap<String, IndividualTypeDescription>,
    parsed: Vec<String>,
}

impl<'a, F: Fn(&str) -> Option<&'a str>> Resolver<'a, F> {
    fn get(
        &mut self,
        type_name: &str,
        referenced_by: Option<&str>,
    ) -> Result<IndividualTypeDescription, TypeHashError> {
        if let Some(t) = self.types.get(type_name) {
            return Ok(t.clone());
        }
        let parts: Vec<&str> = type_name.split('/').collect();
        if parts.len() != 3 || parts.iter().any(|p| p.is_empty()) {
            return Err(TypeHashError::BadName(type_name.to_string()));
        }
        for interface in candidate_interfaces(type_name) {
            if self.parsed.iter().any(|p| p == interface) {
                continue;
            }
            let Some(text) = (self.sources)(interface) else {
                continue;
            };
            self.parsed.push(interface.to_string());
            for t in interface_types(interface, text)? {
                self.types.entry(t.type_name.clone()).or_insert(t);
            }
            if let Some(t) = self.types.get(type_name) {
                return Ok(t.clone());
            }
        }
        Err(TypeHashError::UnknownType {
            type_name: type_name.to_string(),
            referenced_by: referenced_by.map(str::to_string),
        })
    }
}

/// The full type description of `type_name` (`pkg/msg/Name`, `pkg/srv/Name`,
/// `pkg/srv/Name_Event`, `pkg/action/Name_FeedbackMessage`, ...), reading the interface
/// texts from `sources` (interface name `pkg/msg/Name`, `pkg/srv/Name`,
/// `pkg/action/Name` → its text).
pub fn type_description_with<'a>(
    type_name: &str,
    sources: impl Fn(&str) -> Option<&'a str>,
) -> Result<TypeDescription, TypeHashError> {
    let mut resolver = Resolver {
        sources,
        types: HashMap::new(),
        parsed: Vec::new(),
    };
    let top = resolver.get(type_name, None)?;
    let mut referenced: BTreeMap<String, IndividualTypeDescription> = BTreeMap::new();
    let mut queue: Vec<(String, String)> = nested_names(&top);
    while let Some((name, by)) = queue.pop() {
        if referenced.contains_key(&name) {
            continue;
        }
        let t = resolver.get(&name, Some(&by))?;
        queue.extend(nested_names(&t));
        referenced.insert(name, t);
    }
    Ok(TypeDescription {
        type_description: top,
        referenced_type_descriptions: referenced.into_values().collect(),
    })
}

/// (nested type, the type using it) of each nested field of `t`.
fn nested_names(t: &IndividualTypeDescription) -> Vec<(String, String)> {
    t.fields
        .iter()
        .filter(|f| !f.field_type.nested_type_name.is_empty())
        .map(|f| (f.field_type.nested_type_name.clone(), t.type_name.clone()))
        .collect()
}

/// The full type description of a type of this crate (see [`type_description_with`]).
pub fn type_description(type_name: &str) -> Result<TypeDescription, TypeHashError> {
    type_description_with(type_name, definition::interface_text)
}

/// The RIHS01 hash of a type of this crate, e.g. `RIHS01_df668c74…` for
/// `std_msgs/msg/String`.
pub fn type_hash(type_name: &str) -> Result<String, TypeHashError> {
    type_description(type_name).map(|d| d.rihs01())
}

/// Every type the interface files of this crate define (messages, services with their
/// request, response and event messages, actions with all their derived types), sorted.
/// (A text that did not parse would be left out; a test holds every text to parse.)
pub fn type_names() -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for interface in definition::source_names() {
        let text = definition::interface_text(interface).unwrap_or_default();
        if let Ok(types) = interface_types(interface, text) {
            names.extend(types.into_iter().map(|t| t.type_name));
        }
    }
    names.sort();
    names.dedup();
    names
}

/// `(type name, RIHS01 hash)` of every type of [`type_names`].
pub fn all_type_hashes() -> Result<Vec<(String, String)>, TypeHashError> {
    type_names()
        .into_iter()
        .map(|n| type_hash(&n).map(|h| (n, h)))
        .collect()
}

// ------------------------------------------------------------------ canonical JSON

/// A JSON string literal as Python's `json.dumps(..., ensure_ascii=True)` writes it.
fn push_json_string(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{8}' => out.push_str("\\b"),
            '\u{c}' => out.push_str("\\f"),
            ' '..='~' => out.push(c),
            _ => {
                let mut units = [0u16; 2];
                for unit in c.encode_utf16(&mut units) {
                    out.push_str(&format!("\\u{unit:04x}"));
                }
            }
        }
    }
    out.push('"');
}

impl IndividualTypeDescription {
    fn push_json(&self, out: &mut String) {
        out.push_str("{\"type_name\": ");
        push_json_string(out, &self.type_name);
        out.push_str(", \"fields\": [");
        for (i, f) in self.fields.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            out.push_str("{\"name\": ");
            push_json_string(out, &f.name);
            let t = &f.field_type;
            out.push_str(&format!(
                ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \
                 \"nested_type_name\": ",
                t.type_id, t.capacity, t.string_capacity
            ));
            push_json_string(out, &t.nested_type_name);
            out.push_str("}}");
        }
        out.push_str("]}");
    }
}

impl TypeDescription {
    /// The canonical JSON text the hash is taken of (see the module docs).
    pub fn hashable_json(&self) -> String {
        let mut out = String::from("{\"type_description\": ");
        self.type_description.push_json(&mut out);
        out.push_str(", \"referenced_type_descriptions\": [");
        for (i, t) in self.referenced_type_descriptions.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            t.push_json(&mut out);
        }
        out.push_str("]}");
        out
    }

    /// `RIHS01_` and the SHA-256 of [`Self::hashable_json`] in lowercase hex.
    pub fn rihs01(&self) -> String {
        let digest = Sha256::digest(self.hashable_json().as_bytes());
        let mut out = String::with_capacity(RIHS01_PREFIX.len() + 64);
        out.push_str(RIHS01_PREFIX);
        for b in digest {
            out.push_str(&format!("{b:02x}"));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_interfaces_cut_parts_from_the_right() {
        assert_eq!(
            candidate_interfaces("p/action/A_SendGoal_Request"),
            vec![
                "p/action/A_SendGoal_Request",
                "p/action/A_SendGoal",
                "p/action/A"
            ]
        );
        assert_eq!(candidate_interfaces("p_q/msg/A"), vec!["p_q/msg/A"]);
    }

    #[test]
    fn every_text_of_the_crate_parses() {
        for interface in definition::source_names() {
            let text = definition::interface_text(interface).unwrap();
            let types =
                interface_types(interface, text).unwrap_or_else(|e| panic!("{interface}: {e}"));
            let expected = match definition::kind_of(interface) {
                "msg" => 1,
                "srv" => 4,
                _ => 13,
            };
            assert_eq!(types.len(), expected, "{interface}");
        }
        assert_eq!(type_names().len(), 79);
    }

    #[test]
    fn json_strings_escape_as_python_does() {
        let mut s = String::new();
        push_json_string(&mut s, "a\"b\\c\nö\u{1F600}");
        assert_eq!(s, "\"a\\\"b\\\\c\\n\\u00f6\\ud83d\\ude00\"");
    }
}
