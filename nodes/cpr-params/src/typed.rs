//! Typed parameter structs: each default in one place, the ROS parameter declarations
//! (names, types, ranges, read-only flags, descriptions) derived from it, and run-time
//! changes applied through it.
//!
//! ```
//! cpr_params::parameters! {
//!     /// The example node's parameters.
//!     pub struct ExampleParams {
//!         /// proportional gain (1/s²)
//!         kp: f64 = 625.0 => [range(0.0, 1e7)];
//!         /// control rate (Hz)
//!         rate_hz: f64 = 1000.0 => [range(10.0, 20000.0), read_only];
//!         /// use the observer
//!         observer: bool = true;
//!     }
//! }
//! use cpr_params::{ParamValue, Parameters};
//! let declared = ExampleParams::declarations();
//! assert_eq!(declared[0].name, "kp");
//! assert_eq!(declared[0].description, "proportional gain (1/s²)");
//! assert!(declared[1].read_only);
//! let mut p = ExampleParams::default();
//! assert_eq!(p.apply("kp", &ParamValue::Double(100.0)), Ok(true));
//! assert_eq!(p.kp, 100.0);
//! assert_eq!(p.apply("other", &ParamValue::Double(1.0)), Ok(false));
//! ```
//!
//! The field name is the parameter name. Options after `=>`: `range(from, to)` (a float
//! range, step 0), `range(from, to, step)`, `integer_range(from, to)` and `read_only`. The
//! doc comment is the description `ros2 param describe` shows.

use crate::store::ParameterDeclaration;
use crate::value::ParamValue;

/// A Rust type a parameter can have, and its conversion from and to [`ParamValue`].
pub trait ParamType: Sized + Clone {
    /// The ROS type name in messages (`double`, `string_array`, ...).
    const TYPE_NAME: &'static str;
    /// The value as a parameter value.
    fn to_value(&self) -> ParamValue;
    /// `None` when the value has another type.
    fn from_value(value: &ParamValue) -> Option<Self>;
}

impl ParamType for f64 {
    const TYPE_NAME: &'static str = "double";
    fn to_value(&self) -> ParamValue {
        ParamValue::Double(*self)
    }
    /// A `Double` only: an `Integer` is refused, as rclcpp refuses it for a double.
    fn from_value(value: &ParamValue) -> Option<Self> {
        match value {
            ParamValue::Double(v) => Some(*v),
            _ => None,
        }
    }
}

impl ParamType for i64 {
    const TYPE_NAME: &'static str = "integer";
    fn to_value(&self) -> ParamValue {
        ParamValue::Integer(*self)
    }
    fn from_value(value: &ParamValue) -> Option<Self> {
        value.as_i64()
    }
}

impl ParamType for bool {
    const TYPE_NAME: &'static str = "bool";
    fn to_value(&self) -> ParamValue {
        ParamValue::Bool(*self)
    }
    fn from_value(value: &ParamValue) -> Option<Self> {
        value.as_bool()
    }
}

impl ParamType for String {
    const TYPE_NAME: &'static str = "string";
    fn to_value(&self) -> ParamValue {
        ParamValue::String(self.clone())
    }
    fn from_value(value: &ParamValue) -> Option<Self> {
        value.as_str().map(str::to_string)
    }
}

impl ParamType for Vec<f64> {
    const TYPE_NAME: &'static str = "double_array";
    fn to_value(&self) -> ParamValue {
        ParamValue::DoubleArray(self.clone())
    }
    /// A `DoubleArray` only (an `IntegerArray` is refused, as rclcpp does).
    fn from_value(value: &ParamValue) -> Option<Self> {
        match value {
            ParamValue::DoubleArray(v) => Some(v.clone()),
            _ => None,
        }
    }
}

impl ParamType for Vec<String> {
    const TYPE_NAME: &'static str = "string_array";
    fn to_value(&self) -> ParamValue {
        ParamValue::StringArray(self.clone())
    }
    fn from_value(value: &ParamValue) -> Option<Self> {
        match value {
            ParamValue::StringArray(v) => Some(v.clone()),
            _ => None,
        }
    }
}

/// A struct of parameters (see the module docs and [`parameters!`](crate::parameters)).
pub trait Parameters: Sized + Default + Clone {
    /// The declarations, one per field, with the defaults of [`Default`].
    fn declarations() -> Vec<ParameterDeclaration>;
    /// The parameter names, in declaration order.
    fn names() -> &'static [&'static str];
    /// Values from a lookup (e.g. a node's parameter store); missing names keep their
    /// defaults. Err names the parameter whose value has the wrong type.
    fn from_lookup(get: &dyn Fn(&str) -> Option<ParamValue>) -> Result<Self, String>;
    /// A run-time change: Ok(true) when `name` is one of these parameters (now set),
    /// Ok(false) when it is not, Err for a value of the wrong type.
    fn apply(&mut self, name: &str, value: &ParamValue) -> Result<bool, String>;
}

