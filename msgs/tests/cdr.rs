//! CDR tests: our serde types through `cdr-encoding` (the CDR serializer of
//! RustDDS, which ros2-client uses) against bytes made by Eclipse Cyclone DDS's
//! Python binding (`tests/fixtures/make_fixtures.py`), byte for byte, both ways.
//!
//! Wire format (ROS 2 over DDS, "plain" CDR = XCDR1): a 4-byte encapsulation header
//! `00 01 00 00` (CDR_LE; `00 00` is CDR_BE), then the fields in `.msg` order, each
//! primitive aligned to its own size (bool/u8 1, u32/i32 4, f64 8) counted from the
//! first byte after the header; a string is a u32 length that counts the trailing
//! NUL, the bytes and the NUL; a sequence is a u32 element count and the elements;
//! a fixed array is its elements only; a nested struct adds no bytes of its own.

use byteorder::{BigEndian, LittleEndian};
use cpr_msgs::action_msgs::{CancelGoalResponse, GoalInfo, GoalStatus, GoalStatusArray};
use cpr_msgs::builtin_interfaces::Time;
use cpr_msgs::cpr::*;
use cpr_msgs::diagnostic_msgs::*;
use cpr_msgs::geometry_msgs::*;
use cpr_msgs::lifecycle_msgs::{GetStateRequest, State, Transition, TransitionEvent};
use cpr_msgs::rcl_interfaces::Log;
use cpr_msgs::rosgraph_msgs::Clock;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::service_msgs::ServiceEventInfo;
use cpr_msgs::std_msgs::{Bool, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout};
use cpr_msgs::std_srvs::*;
use cpr_msgs::tf2_msgs::TFMessage;
use cpr_msgs::unique_identifier_msgs::UUID;
use cpr_msgs::RosMessage;

const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

fn to_cdr<T: RosMessage>(value: &T) -> Vec<u8> {
    let mut out = CDR_LE.to_vec();
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(value).expect("serialize"));
    out
}

fn from_cdr<T: RosMessage>(bytes: &[u8]) -> T {
    assert!(bytes.len() >= 4, "no encapsulation header");
    let (value, used) = match bytes[..2] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(&bytes[4..]),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(&bytes[4..]),
        _ => panic!("not plain CDR: {:02x?}", &bytes[..4]),
    }
    .expect("deserialize");
    assert_eq!(used, bytes.len() - 4, "trailing bytes");
    value
}

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header::new(Time::new(sec, nanosec), frame_id)
}

fn screws() -> Vec<String> {
    ["screw_1", "screw_2", "screw_3"].map(String::from).to_vec()
}

// The same values as make_fixtures.py.
fn joint_state() -> JointState {
    JointState {
        header: header(1_702_500_000, 123_456_789, "cpr_base"),
        name: screws(),
        position: vec![0.1, -0.25, 3.5],
        velocity: vec![1.0, 0.0, -2.5],
        effort: vec![0.125, 0.5, -0.75],
    }
}

fn float64_multi_array() -> Float64MultiArray {
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: "joints".into(),
                size: 3,
                stride: 3,
            }],
            data_offset: 0,
        },
        data: vec![1.5, -2.25, 0.0],
    }
}

fn point_stamped() -> PointStamped {
    PointStamped {
        header: header(10, 500, "cpr_base"),
        point: Point::new(0.01, -0.02, -0.1245),
    }
}

fn twist() -> Twist {
    Twist {
        linear: Vector3::new(0.01, 0.0, -0.02),
        angular: Vector3::default(),
    }
}

fn diagnostic_array() -> DiagnosticArray {
    DiagnosticArray {
        header: header(100, 0, ""),
        status: vec![
            DiagnosticStatus {
                level: DiagnosticStatus::OK,
                name: "cpr-controller: loop".into(),
                message: "ok".into(),
                hardware_id: String::new(),
                values: vec![
                    KeyValue::new("rate_hz", "1000.0"),
                    KeyValue::new("missed", "0"),
                ],
            },
            DiagnosticStatus {
                level: DiagnosticStatus::ERROR,
                name: "cpr-dct0040-bridge: link".into(),
                message: "CRC errors".into(),
                hardware_id: "dct0040@/dev/ttyUSB0".into(),
                values: vec![],
            },
        ],
    }
}

