//! Declared, typed and validated parameters: what the ROS 2 parameter services
//! (list/get/set/describe) expose.

use std::collections::BTreeMap;
use std::fmt;

use crate::args::check_parameter_name;
use crate::file::ParamError;
use crate::value::{ParamValue, ParameterType};

/// `rcl_interfaces/msg/FloatingPointRange`: `from..=to`, and if `step > 0`, only
/// `from + k * step` (or `to`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloatRange {
    /// Lowest allowed value.
    pub from: f64,
    /// Highest allowed value.
    pub to: f64,
    /// 0 for any value in the range.
    pub step: f64,
}

/// `rcl_interfaces/msg/IntegerRange`: `from..=to`, and if `step > 0`, only
/// `from + k * step` (or `to`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IntegerRange {
    /// Lowest allowed value.
    pub from: i64,
    /// Highest allowed value.
    pub to: i64,
    /// 0 for any value in the range.
    pub step: u64,
}

/// The range constraint of a declaration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParameterRange {
    /// For `Double` and `DoubleArray` parameters (checked element-wise).
    Float(FloatRange),
    /// For `Integer` and `IntegerArray` parameters (checked element-wise).
    Integer(IntegerRange),
}

/// `rcl_interfaces/msg/ParameterDescriptor`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterDescriptor {
    /// Parameter name.
    pub name: String,
    /// Declared type (`NotSet` for an undeclared name).
    pub type_: ParameterType,
    /// Human-readable description.
    pub description: String,
    /// Free-text constraints beyond the range.
    pub additional_constraints: String,
    /// Cannot be changed after start-up.
    pub read_only: bool,
    /// Always `false`: types are fixed at declaration.
    pub dynamic_typing: bool,
    /// At most one of the two ranges is set.
    pub floating_point_range: Option<FloatRange>,
    /// At most one of the two ranges is set.
    pub integer_range: Option<IntegerRange>,
}

/// `rcl_interfaces/msg/SetParametersResult`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SetParametersResult {
    /// Whether the value was accepted.
    pub successful: bool,
    /// Why not, when rejected (empty on success).
    pub reason: String,
}

impl From<Result<(), SetRejected>> for SetParametersResult {
    fn from(result: Result<(), SetRejected>) -> Self {
        match result {
            Ok(()) => SetParametersResult {
                successful: true,
                reason: String::new(),
            },
            Err(e) => SetParametersResult {
                successful: false,
                reason: e.reason,
            },
        }
    }
}

/// `rcl_interfaces/srv/ListParameters` response.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ListParametersResult {
    /// Matching parameter names.
    pub names: Vec<String>,
    /// Distinct prefixes (name up to its last `.`) of the matching names.
    pub prefixes: Vec<String>,
}

/// A parameter a node declares: name, type (that of `default`), description,
/// read-only flag and optional range. Build with [`ParameterDeclaration::new`] and
/// the chained setters.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterDeclaration {
    /// Dotted name.
    pub name: String,
    /// Default value; its kind is the parameter's type.
    pub default: ParamValue,
    /// Human-readable description.
    pub description: String,
    /// Free-text constraints shown by `ros2 param describe`.
    pub additional_constraints: String,
    /// Cannot change at run time (overrides at start-up still apply).
    pub read_only: bool,
    /// Optional range.
    pub range: Option<ParameterRange>,
}

impl ParameterDeclaration {
    /// A writable parameter without range or description.
    pub fn new(name: impl Into<String>, default: impl Into<ParamValue>) -> Self {
        ParameterDeclaration {
            name: name.into(),
            default: default.into(),
            description: String::new(),
            additional_constraints: String::new(),
            read_only: false,
            range: None,
        }
    }

    /// Sets the description.
    pub fn description(mut self, text: impl Into<String>) -> Self {
        self.description = text.into();
        self
    }

    /// Sets the additional-constraints text.
    pub fn constraints(mut self, text: impl Into<String>) -> Self {
        self.additional_constraints = text.into();
        self
    }

