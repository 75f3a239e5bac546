//! Typed parameter values, mirroring `rcl_interfaces/msg/ParameterType`, and the
//! rules rcl uses to give a YAML scalar its type.

use std::fmt;

/// The kind of a parameter, with the numeric ids of `rcl_interfaces/msg/ParameterType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ParameterType {
    /// `PARAMETER_NOT_SET` (0): only used in descriptors of undeclared parameters.
    NotSet,
    /// `PARAMETER_BOOL` (1).
    Bool,
    /// `PARAMETER_INTEGER` (2).
    Integer,
    /// `PARAMETER_DOUBLE` (3).
    Double,
    /// `PARAMETER_STRING` (4).
    String,
    /// `PARAMETER_BYTE_ARRAY` (5).
    ByteArray,
    /// `PARAMETER_BOOL_ARRAY` (6).
    BoolArray,
    /// `PARAMETER_INTEGER_ARRAY` (7).
    IntegerArray,
    /// `PARAMETER_DOUBLE_ARRAY` (8).
    DoubleArray,
    /// `PARAMETER_STRING_ARRAY` (9).
    StringArray,
}

impl ParameterType {
    /// The numeric id used on the wire by `rcl_interfaces/msg/ParameterType`.
    pub fn id(self) -> u8 {
        match self {
            ParameterType::NotSet => 0,
            ParameterType::Bool => 1,
            ParameterType::Integer => 2,
            ParameterType::Double => 3,
            ParameterType::String => 4,
            ParameterType::ByteArray => 5,
            ParameterType::BoolArray => 6,
            ParameterType::IntegerArray => 7,
            ParameterType::DoubleArray => 8,
            ParameterType::StringArray => 9,
        }
    }

    /// The type for a wire id, `None` for an unknown id.
    pub fn from_id(id: u8) -> Option<ParameterType> {
        Some(match id {
            0 => ParameterType::NotSet,
            1 => ParameterType::Bool,
            2 => ParameterType::Integer,
            3 => ParameterType::Double,
            4 => ParameterType::String,
            5 => ParameterType::ByteArray,
            6 => ParameterType::BoolArray,
            7 => ParameterType::IntegerArray,
            8 => ParameterType::DoubleArray,
            9 => ParameterType::StringArray,
            _ => return None,
        })
    }

    /// Lower-case name used in messages (`"double"`, `"string_array"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ParameterType::NotSet => "not set",
            ParameterType::Bool => "bool",
            ParameterType::Integer => "integer",
            ParameterType::Double => "double",
            ParameterType::String => "string",
            ParameterType::ByteArray => "byte_array",
            ParameterType::BoolArray => "bool_array",
            ParameterType::IntegerArray => "integer_array",
            ParameterType::DoubleArray => "double_array",
            ParameterType::StringArray => "string_array",
        }
    }
}

impl fmt::Display for ParameterType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A parameter value of one of the ROS 2 parameter kinds.
///
/// Doubles held here are always finite when they come from this crate's parsers
/// or pass through [`crate::ParameterStore`]; see the crate documentation.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `true` / `false`.
    Bool(bool),
    /// 64-bit signed integer.
    Integer(i64),
    /// 64-bit float.
    Double(f64),
    /// UTF-8 text.
    String(String),
    /// Array of booleans.
    BoolArray(Vec<bool>),
    /// Array of integers.
    IntegerArray(Vec<i64>),
    /// Array of doubles.
    DoubleArray(Vec<f64>),
    /// Array of strings.
    StringArray(Vec<String>),
    /// Raw bytes (no YAML syntax produces these; only set programmatically).
    ByteArray(Vec<u8>),
}