fn log() -> Log {
    Log {
        stamp: Time::new(5, 6),
        level: Log::WARN,
        name: "cpr_controller".into(),
        msg: "tracking error 0.02 rad".into(),
        file: "src/main.rs".into(),
        function: "control_cycle".into(),
        line: 123,
    }
}

fn task_setpoint() -> TaskSetpoint {
    TaskSetpoint {
        header: header(1_702_500_001, 1_000_000, "cpr_base"),
        position: Point::new(0.0, 0.0, -0.1745),
        velocity: Vector3::new(0.0, 0.0, -0.35),
        acceleration: Vector3::new(0.0, 0.0, 9.5),
        seq: 42,
        phase: CprStatus::PHASE_ACTIVE.into(),
    }
}

fn joint_setpoint() -> JointSetpoint {
    JointSetpoint {
        header: header(1_702_500_001, 1_000_000, ""),
        name: screws(),
        position: vec![12.5, 12.75, -1.0],
        velocity: vec![100.0, -50.0, 0.0],
        acceleration: vec![2000.0, 0.0, -2000.0],
    }
}

fn controller_state() -> ControllerState {
    ControllerState {
        header: header(1_702_500_002, 999_999_999, ""),
        position_error: vec![0.001, -0.002, 0.0],
        velocity_error: vec![0.01, 0.0, -0.01],
        feedforward_effort: vec![0.3, 0.31, 0.29],
        feedback_effort: vec![0.05, -0.04, 0.0],
        commanded_effort: vec![0.35, 0.27, 0.29],
        saturated: vec![false, true, false],
        fault: true,
        fault_reason: "joint states stale (4 cycles)".into(),
        measurement_age: 0.004,
        disturbance_effort: vec![0.12, 0.125, 0.13],
        external_force: Vector3 {
            x: 1.5,
            y: -2.0,
            z: 412.25,
        },
    }
}

fn cpr_status() -> CprStatus {
    CprStatus {
        header: header(1_702_500_003, 250_000_000, ""),
        mode: CprStatus::MODE_30_2.into(),
        phase: CprStatus::PHASE_ACTIVE.into(),
        compressions_done: 17,
        rate_per_min: 102.3,
        depth_m: 0.0531,
        set_rate_per_min: 102.0,
        set_depth_m: 0.053,
        next_pause_in_s: 4.5,
        compressions_until_pause: 13,
        estop: false,
    }
}

fn tf_message() -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(3, 4, "cpr_base"),
            child_frame_id: "platform".into(),
            transform: Transform {
                translation: Vector3::new(0.0, 0.01, -0.1245),
                rotation: Quaternion::new(0.0, 0.0, 0.5, 0.75),
            },
        }],
    }
}

fn goal_status_array() -> GoalStatusArray {
    let mut id = [0u8; 16];
    for (i, b) in id.iter_mut().enumerate() {
        *b = i as u8 + 1;
    }
    GoalStatusArray {
        status_list: vec![GoalStatus {
            goal_info: GoalInfo {
                goal_id: UUID::new(id),
                stamp: Time::new(9, 10),
            },
            status: -1,
        }],
    }
}

fn transition_event() -> TransitionEvent {
    TransitionEvent {
        timestamp: 1_702_500_004_000_000_001,
        transition: Transition::new(Transition::TRANSITION_ACTIVATE, "activate"),
        start_state: State::new(State::PRIMARY_STATE_INACTIVE, "inactive"),
        goal_state: State::new(State::PRIMARY_STATE_ACTIVE, "active"),
    }
}

fn compress_feedback_message() -> CompressFeedbackMessage {
    let mut id = [0xA5u8; 16];
    id[15] = 1;
    CompressFeedbackMessage {
        goal_id: UUID::new(id),
        feedback: CompressFeedback {
            phase: CprStatus::PHASE_PAUSED.into(),
            compressions_done: 30,
            rate_per_min: 101.5,
            depth_m: 0.0525,
            next_pause_in_s: 0.0,
            compressions_until_pause: 0,
        },
    }
}

fn compress_send_goal_request() -> CompressSendGoalRequest {
    let mut id = [0u8; 16];
    for (i, b) in id.iter_mut().enumerate() {
        *b = i as u8;
    }
    CompressSendGoalRequest {
        goal_id: UUID::new(id),
        goal: CompressGoal {
            mode: CprStatus::MODE_30_2.into(),
            rate_per_min: 0.0,
            depth_m: 0.053,
            duration_s: 120.0,
            compressions: 0,
        },
    }
}