    /// Marks the parameter read-only (cannot be changed while running).
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }

    /// Adds a floating-point range (for `Double` / `DoubleArray`).
    pub fn float_range(mut self, from: f64, to: f64, step: f64) -> Self {
        self.range = Some(ParameterRange::Float(FloatRange { from, to, step }));
        self
    }

    /// Adds an integer range (for `Integer` / `IntegerArray`).
    pub fn integer_range(mut self, from: i64, to: i64, step: u64) -> Self {
        self.range = Some(ParameterRange::Integer(IntegerRange { from, to, step }));
        self
    }

    /// The declared type.
    pub fn parameter_type(&self) -> ParameterType {
        self.default.parameter_type()
    }

    /// The `rcl_interfaces` descriptor of this declaration.
    pub fn descriptor(&self) -> ParameterDescriptor {
        let (floating_point_range, integer_range) = match self.range {
            Some(ParameterRange::Float(r)) => (Some(r), None),
            Some(ParameterRange::Integer(r)) => (None, Some(r)),
            None => (None, None),
        };
        ParameterDescriptor {
            name: self.name.clone(),
            type_: self.parameter_type(),
            description: self.description.clone(),
            additional_constraints: self.additional_constraints.clone(),
            read_only: self.read_only,
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        }
    }
}

/// Why a value was not accepted. Displays as its reason (one line).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SetRejected {
    /// What is wrong, naming the parameter.
    pub reason: String,
}

impl fmt::Display for SetRejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&crate::one_line(&self.reason))
    }
}

impl std::error::Error for SetRejected {}

/// Why a declaration is invalid (bad name, duplicate, range not fitting the type,
/// default outside its own range). Displays as one line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeclarationError {
    /// Parameter name.
    pub name: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for DeclarationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cannot declare parameter '{}': {}",
            crate::one_line(&self.name),
            crate::one_line(&self.reason)
        )
    }
}

impl std::error::Error for DeclarationError {}

#[derive(Debug, Clone, PartialEq)]
struct Slot {
    declaration: ParameterDeclaration,
    value: ParamValue,
}

/// Declarations plus current values of one node's parameters.
///
/// Type rule, as rclcpp's: a value must have the declared type exactly. An `Integer`
/// for a `Double` parameter (`gravity: 10`, `-p gravity:=10`, `ros2 param set /node
/// gravity 10`) is refused ("parameter 'gravity' has invalid type: expected [double] got
/// [integer]", rclcpp's `InvalidParameterTypeException` text), as is an `IntegerArray`
/// for a `DoubleArray`; write `10.0`. Nothing converts. Doubles must be finite.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParameterStore {
    slots: BTreeMap<String, Slot>,
}

fn approx_equal(a: f64, b: f64) -> bool {
    // rclcpp's tolerance: 100 ulp relative, or below the smallest normal number.
    let diff = (a - b).abs();
    diff <= f64::EPSILON * (a + b).abs() * 100.0 || diff < f64::MIN_POSITIVE
}

fn check_float_range(name: &str, v: f64, r: &FloatRange) -> Result<(), String> {
    if approx_equal(v, r.from) || approx_equal(v, r.to) {
        return Ok(());
    }
    if v < r.from || v > r.to {
        return Err(format!(
            "parameter '{name}': value {v:?} is out of range [{:?}, {:?}]",
            r.from, r.to
        ));
    }
    if r.step > 0.0 {
        let steps = ((v - r.from) / r.step).round();
        if !approx_equal(v, r.from + steps * r.step) {
            return Err(format!(
                "parameter '{name}': value {v:?} is not {:?} plus a multiple of the step {:?}",
                r.from, r.step
            ));
        }
    }
    Ok(())
}

fn check_integer_range(name: &str, v: i64, r: &IntegerRange) -> Result<(), String> {
    if v < r.from || v > r.to {
        return Err(format!(
            "parameter '{name}': value {v} is out of range [{}, {}]",
            r.from, r.to
        ));
    }
    if r.step > 0 && v != r.to {
        let offset = i128::from(v) - i128::from(r.from);
        if offset % i128::from(r.step) != 0 {
            return Err(format!(
                "parameter '{name}': value {v} is not {} plus a multiple of the step {}",
                r.from, r.step
            ));
        }
    }
    Ok(())
}