impl ParamValue {
    /// The `rcl_interfaces` type of this value.
    pub fn parameter_type(&self) -> ParameterType {
        match self {
            ParamValue::Bool(_) => ParameterType::Bool,
            ParamValue::Integer(_) => ParameterType::Integer,
            ParamValue::Double(_) => ParameterType::Double,
            ParamValue::String(_) => ParameterType::String,
            ParamValue::BoolArray(_) => ParameterType::BoolArray,
            ParamValue::IntegerArray(_) => ParameterType::IntegerArray,
            ParamValue::DoubleArray(_) => ParameterType::DoubleArray,
            ParamValue::StringArray(_) => ParameterType::StringArray,
            ParamValue::ByteArray(_) => ParameterType::ByteArray,
        }
    }

    /// Lower-case type name for messages, e.g. `"double"` or `"string_array"`.
    pub fn type_name(&self) -> &'static str {
        self.parameter_type().name()
    }

    /// The value as `f64`: a `Double`, or an `Integer` converted (possibly rounded
    /// for magnitudes above 2^53).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Double(v) => Some(*v),
            ParamValue::Integer(v) => Some(*v as f64),
            _ => None,
        }
    }

    /// The value of an `Integer`.
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            ParamValue::Integer(v) => Some(*v),
            _ => None,
        }
    }

    /// The value of a `Bool`.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            ParamValue::Bool(v) => Some(*v),
            _ => None,
        }
    }

    /// The text of a `String`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            ParamValue::String(v) => Some(v),
            _ => None,
        }
    }

    /// A `DoubleArray`, or an `IntegerArray` converted element by element.
    pub fn as_f64_array(&self) -> Option<Vec<f64>> {
        match self {
            ParamValue::DoubleArray(v) => Some(v.clone()),
            ParamValue::IntegerArray(v) => Some(v.iter().map(|&i| i as f64).collect()),
            _ => None,
        }
    }

    /// The elements of an `IntegerArray`.
    pub fn as_i64_array(&self) -> Option<&[i64]> {
        match self {
            ParamValue::IntegerArray(v) => Some(v),
            _ => None,
        }
    }

    /// The elements of a `BoolArray`.
    pub fn as_bool_array(&self) -> Option<&[bool]> {
        match self {
            ParamValue::BoolArray(v) => Some(v),
            _ => None,
        }
    }

    /// The elements of a `StringArray`.
    pub fn as_string_array(&self) -> Option<&[String]> {
        match self {
            ParamValue::StringArray(v) => Some(v),
            _ => None,
        }
    }

    /// The bytes of a `ByteArray`.
    pub fn as_bytes(&self) -> Option<&[u8]> {
        match self {
            ParamValue::ByteArray(v) => Some(v),
            _ => None,
        }
    }

    /// `true` unless the value holds a NaN or infinite double.
    pub fn is_finite(&self) -> bool {
        match self {
            ParamValue::Double(v) => v.is_finite(),
            ParamValue::DoubleArray(v) => v.iter().all(|x| x.is_finite()),
            _ => true,
        }
    }
}

fn write_double(f: &mut fmt::Formatter<'_>, v: f64) -> fmt::Result {
    // `{:?}` always shows a decimal point or exponent, so the text reads back as a double.
    write!(f, "{v:?}")
}

fn write_list<T>(
    f: &mut fmt::Formatter<'_>,
    items: &[T],
    mut each: impl FnMut(&mut fmt::Formatter<'_>, &T) -> fmt::Result,
) -> fmt::Result {
    f.write_str("[")?;
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        each(f, item)?;
    }
    f.write_str("]")
}

/// YAML-like rendering that the `-p name:=value` parser reads back to the same value
/// (strings are double-quoted with escapes).
impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(v) => write!(f, "{v}"),
            ParamValue::Integer(v) => write!(f, "{v}"),
            ParamValue::Double(v) => write_double(f, *v),
            ParamValue::String(v) => write!(f, "{v:?}"),
            ParamValue::BoolArray(v) => write_list(f, v, |f, x| write!(f, "{x}")),
            ParamValue::IntegerArray(v) => write_list(f, v, |f, x| write!(f, "{x}")),
            ParamValue::DoubleArray(v) => write_list(f, v, |f, x| write_double(f, *x)),
            ParamValue::StringArray(v) => write_list(f, v, |f, x| write!(f, "{x:?}")),
            ParamValue::ByteArray(v) => write_list(f, v, |f, x| write!(f, "{x}")),
        }
    }
}

