//! What robot_state_publisher does, for the closed chain of the 3-PUU CPR robot (Li & Xu):
//! the URDF for /robot_description, the fixed transforms for /tf_static and, from the measured
//! /cpr/joint_states, the moving links for /tf. Pure (no I/O, no clocks): the binary
//! `cpr-state-publisher` (nodes/cpr-state-publisher/src/main.rs) moves these messages over
//! DDS, and the lock-step simulation (`cpr-sim`) writes them into its bag.
//!
//! robot_state_publisher itself cannot do it: only the three screw angles are measured and
//! the URDF tree cuts the chain's three loops, so the other joints follow from forward
//! kinematics (eq 2 and the three spheres, `nodes/cpr-model/src/kinematics.rs`), as
//! `cpr_description::Description::link_poses` computes them.

use crate::messages::screw_values;
use cpr_description::{Description, LinkPoses, Transform};
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::diagnostics::{Level, Status};
use cpr_msgs::geometry_msgs::{self, Quaternion, TransformStamped, Vector3};
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::Header;
use cpr_msgs::tf2_msgs::TFMessage;

/// Highest `publish_frequency` (Hz): the joint states come at the 1 kHz control rate, so a
/// higher rate would only repeat samples.
pub const MAX_PUBLISH_FREQUENCY: f64 = 1000.0;
/// Lowest `publish_frequency` (Hz): tf2 listeners hold 10 s of transforms by default, so a
/// viewer still has one to draw at 0.1 Hz.
pub const MIN_PUBLISH_FREQUENCY: f64 = 0.1;

cpr_params::parameters! {
    /// The state publisher's parameters (`/cpr/cpr_state_publisher`), besides the robot model's.
    pub struct StatePublisherParams {
        /// /tf messages per second (Hz, of the joint states' stamps); the newest joint state is sent when one is due. 50 Hz: a 1 Hz..2 Hz compression drawn with 25..50 poses per cycle, 1/20 of the control rate
        publish_frequency: f64 = 50.0 => [range(MIN_PUBLISH_FREQUENCY, MAX_PUBLISH_FREQUENCY)];
    }
}

/// Refuses a rate outside [[`MIN_PUBLISH_FREQUENCY`], [`MAX_PUBLISH_FREQUENCY`]] Hz (the
/// declared range, which the parameter services enforce too).
pub fn check_params(params: &StatePublisherParams) -> Result<(), String> {
    let f = params.publish_frequency;
    if (MIN_PUBLISH_FREQUENCY..=MAX_PUBLISH_FREQUENCY).contains(&f) {
        Ok(())
    } else {
        Err(format!(
            "parameter 'publish_frequency': {f} Hz is not in [{MIN_PUBLISH_FREQUENCY}, {MAX_PUBLISH_FREQUENCY}] Hz"
        ))
    }
}

/// Picks, out of joint-state stamps, the ones to publish at a rate: the first sample at or
/// after each point of a grid anchored at the first published stamp, so 1 kHz samples with
/// jitter, or with some lost, still give exactly the rate on average. After a gap the next
/// sample is published and the grid goes on (the points in the gap are skipped); a stamp that
/// goes back (a restarted simulator) is published and anchors a new grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decimator {
    period_ns: i64,
    /// Stamp of the last published sample and when the next one is due (ns).
    last: Option<(i64, i64)>,
}

impl Decimator {
    /// `frequency` in Hz, checked by [`check_params`].
    pub fn new(frequency: f64) -> Decimator {
        Decimator {
            period_ns: (1e9 / frequency).round().max(1.0) as i64,
            last: None,
        }
    }

    /// The period (ns).
    pub fn period_ns(&self) -> i64 {
        self.period_ns
    }

    /// Whether a sample stamped `stamp_ns` is to be published.
    pub fn is_due(&self, stamp_ns: i64) -> bool {
        match self.last {
            None => true,
            Some((last, due)) => stamp_ns < last || stamp_ns >= due,
        }
    }

