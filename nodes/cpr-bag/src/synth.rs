//! Synthetic CPR sessions with known truth, for tests and benchmarks: the platform
//! follows the trajectory node's own [`CompressionPlan`] exactly (measured = planned), the
//! joint states are the prototype's inverse kinematics of the platform position (eq 1–2,
//! `cpr_model::kinematics::screw_angles_at`), the joint errors a known decaying offset plus
//! a sinusoid, the loop latency a known constant. Every loop topic at `loop_hz`, /cpr/status at 10 Hz, /diagnostics at 1 Hz.

use cpr_cores::trajectory::compression::{
    CompressionMode, CompressionPlan, CompressionSettings, SegmentKind,
};
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::cdr::to_payload;
use cpr_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use cpr_msgs::geometry_msgs::{Point, PointStamped};
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Float64MultiArray, Header};
use cpr_msgs::{ControllerState, CprStatus, JointSetpoint, RosMessage, TaskSetpoint};
use nalgebra::Vector3;

/// The session to synthesise.
#[derive(Debug, Clone)]
pub struct Profile {
    pub settings: CompressionSettings,
    /// Locked start position z (m).
    pub start_z: f64,
    /// Compressions start at this time (s after the bag start); before it: ADJUST, at rest.
    pub start_s: f64,
    pub duration_s: f64,
    /// A manual pause (hold) requested at this time, lasting this long (s).
    pub manual_pause: Option<(f64, f64)>,
    /// No loop messages at all in this interval (s, s).
    pub gap: Option<(f64, f64)>,
    pub loop_hz: f64,
    /// Joint error: `offset` e^(−t/τ) after the start plus `amplitude` sin(2π·3 Hz·t + j).
    pub error_offset_rad: f64,
    pub error_tau_s: f64,
    pub error_amplitude_rad: f64,
    /// Joint 1 saturated for this long after the start (s).
    pub saturated_s: f64,
    /// Log time − stamp of /cpr/controller_state (s).
    pub latency_s: f64,
    /// Bag start (ns since the epoch).
    pub epoch_ns: u64,
}

impl Default for Profile {
    /// 102 /min, 53 mm, 30:2 with 3 s pauses, start at z = −128 mm after 1 s, 60 s long.
    fn default() -> Self {
        Profile {
            settings: CompressionSettings {
                rate_per_min: 102.0,
                depth: 0.053,
                mode: CompressionMode::ThirtyTwo,
                ventilation_pause: 3.0,
            },
            start_z: -0.128,
            start_s: 1.0,
            duration_s: 60.0,
            manual_pause: None,
            gap: None,
            loop_hz: 1000.0,
            error_offset_rad: 0.03,
            error_tau_s: 0.05,
            error_amplitude_rad: 0.01,
            saturated_s: 0.05,
            latency_s: 0.0003,
            epoch_ns: 1_760_000_000_000_000_000,
        }
    }
}

/// The topics of a synthetic bag, in the order of [`Message::topic`]:
/// (name, ROS type, definition).
pub fn topics() -> Vec<(&'static str, &'static str, String)> {
    fn t<M: RosMessage>(name: &'static str) -> (&'static str, &'static str, String) {
        (name, M::ROS_NAME, M::definition())
    }
    vec![
        t::<JointState>("/cpr/joint_states"),
        t::<Float64MultiArray>("/cpr/effort_command"),
        t::<JointSetpoint>("/cpr/joint_setpoint"),
        t::<TaskSetpoint>("/cpr/task_setpoint"),
        t::<ControllerState>("/cpr/controller_state"),
        t::<PointStamped>("/cpr/platform_position"),
        t::<CprStatus>("/cpr/status"),
        t::<DiagnosticArray>("/diagnostics"),
    ]
}

/// One message: index into [`topics`], log time (ns), CDR payload.
#[derive(Debug, Clone)]
pub struct Message {
    pub topic: usize,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// What a profile must produce.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    pub compressions: u64,
    /// (start, length) of every pause between compressions (s).
    pub pauses: Vec<(f64, f64)>,
    /// Time from the first stroke's start to the last stroke's end (s).
    pub cpr_time_s: f64,
}

impl Truth {
    pub fn ccf(&self) -> f64 {
        let off: f64 = self.pauses.iter().map(|p| p.1).sum();
        (self.cpr_time_s - off) / self.cpr_time_s
    }
}