impl From<bool> for ParamValue {
    fn from(v: bool) -> Self {
        ParamValue::Bool(v)
    }
}
impl From<i64> for ParamValue {
    fn from(v: i64) -> Self {
        ParamValue::Integer(v)
    }
}
impl From<f64> for ParamValue {
    fn from(v: f64) -> Self {
        ParamValue::Double(v)
    }
}
impl From<&str> for ParamValue {
    fn from(v: &str) -> Self {
        ParamValue::String(v.to_owned())
    }
}
impl From<String> for ParamValue {
    fn from(v: String) -> Self {
        ParamValue::String(v)
    }
}
impl From<Vec<bool>> for ParamValue {
    fn from(v: Vec<bool>) -> Self {
        ParamValue::BoolArray(v)
    }
}
impl From<Vec<i64>> for ParamValue {
    fn from(v: Vec<i64>) -> Self {
        ParamValue::IntegerArray(v)
    }
}
impl From<Vec<f64>> for ParamValue {
    fn from(v: Vec<f64>) -> Self {
        ParamValue::DoubleArray(v)
    }
}
impl From<Vec<String>> for ParamValue {
    fn from(v: Vec<String>) -> Self {
        ParamValue::StringArray(v)
    }
}
impl From<Vec<u8>> for ParamValue {
    fn from(v: Vec<u8>) -> Self {
        ParamValue::ByteArray(v)
    }
}

const TRUE_WORDS: [&str; 11] = [
    "Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON",
];
const FALSE_WORDS: [&str; 11] = [
    "N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF",
];

/// Types an unquoted (plain) YAML scalar the way `rcl_yaml_param_parser` does:
/// the YAML 1.1 booleans (`y`, `yes`, `on`, `true`, ... in rcl's spellings),
/// then a C `strtol(.., 0)` integer (decimal, `0x` hex, leading-`0` octal), then a
/// decimal double, else a string.
///
/// Deviations from rcl, each an error instead of a silent surprise:
/// empty values and YAML nulls (`~`, `null`), integers outside 64 bits (rcl would
/// make them doubles), doubles that overflow, and NaN/infinity (`.nan`, `.inf`,
/// `inf`, `nan`): parameters here are physical quantities, so non-finite doubles
/// are rejected. Hexadecimal floats (`0x1p3`) are read as strings.
pub(crate) fn type_plain_scalar(text: &str) -> Result<ParamValue, String> {
    if text.is_empty() {
        return Err("no value (write \"\" for an empty string)".to_owned());
    }
    if matches!(text, "~" | "null" | "Null" | "NULL") {
        return Err(format!(
            "null ('{text}') is not a parameter value (quote it for a string)"
        ));
    }
    if TRUE_WORDS.contains(&text) {
        return Ok(ParamValue::Bool(true));
    }
    if FALSE_WORDS.contains(&text) {
        return Ok(ParamValue::Bool(false));
    }
    if let Some(result) = parse_c_integer(text) {
        return result.map(ParamValue::Integer);
    }
    if let Some(result) = parse_decimal_double(text) {
        return result.map(ParamValue::Double);
    }
    if is_non_finite_word(text) {
        return Err(format!(
            "'{text}' is not a finite number; NaN and infinity are not accepted (quote it for a string)"
        ));
    }
    Ok(ParamValue::String(text.to_owned()))
}

