//! Conversions between cpr-params' values and ros2-client's.

use cpr_params::ParamValue;
use ros2_client::ParameterValue;

pub fn to_ros_value(value: &ParamValue) -> ParameterValue {
    match value.clone() {
        ParamValue::Bool(v) => ParameterValue::Boolean(v),
        ParamValue::Integer(v) => ParameterValue::Integer(v),
        ParamValue::Double(v) => ParameterValue::Double(v),
        ParamValue::String(v) => ParameterValue::String(v),
        ParamValue::BoolArray(v) => ParameterValue::BooleanArray(v),
        ParamValue::IntegerArray(v) => ParameterValue::IntegerArray(v),
        ParamValue::DoubleArray(v) => ParameterValue::DoubleArray(v),
        ParamValue::StringArray(v) => ParameterValue::StringArray(v),
        ParamValue::ByteArray(v) => ParameterValue::ByteArray(v),
    }
}

/// `None` for `NotSet`, which a declared parameter can never take.
pub fn to_cpr_value(value: &ParameterValue) -> Option<ParamValue> {
    Some(match value.clone() {
        ParameterValue::NotSet => return None,
        ParameterValue::Boolean(v) => ParamValue::Bool(v),
        ParameterValue::Integer(v) => ParamValue::Integer(v),
        ParameterValue::Double(v) => ParamValue::Double(v),
        ParameterValue::String(v) => ParamValue::String(v),
        ParameterValue::BooleanArray(v) => ParamValue::BoolArray(v),
        ParameterValue::IntegerArray(v) => ParamValue::IntegerArray(v),
        ParameterValue::DoubleArray(v) => ParamValue::DoubleArray(v),
        ParameterValue::StringArray(v) => ParamValue::StringArray(v),
        ParameterValue::ByteArray(v) => ParamValue::ByteArray(v),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip() {
        let values = [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(0.25),
            ParamValue::String("30:2".into()),
            ParamValue::DoubleArray(vec![1.0, 2.0]),
            ParamValue::StringArray(vec!["a".into()]),
            ParamValue::ByteArray(vec![1, 2]),
            ParamValue::BoolArray(vec![false]),
            ParamValue::IntegerArray(vec![4]),
        ];
        for v in values {
            assert_eq!(to_cpr_value(&to_ros_value(&v)), Some(v));
        }
        assert_eq!(to_cpr_value(&ParameterValue::NotSet), None);
    }
}