/// Converts `value` to the declared type and checks it; `Err` holds the reason.
fn validate(declaration: &ParameterDeclaration, value: &ParamValue) -> Result<ParamValue, String> {
    let name = &declaration.name;
    let declared = declaration.parameter_type();
    let value = match (declared, value) {
        (declared, value) if declared == value.parameter_type() => value.clone(),
        (declared, value) => {
            let hint = match (declared, value) {
                (ParameterType::String, ParamValue::Bool(_)) => {
                    " (unquoted y/n/yes/no/on/off/true/false are booleans in ROS 2; quote the text)"
                }
                (ParameterType::String, ParamValue::Integer(_) | ParamValue::Double(_)) => {
                    " (quote it to make it text)"
                }
                (ParameterType::Integer, ParamValue::Double(_)) => {
                    " (write it without a decimal point)"
                }
                (ParameterType::Double, ParamValue::Integer(_))
                | (ParameterType::DoubleArray, ParamValue::IntegerArray(_)) => {
                    " (write it with a decimal point, e.g. 10.0)"
                }
                _ => "",
            };
            return Err(format!(
                "parameter '{name}' has invalid type: expected [{declared}] got [{}] {value}{hint}",
                value.type_name()
            ));
        }
    };
    if !value.is_finite() {
        return Err(format!(
            "parameter '{name}': NaN and infinity are not accepted"
        ));
    }
    match (&declaration.range, &value) {
        (Some(ParameterRange::Float(r)), ParamValue::Double(v)) => check_float_range(name, *v, r)?,
        (Some(ParameterRange::Float(r)), ParamValue::DoubleArray(items)) => {
            for v in items {
                check_float_range(name, *v, r)?;
            }
        }
        (Some(ParameterRange::Integer(r)), ParamValue::Integer(v)) => {
            check_integer_range(name, *v, r)?
        }
        (Some(ParameterRange::Integer(r)), ParamValue::IntegerArray(items)) => {
            for v in items {
                check_integer_range(name, *v, r)?;
            }
        }
        _ => {}
    }
    Ok(value)
}

impl ParameterStore {
    /// An empty store.
    pub fn new() -> ParameterStore {
        ParameterStore::default()
    }

    /// Declares a parameter with its default as current value.
    pub fn declare(&mut self, declaration: ParameterDeclaration) -> Result<(), DeclarationError> {
        let fail = |reason: String| DeclarationError {
            name: declaration.name.clone(),
            reason,
        };
        check_parameter_name(&declaration.name).map_err(fail)?;
        if self.slots.contains_key(&declaration.name) {
            return Err(fail("already declared".to_owned()));
        }
        let declared = declaration.parameter_type();
        match (&declaration.range, declared) {
            (None, _) => {}
            (
                Some(ParameterRange::Float(r)),
                ParameterType::Double | ParameterType::DoubleArray,
            ) => {
                if !(r.from.is_finite() && r.to.is_finite() && r.step.is_finite())
                    || r.from > r.to
                    || r.step < 0.0
                {
                    return Err(fail(format!(
                        "invalid range [{:?}, {:?}] step {:?} (need finite from <= to, step >= 0)",
                        r.from, r.to, r.step
                    )));
                }
            }
            (
                Some(ParameterRange::Integer(r)),
                ParameterType::Integer | ParameterType::IntegerArray,
            ) => {
                if r.from > r.to {
                    return Err(fail(format!(
                        "invalid range [{}, {}] (need from <= to)",
                        r.from, r.to
                    )));
                }
            }
            (Some(_), declared) => {
                return Err(fail(format!(
                    "a range of this kind does not apply to a {declared} parameter"
                )))
            }
        }
        let value = validate(&declaration, &declaration.default)
            .map_err(|e| fail(format!("invalid default: {e}")))?;
        self.slots
            .insert(declaration.name.clone(), Slot { declaration, value });
        Ok(())
    }

