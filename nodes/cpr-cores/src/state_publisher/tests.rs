use super::*;
use crate::messages::joint_state;
use cpr_description::skeleton;
use cpr_model::kinematics::inverse_kinematics;
use cpr_model::RobotModel;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::collections::HashMap;
use std::sync::OnceLock;

const METRE_TOLERANCE: f64 = 1e-9;

fn description() -> &'static Description {
    static D: OnceLock<Description> = OnceLock::new();
    D.get_or_init(|| Description::new(RobotModel::prototype()).unwrap())
}

fn publisher(frequency: f64) -> StatePublisher {
    StatePublisher::new(
        *description(),
        &StatePublisherParams {
            publish_frequency: frequency,
        },
    )
}

/// The screw angles that put the platform at `p` (IK, eq 1–2).
fn screw_angles_at(p: [f64; 3]) -> [f64; 3] {
    let model = description().model();
    let c = inverse_kinematics(model, &nalgebra::Vector3::from(p)).unwrap();
    model.screw_angles(&c.nut_displacements).into()
}

fn sample(stamp_ns: i64, theta: [f64; 3]) -> JointState {
    joint_state(Time::from_nanos(stamp_ns), &theta, &[0.0; 3], &[0.0; 3])
}

fn isometry(t: &TransformStamped) -> Isometry3<f64> {
    let v = t.transform.translation;
    let q = t.transform.rotation;
    Isometry3::from_parts(
        Translation3::new(v.x, v.y, v.z),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

/// Every frame's pose in `cpr_base`, composed as a tf2 listener does from /tf_static and /tf.
fn world_poses(messages: &[&TFMessage]) -> HashMap<String, Isometry3<f64>> {
    let edges: HashMap<&str, &TransformStamped> = messages
        .iter()
        .flat_map(|m| &m.transforms)
        .map(|t| (t.child_frame_id.as_str(), t))
        .collect();
    let mut out = HashMap::new();
    for child in edges.keys() {
        let mut pose = Isometry3::identity();
        let mut frame = *child;
        let mut hops = 0;
        while let Some(t) = edges.get(frame) {
            pose = isometry(t) * pose;
            frame = t.header.frame_id.as_str();
            hops += 1;
            assert!(hops <= edges.len(), "a loop in the tree at {child}");
        }
        assert_eq!(frame, "cpr_base", "{child} does not hang from cpr_base");
        out.insert(child.to_string(), pose);
    }
    out
}

#[test]
fn composed_transforms_put_the_platform_at_fk_and_each_leg_between_its_nut_and_platform_joint() {
    let d = description();
    let statics = static_tf_message(d, Time::new(1, 0));
    let leg_length = d.model().params.geometry.leg_length;
    let home = d.model().home_position();
    let positions = [
        [home.x, home.y, home.z],
        [0.01, -0.005, home.z - 0.02],
        [-0.008, 0.012, home.z + 0.015],
        [0.0, 0.0, home.z - 0.03],
    ];
    for p in positions {
        let theta = screw_angles_at(p);
        let mut node = publisher(50.0);
        let tf = node.joint_state(&sample(5, theta)).unwrap().unwrap();
        let world = world_poses(&[&statics, &tf]);
        let expected = skeleton(d.model(), &nalgebra::Vector3::from(theta)).unwrap();
        let platform = world["platform"].translation.vector;
        assert!(
            (platform - nalgebra::Vector3::from(p)).norm() < METRE_TOLERANCE,
            "platform at {platform:?}, IK target {p:?}"
        );
        assert!((platform - expected.platform).norm() < METRE_TOLERANCE);
        for i in 0..3 {
            let leg = world[&format!("leg_{}", i + 1)];
            let nut = world[&format!("nut_{}", i + 1)];
            let near = leg.translation.vector;
            let far = leg * nalgebra::Point3::new(leg_length, 0.0, 0.0);
            assert!((near - expected.nut_joints[i]).norm() < METRE_TOLERANCE);
            assert!((nut.translation.vector - expected.nut_joints[i]).norm() < METRE_TOLERANCE);
            assert!(
                (far.coords - expected.platform_joints[i]).norm() < METRE_TOLERANCE,
                "leg {} ends at {far:?}, B_i at {:?}",
                i + 1,
                expected.platform_joints[i]
            );
        }
    }
}

#[test]
fn every_urdf_link_but_the_root_has_one_transform_named_after_it() {
    let d = description();
    let urdf = d.urdf();
    let links: Vec<&str> = urdf
        .split("<link name=\"")
        .skip(1)
        .filter_map(|rest| rest.split('"').next())
        .collect();
    assert_eq!(links.len(), 16, "{links:?}");
    let statics = static_tf_message(d, Time::default());
    let tf = publisher(50.0)
        .joint_state(&sample(
            0,
            screw_angles_at([0.0, 0.0, d.model().home_position().z]),
        ))
        .unwrap()
        .unwrap();
    let mut children: Vec<&str> = statics
        .transforms
        .iter()
        .chain(&tf.transforms)
        .map(|t| t.child_frame_id.as_str())
        .collect();
    children.sort_unstable();
    let mut expected: Vec<&str> = links.into_iter().filter(|l| *l != "cpr_base").collect();
    expected.sort_unstable();
    assert_eq!(children, expected);
    // The moving ones: 3 nuts, 3 crosses, 3 legs, 2 slides, the platform.
    assert_eq!(tf.transforms.len(), 12);
    assert!(statics
        .transforms
        .iter()
        .all(|t| t.header.frame_id == "cpr_base" && t.child_frame_id.starts_with("rail_")));
}

#[test]
fn tf_carries_the_stamp_of_the_joint_state_it_was_computed_from() {
    let mut node = publisher(50.0);
    let stamp = Time::new(1_766_000_000, 123_456_789);
    let state = joint_state(stamp, &[0.0; 3], &[0.0; 3], &[0.0; 3]);
    let tf = node.joint_state(&state).unwrap().unwrap();
    assert!(tf.transforms.iter().all(|t| t.header.stamp == stamp));
}

#[test]
fn one_second_of_1khz_joint_states_gives_publish_frequency_messages_20_ms_apart() {
    let theta = screw_angles_at([0.0, 0.0, description().model().home_position().z]);
    let mut node = publisher(50.0);
    // Stamps with ±0.2 ms of jitter, as the bridge stamps the drive's replies.
    let stamps: Vec<i64> = (0..1000)
        .map(|k| k * 1_000_000 + [0, 200_000, -150_000][k as usize % 3])
        .map(|s: i64| s + 1_000_000)
        .collect();
    let sent: Vec<i64> = stamps
        .iter()
        .filter(|s| node.joint_state(&sample(**s, theta)).unwrap().is_some())
        .copied()
        .collect();
    assert_eq!(sent.len(), 50, "{sent:?}");
    for pair in sent.windows(2) {
        let gap = pair[1] - pair[0];
        assert!((18_500_000..=21_500_000).contains(&gap), "gap {gap} ns");
    }
    // Every third sample lost (a loaded host, keep-last-1 best effort): still 50.
    let mut lossy = publisher(50.0);
    let count = stamps
        .iter()
        .enumerate()
        .filter(|(k, s)| k % 3 != 1 && lossy.joint_state(&sample(**s, theta)).unwrap().is_some())
        .count();
    assert_eq!(count, 50);
    let mut slow = publisher(10.0);
    let count = stamps
        .iter()
        .filter(|s| slow.joint_state(&sample(**s, theta)).unwrap().is_some())
        .count();
    assert_eq!(count, 10);
}

#[test]
fn after_a_gap_the_grid_goes_on_and_a_stamp_that_goes_back_starts_a_new_one() {
    let mut d = Decimator::new(50.0);
    assert!(d.is_due(0));
    d.published(0);
    assert!(!d.is_due(19_999_999));
    assert!(d.is_due(20_000_000));
    // A gap of a second: the first sample after it goes out and the grid goes on.
    assert!(d.is_due(1_005_000_000));
    d.published(1_005_000_000);
    assert!(!d.is_due(1_019_999_999));
    assert!(d.is_due(1_020_000_000));
    d.published(1_020_000_000);
    // The simulator restarted: stamps from 0 again.
    assert!(d.is_due(3_000_000));
    d.published(3_000_000);
    assert!(!d.is_due(4_000_000));
    assert!(d.is_due(23_000_000));
}

#[test]
fn a_joint_state_without_finite_screw_angles_publishes_nothing_and_the_next_one_does() {
    let mut node = publisher(50.0);
    let theta = screw_angles_at([0.0, 0.0, description().model().home_position().z]);
    let bad = sample(0, [f64::NAN, 0.0, 0.0]);
    assert!(node.joint_state(&bad).is_err());
    let mut unnamed = sample(0, theta);
    unnamed.name = vec!["a".into(), "b".into(), "c".into()];
    let e = node.joint_state(&unnamed).unwrap_err();
    assert!(e.contains("screw_1"), "{e}");
    // Nuts pulled apart beyond what the legs span.
    let torn = sample(0, [theta[0] + 1e4, theta[1] - 1e4, theta[2]]);
    assert!(node.joint_state(&torn).is_err());
    assert!(node
        .joint_state(&sample(1_000_000, theta))
        .unwrap()
        .is_some());
}

#[test]
fn a_rate_outside_a_tenth_of_a_hertz_to_1khz_is_refused_naming_the_parameter() {
    for f in [0.0, 0.05, -5.0, f64::NAN, f64::INFINITY, 1000.5] {
        let e = check_params(&StatePublisherParams {
            publish_frequency: f,
        })
        .unwrap_err();
        assert!(e.contains("publish_frequency"), "{e}");
    }
    assert!(check_params(&StatePublisherParams::default()).is_ok());
    assert_eq!(StatePublisherParams::default().publish_frequency, 50.0);
}

#[test]
fn a_new_rate_applies_from_the_next_sample() {
    let theta = screw_angles_at([0.0, 0.0, description().model().home_position().z]);
    let mut node = publisher(50.0);
    assert!(node.joint_state(&sample(0, theta)).unwrap().is_some());
    node.set_params(&StatePublisherParams {
        publish_frequency: 500.0,
    });
    assert!(node
        .joint_state(&sample(1_000_000, theta))
        .unwrap()
        .is_some());
    assert!(node
        .joint_state(&sample(2_000_000, theta))
        .unwrap()
        .is_none());
    assert!(node
        .joint_state(&sample(3_000_000, theta))
        .unwrap()
        .is_some());
}