/// Generates the session, calling `sink` for every message in log-time order; returns the
/// truth (complete strokes only).
pub fn generate(p: &Profile, mut sink: impl FnMut(Message)) -> Truth {
    let dt = 1.0 / p.loop_hz;
    let model = cpr_model::RobotModel::prototype();
    let start = Vector3::new(0.0, 0.0, p.start_z);
    let mut plan = CompressionPlan::new(start, p.settings, p.start_s);
    let ns = |t: f64| p.epoch_ns + (t * 1e9).round() as u64;
    let stamp = |t: f64| Time::from_nanos(ns(t) as i64);
    let mut pauses = Vec::new();
    let mut hold: Option<f64> = None;
    let mut pause_from: Option<f64> = None;
    let mut last_end = p.start_s;
    let mut done = 0u64;
    let mut next_status = 0.0;
    let mut next_diag = 0.0;
    let period = p.settings.period();
    let steps = (p.duration_s * p.loop_hz).round() as u64;
    for i in 0..steps {
        let t = i as f64 * dt;
        let active = t >= p.start_s;
        let (z, vz, az, phase, compressions_done) = if active {
            if let Some((at, len)) = p.manual_pause {
                if t >= at && hold.is_none() {
                    plan.request_hold();
                    hold = Some(f64::NAN);
                }
                if let (Some(h), cpr_cores::trajectory::Segment::Hold { t0 }) =
                    (hold, plan.segment())
                {
                    if h.is_nan() {
                        hold = Some(t0);
                    }
                    if t >= t0 + len {
                        plan.resume(t0 + len);
                    }
                }
            }
            let before = plan.segment();
            let s = plan.sample(t);
            // Pauses (truth): between the end of a stroke and the start of the next.
            let paused = matches!(s.kind, SegmentKind::Ventilation | SegmentKind::Hold);
            if s.compressions_done > done {
                done = s.compressions_done;
                if let cpr_cores::trajectory::Segment::Stroke { t0, period, .. } = before {
                    last_end = t0 + period;
                }
            }
            if paused && pause_from.is_none() {
                pause_from = Some(match plan.segment() {
                    cpr_cores::trajectory::Segment::Ventilation { t0, .. } => t0,
                    cpr_cores::trajectory::Segment::Hold { t0 } => t0,
                    _ => t,
                });
            }
            if !paused {
                if let Some(from) = pause_from.take() {
                    if let cpr_cores::trajectory::Segment::Stroke { t0, .. } = plan.segment() {
                        pauses.push((from, t0 - from));
                    }
                }
            }
            let phase = if paused { "PAUSED" } else { "ACTIVE" };
            (
                s.motion.position.z,
                s.motion.velocity.z,
                s.motion.acceleration.z,
                phase,
                s.compressions_done,
            )
        } else {
            (p.start_z, 0.0, 0.0, "ADJUST", 0)
        };
        let in_gap = p.gap.is_some_and(|(a, b)| t >= a && t < b);
        let header = Header::new(stamp(t), "");
        let te = t - p.start_s;
        let err = |j: usize| {
            let decay = if te >= 0.0 {
                p.error_offset_rad * (-te / p.error_tau_s).exp()
            } else {
                0.0
            };
            decay + p.error_amplitude_rad * (2.0 * std::f64::consts::PI * 3.0 * t + j as f64).sin()
        };
        if !in_gap {
            let ik = |z: f64| {
                cpr_model::kinematics::screw_angles_at(&model, &Vector3::new(0.0, 0.0, z))
                    .expect("the synthetic strokes stay in the prototype's workspace")
            };
            let q = ik(z);
            // θ̇ = θ' ż and θ̈ = θ'' ż² + θ' z̈ (θ' = dθ/dz by central differences).
            let h = 1e-4;
            let (up, down) = (ik(z + h), ik(z - h));
            let d1 = (up - down) / (2.0 * h);
            let d2 = (up - 2.0 * q + down) / (h * h);
            let qd = d1 * vz;
            let qdd = d2 * (vz * vz) + d1 * az;
            let js = JointState {
                header: header.clone(),
                name: vec!["screw_1".into(), "screw_2".into(), "screw_3".into()],
                position: q.as_slice().to_vec(),
                velocity: qd.as_slice().to_vec(),
                effort: vec![0.1, 0.2, 0.3],
            };
            let emit = |sink: &mut dyn FnMut(Message), topic: usize, at: f64, data: Vec<u8>| {
                sink(Message {
                    topic,
                    log_time_ns: ns(at),
                    data,
                })
            };
            emit(&mut sink, 0, t, to_payload(&js).expect("encodes"));
            let sp = TaskSetpoint {
                header: Header::new(stamp(t), "cpr_base"),
                position: Point::new(0.0, 0.0, z),
                velocity: cpr_msgs::geometry_msgs::Vector3::new(0.0, 0.0, vz),
                acceleration: cpr_msgs::geometry_msgs::Vector3::new(0.0, 0.0, az),
                seq: i as u32,
                phase: phase.into(),
            };
            emit(&mut sink, 3, t, to_payload(&sp).expect("encodes"));
            let jsp = JointSetpoint {
                header: header.clone(),
                name: js.name.clone(),
                position: q.as_slice().to_vec(),
                velocity: qd.as_slice().to_vec(),
                acceleration: qdd.as_slice().to_vec(),
            };
            emit(&mut sink, 2, t, to_payload(&jsp).expect("encodes"));
            let pos = PointStamped {
                header: Header::new(stamp(t), "cpr_base"),
                point: Point::new(0.0, 0.0, z),
            };
            emit(&mut sink, 5, t, to_payload(&pos).expect("encodes"));
            let torque = vec![0.5, 0.6, 0.7];
            emit(
                &mut sink,
                1,
                t + p.latency_s,
                to_payload(&Float64MultiArray::from_data(torque.clone())).expect("encodes"),
            );
            let saturated = te >= 0.0 && te < p.saturated_s;
            let cs = ControllerState {
                header: header.clone(),
                position_error: (0..3).map(err).collect(),
                velocity_error: vec![0.0; 3],
                feedforward_effort: torque.clone(),
                feedback_effort: vec![0.0; 3],
                commanded_effort: torque,
                saturated: vec![saturated, false, false],
                fault: false,
                fault_reason: String::new(),
                measurement_age: p.latency_s,
                disturbance_effort: vec![0.0; 3],
                external_force: Default::default(),
            };
            emit(
                &mut sink,
                4,
                t + p.latency_s,
                to_payload(&cs).expect("encodes"),
            );
        }
        if t >= next_status {
            next_status += 0.1;
            let st = CprStatus {
                header: header.clone(),
                mode: p.settings.mode.name().into(),
                phase: phase.into(),
                compressions_done: compressions_done as u32,
                rate_per_min: p.settings.rate_per_min,
                depth_m: p.settings.depth,
                set_rate_per_min: p.settings.rate_per_min,
                set_depth_m: p.settings.depth,
                ..Default::default()
            };
            sink(Message {
                topic: 6,
                log_time_ns: ns(t + p.latency_s),
                data: to_payload(&st).expect("encodes"),
            });
        }
        if t >= next_diag {
            next_diag += 1.0;
            let d = DiagnosticArray {
                header,
                status: vec![DiagnosticStatus {
                    level: DiagnosticStatus::OK,
                    name: "cpr_trajectory: trajectory".into(),
                    message: phase.into(),
                    ..Default::default()
                }],
            };
            sink(Message {
                topic: 7,
                log_time_ns: ns(t + p.latency_s),
                data: to_payload(&d).expect("encodes"),
            });
        }
    }
    // Truth: completed strokes; the CPR time runs from the first stroke's start to the
    // last completed stroke's end; pauses count when the stroke after them completed.
    pauses.retain(|&(a, l)| a + l <= last_end - period + 1e-6);
    Truth {
        compressions: done,
        pauses,
        cpr_time_s: last_end - p.start_s,
    }
}