    /// Declares several parameters, stopping at the first invalid one.
    pub fn declare_all(
        &mut self,
        declarations: impl IntoIterator<Item = ParameterDeclaration>,
    ) -> Result<(), DeclarationError> {
        declarations.into_iter().try_for_each(|d| self.declare(d))
    }

    /// Is `name` declared?
    pub fn is_declared(&self, name: &str) -> bool {
        self.slots.contains_key(name)
    }

    /// Current value.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.slots.get(name).map(|s| &s.value)
    }

    /// Current value of a `Double` (or `Integer`) parameter.
    pub fn get_f64(&self, name: &str) -> Option<f64> {
        self.get(name).and_then(ParamValue::as_f64)
    }

    /// Current value of an `Integer` parameter.
    pub fn get_i64(&self, name: &str) -> Option<i64> {
        self.get(name).and_then(ParamValue::as_i64)
    }

    /// Current value of a `Bool` parameter.
    pub fn get_bool(&self, name: &str) -> Option<bool> {
        self.get(name).and_then(ParamValue::as_bool)
    }

    /// Current value of a `String` parameter.
    pub fn get_str(&self, name: &str) -> Option<&str> {
        self.get(name).and_then(ParamValue::as_str)
    }

    /// The declaration of `name`.
    pub fn declaration(&self, name: &str) -> Option<&ParameterDeclaration> {
        self.slots.get(name).map(|s| &s.declaration)
    }

    /// `describe_parameters`: descriptors in request order; an undeclared name gets
    /// a descriptor of type `NotSet`.
    pub fn describe(&self, names: &[&str]) -> Vec<ParameterDescriptor> {
        names
            .iter()
            .map(|name| match self.slots.get(*name) {
                Some(slot) => slot.declaration.descriptor(),
                None => ParameterDescriptor {
                    name: (*name).to_owned(),
                    type_: ParameterType::NotSet,
                    description: String::new(),
                    additional_constraints: String::new(),
                    read_only: false,
                    dynamic_typing: false,
                    floating_point_range: None,
                    integer_range: None,
                },
            })
            .collect()
    }

    /// `get_parameter_types`: `NotSet` for undeclared names.
    pub fn types(&self, names: &[&str]) -> Vec<ParameterType> {
        names
            .iter()
            .map(|n| {
                self.slots
                    .get(*n)
                    .map_or(ParameterType::NotSet, |s| s.value.parameter_type())
            })
            .collect()
    }

    /// All declared names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.slots.keys().map(String::as_str)
    }

    /// All current values, by name.
    pub fn values(&self) -> BTreeMap<String, ParamValue> {
        self.slots
            .iter()
            .map(|(k, s)| (k.clone(), s.value.clone()))
            .collect()
    }

    /// `list_parameters` with rclcpp's semantics: no prefixes lists everything
    /// (limited to names with fewer than `depth` dots unless `depth == 0`, which
    /// means unlimited); otherwise names equal to a prefix or below `prefix.`
    /// (with fewer than `depth` dots after `prefix.`: depth 1 lists direct children).
    pub fn list(&self, prefixes: &[&str], depth: u64) -> ListParametersResult {
        let dots = |s: &str| s.matches('.').count() as u64;
        let mut result = ListParametersResult::default();
        for name in self.slots.keys() {
            let get_all = prefixes.is_empty() && (depth == 0 || dots(name) < depth);
            let prefix_match = prefixes.iter().any(|prefix| {
                name == prefix
                    || name
                        .strip_prefix(prefix)
                        .and_then(|rest| rest.strip_prefix('.'))
                        .is_some_and(|rest| depth == 0 || dots(rest) < depth)
            });
            if get_all || prefix_match {
                result.names.push(name.clone());
                if let Some((prefix, _)) = name.rsplit_once('.') {
                    if !result.prefixes.iter().any(|p| p == prefix) {
                        result.prefixes.push(prefix.to_owned());
                    }
                }
            }
        }
        result
    }

    /// Sets a parameter at run time: it must be declared, not read-only, of the
    /// declared type (see the type-level docs) and within its range.
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<(), SetRejected> {
        let checked = self.check_set(name, &value)?;
        if let Some(slot) = self.slots.get_mut(name) {
            slot.value = checked;
        }
        Ok(())
    }

    fn check_set(&self, name: &str, value: &ParamValue) -> Result<ParamValue, SetRejected> {
        let slot = self.slots.get(name).ok_or_else(|| SetRejected {
            reason: format!("parameter '{name}' is not declared"),
        })?;
        if slot.declaration.read_only {
            return Err(SetRejected {
                reason: format!(
                    "parameter '{name}' is read-only: it cannot be changed while running"
                ),
            });
        }
        validate(&slot.declaration, value).map_err(|reason| SetRejected { reason })
    }

    /// `set_parameters`: each assignment independently, one result per assignment.
    pub fn set_parameters(
        &mut self,
        assignments: &[(String, ParamValue)],
    ) -> Vec<SetParametersResult> {
        assignments
            .iter()
            .map(|(name, value)| self.set(name, value.clone()).into())
            .collect()
    }

    /// `set_parameters_atomically`: all assignments or none.
    pub fn set_parameters_atomically(
        &mut self,
        assignments: &[(String, ParamValue)],
    ) -> SetParametersResult {
        let mut checked = Vec::with_capacity(assignments.len());
        for (name, value) in assignments {
            match self.check_set(name, value) {
                Ok(v) => checked.push((name, v)),
                Err(e) => return Err(e).into(),
            }
        }
        for (name, value) in checked {
            if let Some(slot) = self.slots.get_mut(name.as_str()) {
                slot.value = value;
            }
        }
        Ok(()).into()
    }

    /// Applies start-up overrides (from a parameter file or the command line; read-only
    /// parameters may be overridden here). All are checked before any is applied.
    /// Errors name `source`, the key and the reason: an undeclared name
    /// ("unknown parameter 'x' in file F"), a wrong type or an out-of-range value.
    pub fn apply_overrides(
        &mut self,
        overrides: &BTreeMap<String, ParamValue>,
        source: &str,
    ) -> Result<(), ParamError> {
        let list: Vec<Override<'_>> = overrides
            .iter()
            .map(|(name, value)| Override {
                name,
                value,
                line: None,
                ignore_if_undeclared: false,
            })
            .collect();
        self.apply_override_list(&list, source)
    }

    pub(crate) fn apply_override_list(
        &mut self,
        overrides: &[Override<'_>],
        source: &str,
    ) -> Result<(), ParamError> {
        let mut checked = Vec::with_capacity(overrides.len());
        for o in overrides {
            let Some(slot) = self.slots.get(o.name) else {
                if o.ignore_if_undeclared {
                    continue;
                }
                let mut known: Vec<&str> = self.slots.keys().map(String::as_str).collect();
                known.retain(|k| k.split('.').next_back() == o.name.split('.').next_back());
                let hint = match known.as_slice() {
                    [] => String::new(),
                    some => format!(" (did you mean '{}'?)", some.join("', '")),
                };
                return Err(ParamError::new(
                    source,
                    o.line,
                    o.name,
                    format!("unknown parameter '{}' in {source}{hint}", o.name),
                ));
            };
            let value = validate(&slot.declaration, o.value)
                .map_err(|reason| ParamError::new(source, o.line, o.name, reason))?;
            checked.push((o.name, value));
        }
        for (name, value) in checked {
            if let Some(slot) = self.slots.get_mut(name) {
                slot.value = value;
            }
        }
        Ok(())
    }
}

/// One override to apply, with its line when known.
pub(crate) struct Override<'a> {
    pub(crate) name: &'a str,
    pub(crate) value: &'a ParamValue,
    pub(crate) line: Option<usize>,
    pub(crate) ignore_if_undeclared: bool,
}
