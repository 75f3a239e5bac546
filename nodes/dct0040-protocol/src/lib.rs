//! Sans-I/O codec for the serial (RS485) link between the PC-side bridge and the
//! DynaCity DCT0040 motion controller, or its simulator.
//!
//! The DCT0040's own wire protocol is not public. This crate defines the project's
//! framed binary protocol instead (see `PROTOCOL.md` beside this crate's `Cargo.toml`):
//!
//! ```text
//! A5 5A | address | command | seq | len | payload (len bytes, LE) | CRC-16/MODBUS (LE)
//! ```
//!
//! **This crate is the one place where the real vendor register map would replace the
//! project protocol**: the bridge and the simulator only see [`Request`], [`Reply`],
//! [`Decoder`] and [`wire_time_s`].
//!
//! Layers:
//! - [`crc`]: CRC-16/MODBUS (check value 0x4B37 for `"123456789"`).
//! - [`frame`]: the raw [`Frame`] (known command, exact payload length) and its encoder
//!   into a caller-supplied buffer or a fixed-size [`FrameBytes`]; no heap allocation.
//! - [`decoder`]: the streaming [`Decoder`] (`feed` bytes, `next_frame` out), which
//!   resynchronises after garbage, rejects bad CRC / lengths / unknown commands, keeps
//!   [`DecoderStats`] and never holds more than [`DECODER_BUFFER_LEN`] bytes.
//! - [`message`]: typed [`Request`]s and [`Reply`]s in SI units (torque N·m, screw
//!   velocity rad/s, encoder counts as `i32`; counts per revolution is the caller's).
//!   Non-finite floats are refused by the encoders and rejected by the decoders.
//!
//! No function in this crate does I/O, reads a clock or panics on any input.
//!
//! ```
//! use dct0040_protocol::{Decoder, Reply, Request, MAX_FRAME_LEN};
//!
//! let mut buf = [0u8; MAX_FRAME_LEN];
//! let n = Request::SetTorques { torques_nm: [0.1, -0.2, 0.0] }
//!     .encode(1, 42, &mut buf)
//!     .unwrap();
//! assert_eq!(n, 20);
//!
//! let mut decoder = Decoder::new();
//! for frame in decoder.decode(&buf[..n]) {
//!     let frame = frame.unwrap();
//!     assert_eq!(frame.seq(), 42);
//!     assert!(matches!(Request::decode(&frame), Ok(Request::SetTorques { .. })));
//!     assert!(Reply::decode(&frame).is_err());
//! }
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod crc;
pub mod decoder;
pub mod frame;
pub mod message;

pub use crc::{crc16_modbus, Crc16, CRC16_MODBUS_CHECK};
pub use decoder::{DecodeError, DecodeIter, Decoder, DecoderStats, DECODER_BUFFER_LEN};
pub use frame::{
    encode_raw, Command, EncodeError, Frame, FrameBytes, BROADCAST_ADDRESS, CRC_LEN,
    FRAME_OVERHEAD, HEADER_LEN, MAX_FRAME_LEN, MAX_PAYLOAD_LEN, SYNC, SYNC0, SYNC1,
};
pub use message::{
    AxisState, DriveState, FaultBits, FaultReport, MessageError, NackCode, Reply, Request,
    StatusBits, AXES, WATCHDOG_DEFAULT_US, WATCHDOG_MAX_US, WATCHDOG_MIN_US,
};

/// Bits per byte on the wire for 8N1 (start + 8 data + stop).
pub const BITS_PER_BYTE_8N1: u32 = 10;
/// Bits per byte on the wire for 8E1 / 8O1 (start + 8 data + parity + stop).
pub const BITS_PER_BYTE_8E1: u32 = 11;

/// Time in seconds to send `frame_len` bytes at `baud` with `bits_per_byte` bits per byte
/// (10 for 8N1, 11 for 8E1). A zero baud rate gives `f64::INFINITY`.
pub fn wire_time_s(frame_len: usize, baud: u32, bits_per_byte: u32) -> f64 {
    if baud == 0 {
        return f64::INFINITY;
    }
    frame_len as f64 * f64::from(bits_per_byte) / f64::from(baud)
}

/// Smallest baud rate at which `bytes` bytes fit into `budget_s` seconds of line time
/// (e.g. a request plus its reply in one control cycle minus the turnaround allowance).
/// Returns `f64::INFINITY` when the budget is not positive.
pub fn min_baud(bytes: usize, bits_per_byte: u32, budget_s: f64) -> f64 {
    if budget_s.is_nan() || budget_s <= 0.0 {
        return f64::INFINITY;
    }
    bytes as f64 * f64::from(bits_per_byte) / budget_s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_time_of_a_state_reply() {
        // 50 bytes at 1 Mbaud 8N1 = 500 µs.
        let t = wire_time_s(Command::State.frame_len(), 1_000_000, BITS_PER_BYTE_8N1);
        assert!((t - 500e-6).abs() < 1e-12);
        let t = wire_time_s(10, 115_200, BITS_PER_BYTE_8E1);
        assert!((t - 110.0 / 115_200.0).abs() < 1e-15);
        assert_eq!(wire_time_s(10, 0, 10), f64::INFINITY);
    }

    #[test]
    fn min_baud_for_a_1ms_cycle() {
        let bytes = Command::SetTorques.frame_len() + Command::State.frame_len();
        assert_eq!(bytes, 70);
        let baud = min_baud(bytes, BITS_PER_BYTE_8N1, 1e-3 - 100e-6);
        assert!((baud - 777_777.78).abs() < 0.01);
        assert_eq!(min_baud(1, 10, 0.0), f64::INFINITY);
        assert_eq!(min_baud(1, 10, f64::NAN), f64::INFINITY);
    }
}