/// `Some(Ok)` for text `strtol(text, &end, 0)` consumes entirely, `Some(Err)` when it
/// would overflow 64 bits, `None` when it is not an integer.
fn parse_c_integer(text: &str) -> Option<Result<i64, String>> {
    let (negative, body) = match text.as_bytes().first() {
        Some(b'-') => (true, &text[1..]),
        Some(b'+') => (false, &text[1..]),
        _ => (false, text),
    };
    let (radix, digits) =
        if let Some(hex) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
            (16, hex)
        } else if body.len() > 1 && body.starts_with('0') {
            (8, &body[1..])
        } else {
            (10, body)
        };
    if digits.is_empty() || !digits.chars().all(|c| c.is_digit(radix)) {
        return None;
    }
    let too_big = || {
        Some(Err(format!(
            "integer '{text}' does not fit in 64 bits (range {}..={})",
            i64::MIN,
            i64::MAX
        )))
    };
    let Ok(magnitude) = u64::from_str_radix(digits, radix) else {
        return too_big();
    };
    let value = if negative {
        if magnitude > i64::MAX as u64 + 1 {
            return too_big();
        }
        (magnitude as i64).wrapping_neg()
    } else {
        match i64::try_from(magnitude) {
            Ok(v) => v,
            Err(_) => return too_big(),
        }
    };
    Some(Ok(value))
}

/// `Some` for a decimal floating-point literal (`1.0`, `.5`, `1e-3`, `-2.5E+4`).
fn parse_decimal_double(text: &str) -> Option<Result<f64, String>> {
    let bytes = text.as_bytes();
    let mut i = 0;
    if matches!(bytes.first(), Some(b'+' | b'-')) {
        i += 1;
    }
    let int_start = i;
    while i < bytes.len() && bytes[i].is_ascii_digit() {
        i += 1;
    }
    let int_digits = i - int_start;
    let mut frac_digits = 0;
    if i < bytes.len() && bytes[i] == b'.' {
        i += 1;
        let frac_start = i;
        while i < bytes.len() && bytes[i].is_ascii_digit() {
            i += 1;
        }
        frac_digits = i - frac_start;
    }
    if int_digits + frac_digits == 0 {
        return None;
    }
    if i < bytes.len() && matches!(bytes[i], b'e' | b'E') {
        i += 1;
        if i < bytes.len() && matches!(bytes[i], b'+' | b'-') {
            i += 1;
        }
        let exp_start = i;
        while i < bytes.len() && bytes[i].is_ascii_digit() {
            i += 1;
        }
        if i == exp_start {
            return None;
        }
    }
    if i != bytes.len() {
        return None;
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Some(Ok(v)),
        _ => Some(Err(format!(
            "number '{text}' is outside the range of a double"
        ))),
    }
}

/// The spellings C `strtod` and YAML use for NaN and infinity.
fn is_non_finite_word(text: &str) -> bool {
    let unsigned = text
        .strip_prefix('+')
        .or_else(|| text.strip_prefix('-'))
        .unwrap_or(text);
    let word = unsigned.strip_prefix('.').unwrap_or(unsigned);
    let lower = word.to_ascii_lowercase();
    lower == "inf"
        || lower == "infinity"
        || lower == "nan"
        || (lower.starts_with("nan(") && lower.ends_with(')'))
}

