//! Shared helpers of the model tests: sampling the reachable workspace.
#![allow(dead_code)]

use cpr_model::workspace::{is_reachable, workspace_bounds, WorkspaceBounds};
use cpr_model::RobotModel;
use nalgebra::Vector3;
use proptest::prelude::*;
use std::sync::OnceLock;

pub fn prototype() -> &'static RobotModel {
    static MODEL: OnceLock<RobotModel> = OnceLock::new();
    MODEL.get_or_init(RobotModel::prototype)
}

pub fn prototype_bounds() -> &'static WorkspaceBounds {
    static BOUNDS: OnceLock<WorkspaceBounds> = OnceLock::new();
    BOUNDS.get_or_init(|| workspace_bounds(prototype()))
}

/// Uniform points of the prototype's bounding box that are reachable under both limits.
pub fn reachable_point() -> impl Strategy<Value = Vector3<f64>> {
    let b = prototype_bounds();
    (b.min.x..b.max.x, b.min.y..b.max.y, b.min.z..b.max.z)
        .prop_map(|(x, y, z)| Vector3::new(x, y, z))
        .prop_filter("reachable", |p| is_reachable(prototype(), p))
}

/// A unit vector.
pub fn direction() -> impl Strategy<Value = Vector3<f64>> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
        .prop_filter("not tiny", |(x, y, z)| x * x + y * y + z * z > 0.01)
        .prop_map(|(x, y, z)| Vector3::new(x, y, z).normalize())
}