/// The description from a field's doc-comment lines.
pub fn join_doc(lines: &[&str]) -> String {
    lines
        .iter()
        .map(|l| l.trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The value of `name` as `T`, or the error naming it.
pub fn typed_value<T: ParamType>(name: &str, value: &ParamValue) -> Result<T, String> {
    T::from_value(value).ok_or_else(|| {
        format!(
            "parameter '{name}' has invalid type: expected [{}] got [{}] {value}",
            T::TYPE_NAME,
            value.type_name()
        )
    })
}

/// Declares a struct of parameters; see the [module docs](crate::typed).
#[macro_export]
macro_rules! parameters {
    (
        $(#[$smeta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:expr])*
                $field:ident : $ty:ty = $default:expr $(=> [$($opt:tt)*])? ;
            )*
        }
    ) => {
        $(#[$smeta])*
        #[derive(Debug, Clone, PartialEq)]
        $vis struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* }
            }
        }

        impl $crate::Parameters for $name {
            fn declarations() -> Vec<$crate::ParameterDeclaration> {
                let defaults = <$name as Default>::default();
                vec![ $( {
                    let declaration = $crate::ParameterDeclaration::new(
                        stringify!($field),
                        $crate::ParamType::to_value(&defaults.$field),
                    )
                    .description($crate::typed::join_doc(&[$($doc),*]));
                    $crate::parameters!(@options declaration $($($opt)*)?)
                } ),* ]
            }

            fn names() -> &'static [&'static str] {
                &[$(stringify!($field)),*]
            }

            fn from_lookup(
                get: &dyn Fn(&str) -> Option<$crate::ParamValue>,
            ) -> Result<Self, String> {
                let mut out = <$name as Default>::default();
                $(
                    if let Some(value) = get(stringify!($field)) {
                        out.$field = $crate::typed::typed_value(stringify!($field), &value)?;
                    }
                )*
                Ok(out)
            }

            fn apply(&mut self, name: &str, value: &$crate::ParamValue) -> Result<bool, String> {
                match name {
                    $(
                        stringify!($field) => {
                            self.$field = $crate::typed::typed_value(name, value)?;
                            Ok(true)
                        }
                    )*
                    _ => Ok(false),
                }
            }
        }
    };
    (@options $d:ident) => { $d };
    (@options $d:ident , $($rest:tt)*) => { $crate::parameters!(@options $d $($rest)*) };
    (@options $d:ident read_only $($rest:tt)*) => {{
        let $d = $d.read_only();
        $crate::parameters!(@options $d $($rest)*)
    }};
    (@options $d:ident range($from:expr, $to:expr) $($rest:tt)*) => {{
        let $d = $d.float_range($from, $to, 0.0);
        $crate::parameters!(@options $d $($rest)*)
    }};
    (@options $d:ident range($from:expr, $to:expr, $step:expr) $($rest:tt)*) => {{
        let $d = $d.float_range($from, $to, $step);
        $crate::parameters!(@options $d $($rest)*)
    }};
    (@options $d:ident integer_range($from:expr, $to:expr) $($rest:tt)*) => {{
        let $d = $d.integer_range($from, $to, 0);
        $crate::parameters!(@options $d $($rest)*)
    }};
}

#[cfg(test)]
mod tests {
    use crate::{ParamValue, ParameterRange, Parameters};

    crate::parameters! {
        /// Test parameters.
        pub struct Sample {
            /// gain
            /// (two lines)
            gain: f64 = 2.5 => [range(0.0, 10.0)];
            /// count
            count: i64 = 3 => [integer_range(1, 9), read_only];
            /// name
            label: String = "a".to_string();
            /// on
            on: bool = false;
            /// point
            point: Vec<f64> = vec![];
        }
    }

    #[test]
    fn declarations_follow_the_fields_with_their_defaults_ranges_and_docs() {
        let d = Sample::declarations();
        assert_eq!(Sample::names(), ["gain", "count", "label", "on", "point"]);
        assert_eq!(d[0].default, ParamValue::Double(2.5));
        assert_eq!(d[0].description, "gain (two lines)");
        assert!(matches!(d[0].range, Some(ParameterRange::Float(r)) if r.to == 10.0));
        assert!(d[1].read_only && !d[0].read_only);
        assert!(matches!(d[1].range, Some(ParameterRange::Integer(r)) if r.from == 1));
        assert_eq!(d[2].default, ParamValue::String("a".into()));
        assert_eq!(d[4].default, ParamValue::DoubleArray(vec![]));
    }

    #[test]
    fn values_are_read_and_changed_by_name_and_wrong_types_are_named() {
        let s = Sample::from_lookup(&|n| (n == "gain").then_some(ParamValue::Double(4.0))).unwrap();
        assert_eq!((s.gain, s.count), (4.0, 3));
        let e =
            Sample::from_lookup(&|n| (n == "on").then_some(ParamValue::Integer(1))).unwrap_err();
        assert!(
            e.contains("'on'") && e.contains("expected [bool] got [integer]"),
            "{e}"
        );
        // As rclcpp: an integer is not a double.
        let e =
            Sample::from_lookup(&|n| (n == "gain").then_some(ParamValue::Integer(4))).unwrap_err();
        assert_eq!(
            e,
            "parameter 'gain' has invalid type: expected [double] got [integer] 4"
        );
        let mut s = Sample::default();
        assert_eq!(s.apply("label", &ParamValue::String("b".into())), Ok(true));
        assert_eq!(s.label, "b");
        assert_eq!(s.apply("nope", &ParamValue::Bool(true)), Ok(false));
        assert!(s.apply("gain", &ParamValue::Bool(true)).is_err());
    }
}