/// Builds a homogeneous array value from typed elements, or explains why not.
pub(crate) fn homogeneous_array(items: Vec<ParamValue>) -> Result<ParamValue, String> {
    let Some(first) = items.first() else {
        return Err("empty arrays are not supported (their element type is unknown)".to_owned());
    };
    let first_type = first.parameter_type();
    if let Some((index, other)) = items
        .iter()
        .enumerate()
        .find(|(_, v)| v.parameter_type() != first_type)
    {
        return Err(format!(
            "mixed types in array: element 0 is {} but element {index} ({other}) is {}; arrays must hold one type",
            first_type,
            other.type_name()
        ));
    }
    Ok(match first_type {
        ParameterType::Bool => {
            ParamValue::BoolArray(items.iter().filter_map(ParamValue::as_bool).collect())
        }
        ParameterType::Integer => {
            ParamValue::IntegerArray(items.iter().filter_map(ParamValue::as_i64).collect())
        }
        ParameterType::Double => {
            ParamValue::DoubleArray(items.iter().filter_map(ParamValue::as_f64).collect())
        }
        ParameterType::String => ParamValue::StringArray(
            items
                .into_iter()
                .filter_map(|v| match v {
                    ParamValue::String(s) => Some(s),
                    _ => None,
                })
                .collect(),
        ),
        other => {
            return Err(format!(
            "arrays of {other} are not supported; elements must be bool, integer, double or string"
        ))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rcl_scalar_typing() {
        assert_eq!(type_plain_scalar("true"), Ok(ParamValue::Bool(true)));
        assert_eq!(type_plain_scalar("Off"), Ok(ParamValue::Bool(false)));
        assert_eq!(type_plain_scalar("y"), Ok(ParamValue::Bool(true)));
        assert_eq!(type_plain_scalar("102"), Ok(ParamValue::Integer(102)));
        assert_eq!(type_plain_scalar("-7"), Ok(ParamValue::Integer(-7)));
        assert_eq!(type_plain_scalar("0x1F"), Ok(ParamValue::Integer(31)));
        assert_eq!(type_plain_scalar("010"), Ok(ParamValue::Integer(8)));
        assert_eq!(type_plain_scalar("089"), Ok(ParamValue::Double(89.0)));
        assert_eq!(type_plain_scalar("102.0"), Ok(ParamValue::Double(102.0)));
        assert_eq!(type_plain_scalar("1e-3"), Ok(ParamValue::Double(1e-3)));
        assert_eq!(type_plain_scalar(".5"), Ok(ParamValue::Double(0.5)));
        assert_eq!(type_plain_scalar("1."), Ok(ParamValue::Double(1.0)));
        assert_eq!(
            type_plain_scalar("hello"),
            Ok(ParamValue::String("hello".into()))
        );
        assert_eq!(type_plain_scalar("1e"), Ok(ParamValue::String("1e".into())));
        assert_eq!(
            type_plain_scalar("-9223372036854775808"),
            Ok(ParamValue::Integer(i64::MIN))
        );
    }

    #[test]
    fn rejected_scalars_say_why() {
        assert!(type_plain_scalar("").unwrap_err().contains("no value"));
        assert!(type_plain_scalar("~").unwrap_err().contains("null"));
        assert!(type_plain_scalar(".inf").unwrap_err().contains("finite"));
        assert!(type_plain_scalar("-.INF").unwrap_err().contains("finite"));
        assert!(type_plain_scalar("nan").unwrap_err().contains("finite"));
        assert!(type_plain_scalar("1e999").unwrap_err().contains("range"));
        assert!(type_plain_scalar("9223372036854775808")
            .unwrap_err()
            .contains("64 bits"));
    }

    #[test]
    fn arrays_must_be_homogeneous() {
        let ok = homogeneous_array(vec![ParamValue::Integer(1), ParamValue::Integer(2)]);
        assert_eq!(ok, Ok(ParamValue::IntegerArray(vec![1, 2])));
        let err =
            homogeneous_array(vec![ParamValue::Integer(1), ParamValue::Double(2.5)]).unwrap_err();
        assert!(err.contains("mixed types"), "{err}");
        assert!(err.contains("element 1"), "{err}");
        assert!(homogeneous_array(vec![]).unwrap_err().contains("empty"));
    }

    #[test]
    fn display_and_conversions() {
        assert_eq!(ParamValue::Double(1.0).to_string(), "1.0");
        assert_eq!(
            ParamValue::StringArray(vec!["a".into(), "b c".into()]).to_string(),
            "[\"a\", \"b c\"]"
        );
        assert_eq!(ParamValue::Integer(3).as_f64(), Some(3.0));
        assert_eq!(ParamValue::Bool(true).as_f64(), None);
        assert_eq!(ParamValue::Double(0.5).type_name(), "double");
        assert_eq!(ParameterType::StringArray.id(), 9);
        assert_eq!(ParameterType::from_id(3), Some(ParameterType::Double));
        assert_eq!(ParameterType::from_id(42), None);
    }
}