/// Writes the session as a bag directory `dir` (with every loop topic's QoS left empty).
pub fn write_bag(
    dir: &std::path::Path,
    p: &Profile,
    options: rosbag2_mcap::WriterOptions,
) -> Result<(Truth, rosbag2_mcap::BagSummary), rosbag2_mcap::BagError> {
    let mut w = rosbag2_mcap::BagWriter::create(dir, options)?;
    let mut ids = Vec::new();
    for (name, ty, def) in topics() {
        ids.push(w.add_topic(&rosbag2_mcap::TopicInfo {
            name: name.into(),
            type_name: ty.into(),
            definition: def,
            offered_qos_profiles: String::new(),
            type_description_hash: cpr_msgs::type_hash::type_hash(ty).unwrap_or_default(),
        })?);
    }
    let mut seq = vec![0u32; ids.len()];
    let mut result = Ok(());
    let mut last_flush = 0u64;
    let truth = generate(p, |m| {
        if result.is_err() {
            return;
        }
        seq[m.topic] += 1;
        result = w.write(
            ids[m.topic],
            seq[m.topic],
            m.log_time_ns,
            m.log_time_ns,
            &m.data,
        );
        if result.is_ok() && m.log_time_ns >= last_flush + 1_000_000_000 {
            last_flush = m.log_time_ns;
            result = w.flush();
        }
    });
    result?;
    let summary = w.finish()?;
    Ok((truth, summary))
}