/// Compares our bytes with the fixture and decodes the fixture back.
fn check_fixture<T: RosMessage>(fixture: &[u8], value: T) {
    let ours = to_cdr(&value);
    assert_eq!(
        ours,
        fixture,
        "{}: our CDR differs from Cyclone DDS's",
        T::ROS_NAME
    );
    assert_eq!(from_cdr::<T>(fixture), value, "{}: decoding", T::ROS_NAME);
}

macro_rules! fixture {
    ($file:literal) => {
        include_bytes!(concat!("fixtures/", $file, ".bin")).as_slice()
    };
}

#[test]
fn matches_cyclone_dds_fixtures() {
    check_fixture(fixture!("time_negative"), Time::new(-2, 300_000_000));
    check_fixture(fixture!("bool_true"), Bool { data: true });
    check_fixture(fixture!("joint_state"), joint_state());
    check_fixture(fixture!("joint_state_empty"), JointState::default());
    check_fixture(fixture!("float64_multi_array"), float64_multi_array());
    check_fixture(
        fixture!("effort_command"),
        Float64MultiArray::from_data(vec![0.02, -0.01, 0.5]),
    );
    check_fixture(fixture!("point_stamped"), point_stamped());
    check_fixture(fixture!("twist"), twist());
    check_fixture(fixture!("diagnostic_array"), diagnostic_array());
    check_fixture(fixture!("log"), log());
    check_fixture(fixture!("trigger_request"), TriggerRequest::default());
    check_fixture(
        fixture!("trigger_response"),
        TriggerResponse {
            success: true,
            message: "e-stop reset".into(),
        },
    );
    check_fixture(fixture!("set_bool_request"), SetBoolRequest { data: true });
    check_fixture(
        fixture!("set_bool_response"),
        SetBoolResponse {
            success: false,
            message: "refused: e-stop latched".into(),
        },
    );
    check_fixture(fixture!("task_setpoint"), task_setpoint());
    check_fixture(fixture!("joint_setpoint"), joint_setpoint());
    check_fixture(fixture!("controller_state"), controller_state());
    check_fixture(fixture!("cpr_status"), cpr_status());
    check_fixture(
        fixture!("set_mode_request"),
        SetModeRequest {
            mode: CprStatus::MODE_15_2.into(),
        },
    );
    check_fixture(
        fixture!("set_mode_response"),
        SetModeResponse {
            success: true,
            message: String::new(),
        },
    );
    check_fixture(
        fixture!("string"),
        cpr_msgs::std_msgs::String::new("cpr_base"),
    );
    check_fixture(
        fixture!("clock"),
        Clock {
            clock: Time::new(7, 8),
        },
    );
    check_fixture(fixture!("tf_message"), tf_message());
    check_fixture(fixture!("goal_status_array"), goal_status_array());
    check_fixture(fixture!("transition_event"), transition_event());
    check_fixture(
        fixture!("compress_feedback_message"),
        compress_feedback_message(),
    );
    check_fixture(
        fixture!("compress_send_goal_request"),
        compress_send_goal_request(),
    );
}

/// A UUID is 16 bytes in place (a fixed array has no length), then the rest aligns on.
#[test]
fn compress_feedback_message_by_hand() {
    let mut id = [0xA5u8; 16];
    id[15] = 1;
    #[rustfmt::skip]
    let expected: Vec<u8> = [
        &CDR_LE[..],
        &id[..],                      // 0..16: goal_id.uuid
        &7u32.to_le_bytes(),          // 16: phase length, NUL included
        b"PAUSED\0",                  // 20..27
        &[0],                         // 27: pad to 4
        &30u32.to_le_bytes(),         // 28: compressions_done
        &101.5f64.to_le_bytes(),      // 32: rate_per_min
        &0.0525f64.to_le_bytes(),     // 40: depth_m
        &0.0f64.to_le_bytes(),        // 48: next_pause_in_s
        &0u32.to_le_bytes(),          // 56: compressions_until_pause
    ]
    .concat();
    assert_eq!(to_cdr(&compress_feedback_message()), expected);
}