    /// Records that the sample stamped `stamp_ns` was published.
    pub fn published(&mut self, stamp_ns: i64) {
        let due = match self.last {
            // The first grid point after this stamp.
            Some((last, due)) if stamp_ns >= last && stamp_ns >= due => {
                due + ((stamp_ns - due) / self.period_ns + 1) * self.period_ns
            }
            _ => stamp_ns + self.period_ns,
        };
        self.last = Some((stamp_ns, due));
    }
}

fn transform_stamped(t: &Transform, stamp: Time) -> TransformStamped {
    let [x, y, z, w] = t.quaternion_xyzw();
    TransformStamped {
        header: Header::new(stamp, t.parent),
        child_frame_id: t.child.to_string(),
        transform: geometry_msgs::Transform {
            translation: Vector3::new(t.translation.x, t.translation.y, t.translation.z),
            rotation: Quaternion::new(x, y, z, w),
        },
    }
}

/// The /tf_static message: `cpr_base` → `rail_i`, all in one message (the topic keeps the
/// last message only, as tf2's static broadcaster does), stamped `stamp`.
pub fn static_tf_message(description: &Description, stamp: Time) -> TFMessage {
    TFMessage {
        transforms: description
            .static_transforms()
            .iter()
            .map(|t| transform_stamped(t, stamp))
            .collect(),
    }
}

/// The /tf message of one measurement: every moving link (nuts, U-joint crosses, legs,
/// platform slides, platform) in its URDF parent, stamped with the measurement's stamp.
pub fn tf_message(poses: &LinkPoses, stamp: Time) -> TFMessage {
    TFMessage {
        transforms: poses
            .transforms
            .iter()
            .map(|t| transform_stamped(t, stamp))
            .collect(),
    }
}

/// The state publisher's logic: joint states in, the due /tf messages out.
#[derive(Debug, Clone)]
pub struct StatePublisher {
    description: Description,
    decimator: Decimator,
    published: u64,
    refused: u64,
    last_refusal: Option<String>,
}

impl StatePublisher {
    pub fn new(description: Description, params: &StatePublisherParams) -> StatePublisher {
        StatePublisher {
            description,
            decimator: Decimator::new(params.publish_frequency),
            published: 0,
            refused: 0,
            last_refusal: None,
        }
    }

    pub fn description(&self) -> &Description {
        &self.description
    }

    /// A run-time change of the rate (checked by [`check_params`]); the next sample is sent.
    pub fn set_params(&mut self, params: &StatePublisherParams) {
        self.decimator = Decimator::new(params.publish_frequency);
    }

    /// One /cpr/joint_states sample: `Ok(Some(/tf))` when one is due, `Ok(None)` when not,
    /// `Err` (nothing published, the next sample is tried) for a sample without finite
    /// positions of screw_1..3 or with screw angles the legs cannot join.
    pub fn joint_state(&mut self, state: &JointState) -> Result<Option<TFMessage>, String> {
        let stamp = state.header.stamp;
        if !self.decimator.is_due(stamp.to_nanos()) {
            return Ok(None);
        }
        let poses = screw_values(state, &state.position, "position").and_then(|theta| {
            self.description
                .link_poses(&nalgebra::Vector3::from(theta))
                .map_err(|e| format!("joint state: {e}"))
        });
        match poses {
            Ok(poses) => {
                self.decimator.published(stamp.to_nanos());
                self.published += 1;
                Ok(Some(tf_message(&poses, stamp)))
            }
            Err(e) => {
                self.refused += 1;
                self.last_refusal = Some(e.clone());
                Err(e)
            }
        }
    }

    /// The /diagnostics status: /tf messages sent, joint states refused and why.
    pub fn status(&self) -> Status {
        let level = if self.refused > 0 {
            Level::Warn
        } else {
            Level::Ok
        };
        let message = self
            .last_refusal
            .clone()
            .unwrap_or_else(|| "transforms published".to_string());
        Status::new("transforms", level, message)
            .value("published", self.published)
            .value("refused_joint_states", self.refused)
    }
}

#[cfg(test)]
mod tests;
