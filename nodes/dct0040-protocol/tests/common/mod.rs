//! Strategies shared by the integration tests.
#![allow(dead_code)]

use dct0040_protocol::{
    AxisState, Command, DriveState, FaultBits, FaultReport, NackCode, Reply, Request, StatusBits,
    WATCHDOG_MAX_US, WATCHDOG_MIN_US,
};
use proptest::prelude::*;

/// Any finite f32 (normal, subnormal, ±0), never NaN or ±∞.
pub fn finite_f32() -> impl Strategy<Value = f32> {
    use proptest::num::f32::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

pub fn command() -> impl Strategy<Value = Command> {
    prop::sample::select(Command::ALL.to_vec())
}

pub fn request() -> impl Strategy<Value = Request> {
    prop_oneof![
        Just(Request::Enable),
        Just(Request::Disable),
        [finite_f32(), finite_f32(), finite_f32()]
            .prop_map(|torques_nm| Request::SetTorques { torques_nm }),
        Just(Request::ReadState),
        (WATCHDOG_MIN_US..=WATCHDOG_MAX_US)
            .prop_map(|timeout_us| Request::ConfigureWatchdog { timeout_us }),
        Just(Request::ReadFaults),
        Just(Request::ClearFaults),
        Just(Request::Heartbeat),
    ]
}

pub fn axis() -> impl Strategy<Value = AxisState> {
    (any::<i32>(), finite_f32(), finite_f32()).prop_map(
        |(position_counts, velocity_rad_s, torque_nm)| AxisState {
            position_counts,
            velocity_rad_s,
            torque_nm,
        },
    )
}

pub fn reply() -> impl Strategy<Value = Reply> {
    prop_oneof![
        (any::<u16>(), any::<u32>(), [axis(), axis(), axis()]).prop_map(
            |(status, timestamp_us, axes)| Reply::State(DriveState {
                status: StatusBits(status),
                timestamp_us,
                axes,
            })
        ),
        (command(), any::<u16>()).prop_map(|(command, status)| Reply::Ack {
            command,
            status: StatusBits(status),
        }),
        (any::<u8>(), any::<u8>(), any::<u16>()).prop_map(|(command, code, status)| {
            Reply::Nack {
                command,
                code: NackCode(code),
                status: StatusBits(status),
            }
        }),
        (any::<u32>(), any::<u32>(), any::<u16>()).prop_map(|(a, l, fault_count)| {
            Reply::FaultReport(FaultReport {
                active: FaultBits(a),
                latched: FaultBits(l),
                fault_count,
            })
        }),
    ]
}

/// The bytes of one valid frame (a random request or reply, address and sequence).
pub fn valid_frame_bytes() -> impl Strategy<Value = Vec<u8>> {
    let req = (request(), any::<u8>(), any::<u8>())
        .prop_map(|(r, a, s)| r.to_bytes(a, s).unwrap().to_vec());
    let rep = (reply(), any::<u8>(), any::<u8>())
        .prop_map(|(r, a, s)| r.to_bytes(a, s).unwrap().to_vec());
    prop_oneof![req, rep]
}
