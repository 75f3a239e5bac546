//! Shared by `examples/urdf_cases.rs` and the tests: reachable configurations of a robot, the
//! world pose of every link composed along the URDF tree, and the JSON that
//! tests/support/urdf_check.py reads.
#![allow(dead_code)] // each includer uses a part

use cpr_description::{skeleton_at, Description, LinkPoses, MOVING_JOINT_NAMES};
use cpr_model::kinematics::inverse_kinematics;
use cpr_model::workspace::{is_reachable, workspace_bounds};
use nalgebra::{Isometry3, Vector3};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;

/// The pose in `cpr_base` of every link: the transforms of /tf_static and of `poses` chained
/// from each link up to the root through the parent names they carry.
pub fn world_poses(
    description: &Description,
    poses: &LinkPoses,
) -> BTreeMap<&'static str, Isometry3<f64>> {
    let mut parent_of = BTreeMap::new();
    for t in description
        .static_transforms()
        .iter()
        .chain(&poses.transforms)
    {
        assert!(
            parent_of
                .insert(t.child, (t.parent, t.isometry()))
                .is_none(),
            "link {} has two parents",
            t.child
        );
    }
    let mut world = BTreeMap::from([("cpr_base", Isometry3::identity())]);
    for &link in parent_of.keys() {
        let mut pose = Isometry3::identity();
        let mut at = link;
        let mut steps = 0;
        while let Some((parent, local)) = parent_of.get(at) {
            pose = local * pose;
            at = parent;
            steps += 1;
            assert!(steps <= parent_of.len(), "cycle through {link}");
        }
        assert_eq!(at, "cpr_base", "link {link} does not hang from cpr_base");
        world.insert(link, pose);
    }
    world
}

/// splitmix64: a few reproducible pseudo-random numbers without a dependency.
pub struct Random(u64);

impl Random {
    pub fn new(seed: u64) -> Random {
        Random(seed)
    }

    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Screw angles (rad) of `count` platform positions drawn uniformly from the reachable
/// workspace (both joint limits), preceded by home (θ = 0).
pub fn reachable_screw_angles(
    description: &Description,
    seed: u64,
    count: usize,
) -> Vec<Vector3<f64>> {
    let model = description.model();
    let bounds = workspace_bounds(model);
    let mut random = Random::new(seed);
    let mut angles = vec![Vector3::zeros()];
    while angles.len() < count + 1 {
        let f = Vector3::new(random.next(), random.next(), random.next());
        let p = bounds.min + (bounds.max - bounds.min).component_mul(&f);
        if is_reachable(model, &p) {
            let c = inverse_kinematics(model, &p).expect("reachable");
            angles.push(model.screw_angles(&c.nut_displacements));
        }
    }
    angles
}

fn triple(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// The JSON document for tests/support/urdf_check.py: the parameters the URDF must carry and,
/// per configuration, our joint values, our link poses and the model's points.
pub fn cases_json(description: &Description, screw_angles: &[Vector3<f64>]) -> Value {
    let model = description.model();
    let g = model.geometry();
    let d = &model.params.dynamics;
    let mut cases = Vec::new();
    for theta in screw_angles {
        let poses = description
            .link_poses(theta)
            .expect("reachable screw angles");
        let skeleton = skeleton_at(model, &poses.configuration);
        let mut joints = Map::new();
        for (name, value) in poses.joint_values {
            joints.insert(name.to_owned(), json!(value));
        }
        let mut links = Map::new();
        for (name, pose) in world_poses(description, &poses) {
            let q = pose.rotation.quaternion();
            links.insert(
                name.to_owned(),
                json!({
                    "position": triple(&pose.translation.vector),
                    "quaternion_xyzw": [q.i, q.j, q.k, q.w],
                }),
            );
        }
        cases.push(json!({
            "screw_angles": triple(theta),
            "joint_values": joints,
            "links": links,
            "platform": triple(&skeleton.platform),
            "nut_joints": skeleton.nut_joints.iter().map(triple).collect::<Vec<_>>(),
            "platform_joints": skeleton.platform_joints.iter().map(triple).collect::<Vec<_>>(),
        }));
    }
    json!({
        "parameters": {
            "leg_length": g.leg_length,
            "half_stroke": g.half_stroke,
            "ujoint_limit": g.ujoint_limit,
            "platform_mass": d.platform_mass,
            "nut_mass": d.nut_mass,
            "leg_mass": d.leg_mass,
            "home": triple(&model.home_position()),
        },
        "moving_joints": MOVING_JOINT_NAMES,
        "cases": cases,
    })
}