/// A fixture computed by hand from the alignment rules in the module docs, as a
/// check that does not depend on any serializer at all.
#[test]
fn point_stamped_by_hand() {
    #[rustfmt::skip]
    let expected: Vec<u8> = [
        &CDR_LE[..],
        &10i32.to_le_bytes(),         // 0: header.stamp.sec
        &500u32.to_le_bytes(),        // 4: header.stamp.nanosec
        &9u32.to_le_bytes(),          // 8: frame_id length, NUL included
        b"cpr_base\0",                // 12..21
        &[0, 0, 0],                   // 21..24: pad to 8 for f64
        &0.01f64.to_le_bytes(),       // 24: point.x
        &(-0.02f64).to_le_bytes(),    // 32: point.y
        &(-0.1245f64).to_le_bytes(),  // 40: point.z
    ]
    .concat();
    assert_eq!(to_cdr(&point_stamped()), expected);
    assert_eq!(expected, fixture!("point_stamped"));
}

fn round_trip<T: RosMessage>(value: T) {
    let le = to_cdr(&value);
    assert_eq!(from_cdr::<T>(&le), value, "{} LE", T::ROS_NAME);
    let mut be = CDR_BE.to_vec();
    be.extend(cdr_encoding::to_vec::<T, BigEndian>(&value).expect("serialize"));
    assert_eq!(from_cdr::<T>(&be), value, "{} BE", T::ROS_NAME);
    assert_eq!(le.len(), be.len());
}

#[test]
fn round_trips() {
    round_trip(Time::new(i32::MIN, 999_999_999));
    round_trip(header(-1, 1, "ünïcode frame"));
    round_trip(Bool { data: false });
    round_trip(float64_multi_array());
    round_trip(MultiArrayDimension::default());
    round_trip(MultiArrayLayout::default());
    round_trip(joint_state());
    round_trip(Point::new(f64::MIN_POSITIVE, -0.0, f64::MAX));
    round_trip(Vector3::new(1.0, 2.0, 3.0));
    round_trip(point_stamped());
    round_trip(twist());
    round_trip(KeyValue::new("k", ""));
    round_trip(diagnostic_array().status[0].clone());
    round_trip(diagnostic_array());
    round_trip(log());
    round_trip(TriggerRequest::default());
    round_trip(TriggerResponse::default());
    round_trip(SetBoolRequest { data: true });
    round_trip(SetBoolResponse::default());
    round_trip(task_setpoint());
    round_trip(joint_setpoint());
    round_trip(controller_state());
    round_trip(cpr_status());
    round_trip(SetModeRequest::default());
    round_trip(SetModeResponse::default());
    round_trip(tf_message());
    round_trip(goal_status_array());
    round_trip(transition_event());
    round_trip(compress_feedback_message());
    round_trip(compress_send_goal_request());
    round_trip(CompressResult {
        success: true,
        reason: CompressResult::REASON_COMPLETED.into(),
        compressions_done: 204,
        duration_s: 120.0,
        mean_rate_per_min: 102.0,
        mean_depth_m: 0.0531,
    });
    round_trip(CompressGetResultResponse::default());
    round_trip(CompressSendGoalResponse::default());
    round_trip(CancelGoalResponse {
        return_code: CancelGoalResponse::ERROR_REJECTED,
        goals_canceling: vec![],
    });
    round_trip(GetStateRequest::default());
    round_trip(ServiceEventInfo {
        event_type: ServiceEventInfo::RESPONSE_SENT,
        stamp: Time::new(1, 2),
        client_gid: [7; 16],
        sequence_number: -3,
    });
    // Infinities survive; NaN is checked bit-wise.
    round_trip(ControllerState {
        measurement_age: f64::INFINITY,
        ..Default::default()
    });
    let mut nan = TaskSetpoint::default();
    nan.position.x = f64::NAN;
    let back: TaskSetpoint = from_cdr(&to_cdr(&nan));
    assert!(back.position.x.is_nan());
}

#[test]
fn truncated_input_is_an_error_not_a_panic() {
    let bytes = to_cdr(&joint_state());
    for cut in 4..bytes.len() {
        let r = cdr_encoding::from_bytes::<JointState, LittleEndian>(&bytes[4..cut]);
        assert!(r.is_err(), "cut at {cut} decoded");
    }
}
