//! Raw frame layer: layout constants, the command table, [`Frame`] and its encoder.
//!
//! ```text
//! offset  size  field
//! 0       2     sync: 0xA5 0x5A
//! 2       1     address (RS485 drive address, 0 = broadcast)
//! 3       1     command
//! 4       1     sequence number
//! 5       1     payload length N (0..=MAX_PAYLOAD_LEN, fixed per command)
//! 6       N     payload, little-endian fields
//! 6+N     2     CRC-16/MODBUS over bytes 2..6+N (address..payload), low byte first
//! ```

use core::fmt;

use crate::crc::Crc16;

/// First sync byte.
pub const SYNC0: u8 = 0xA5;
/// Second sync byte.
pub const SYNC1: u8 = 0x5A;
/// The two sync bytes that open every frame.
pub const SYNC: [u8; 2] = [SYNC0, SYNC1];
/// Bytes before the payload: sync (2), address, command, sequence, length.
pub const HEADER_LEN: usize = 6;
/// Bytes after the payload: the CRC.
pub const CRC_LEN: usize = 2;
/// Framing overhead of every frame (header + CRC).
pub const FRAME_OVERHEAD: usize = HEADER_LEN + CRC_LEN;
/// Largest payload a frame may carry; a length byte above this is a length error.
pub const MAX_PAYLOAD_LEN: usize = 64;
/// Largest frame on the wire.
pub const MAX_FRAME_LEN: usize = FRAME_OVERHEAD + MAX_PAYLOAD_LEN;
/// RS485 address 0: every drive executes the request and none replies.
pub const BROADCAST_ADDRESS: u8 = 0;

/// Offsets inside the header.
pub(crate) const OFFSET_ADDRESS: usize = 2;
pub(crate) const OFFSET_COMMAND: usize = 3;
pub(crate) const OFFSET_SEQ: usize = 4;
pub(crate) const OFFSET_LEN: usize = 5;

/// Every command byte this protocol defines. Requests (PC → drive) are 0x01..=0x7F,
/// replies (drive → PC) have the top bit set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Command {
    /// Request: enable the power stage (torque follows `SetTorques`).
    Enable = 0x01,
    /// Request: disable the power stage (zero torque; self-locking screws hold).
    Disable = 0x02,
    /// Request: set the three axis torques; feeds the command watchdog.
    SetTorques = 0x03,
    /// Request: read the drive state.
    ReadState = 0x04,
    /// Request: set the command-watchdog timeout.
    ConfigureWatchdog = 0x05,
    /// Request: read active and latched faults.
    ReadFaults = 0x06,
    /// Request: clear latched faults.
    ClearFaults = 0x07,
    /// Request: link check; does not feed the command watchdog.
    Heartbeat = 0x08,
    /// Reply: drive state (answers `SetTorques` and `ReadState`).
    State = 0x81,
    /// Reply: request accepted.
    Ack = 0x82,
    /// Reply: request refused, with an error code.
    Nack = 0x83,
    /// Reply: fault report (answers `ReadFaults`).
    FaultReport = 0x84,
}

impl Command {
    /// All commands, requests first.
    pub const ALL: [Command; 12] = [
        Command::Enable,
        Command::Disable,
        Command::SetTorques,
        Command::ReadState,
        Command::ConfigureWatchdog,
        Command::ReadFaults,
        Command::ClearFaults,
        Command::Heartbeat,
        Command::State,
        Command::Ack,
        Command::Nack,
        Command::FaultReport,
    ];

    /// The command for a wire byte, or `None` if the byte is not a defined command.
    pub const fn from_u8(byte: u8) -> Option<Command> {
        Some(match byte {
            0x01 => Command::Enable,
            0x02 => Command::Disable,
            0x03 => Command::SetTorques,
            0x04 => Command::ReadState,
            0x05 => Command::ConfigureWatchdog,
            0x06 => Command::ReadFaults,
            0x07 => Command::ClearFaults,
            0x08 => Command::Heartbeat,
            0x81 => Command::State,
            0x82 => Command::Ack,
            0x83 => Command::Nack,
            0x84 => Command::FaultReport,
            _ => return None,
        })
    }

    /// The wire byte.
    pub const fn as_u8(self) -> u8 {
        self as u8
    }

    /// Whether this is a request (PC → drive).
    pub const fn is_request(self) -> bool {
        self.as_u8() & 0x80 == 0
    }

    /// Whether this is a reply (drive → PC).
    pub const fn is_reply(self) -> bool {
        !self.is_request()
    }

    /// The exact payload length this command carries, in bytes.
    pub const fn payload_len(self) -> usize {
        match self {
            Command::Enable
            | Command::Disable
            | Command::ReadState
            | Command::ReadFaults
            | Command::ClearFaults
            | Command::Heartbeat => 0,
            Command::SetTorques => 12,
            Command::ConfigureWatchdog => 4,
            Command::State => 42,
            Command::Ack => 3,
            Command::Nack => 4,
            Command::FaultReport => 10,
        }
    }

    /// The whole frame length of this command on the wire, in bytes.
    pub const fn frame_len(self) -> usize {
        FRAME_OVERHEAD + self.payload_len()
    }
}

impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?} (0x{:02X})", self, self.as_u8())
    }
}

/// Why a frame or message could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// The output buffer is shorter than the frame.
    BufferTooSmall {
        /// Bytes the frame needs.
        needed: usize,
        /// Bytes the caller supplied.
        available: usize,
    },
    /// The payload length is not the one the command defines.
    PayloadLength {
        /// The command.
        command: Command,
        /// Its defined payload length.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// A raw payload is longer than [`MAX_PAYLOAD_LEN`].
    PayloadTooLong {
        /// The length given.
        actual: usize,
    },
    /// A torque was NaN or infinite (axis 0..=2). Refused: the drive must never see one.
    NonFiniteTorque {
        /// Axis index.
        axis: usize,
    },
    /// A float field of a reply was NaN or infinite.
    NonFiniteValue {
        /// Field name.
        field: &'static str,
    },
    /// A watchdog timeout outside the allowed range.
    WatchdogTimeoutOutOfRange {
        /// The timeout given, in µs.
        timeout_us: u32,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall { needed, available } => {
                write!(
                    f,
                    "output buffer too small: need {needed} bytes, have {available}"
                )
            }
            EncodeError::PayloadLength {
                command,
                expected,
                actual,
            } => write!(
                f,
                "payload of {command} must be {expected} bytes, got {actual}"
            ),
            EncodeError::PayloadTooLong { actual } => {
                write!(f, "payload of {actual} bytes exceeds {MAX_PAYLOAD_LEN}")
            }
            EncodeError::NonFiniteTorque { axis } => {
                write!(f, "torque of axis {axis} is not finite; refused")
            }
            EncodeError::NonFiniteValue { field } => {
                write!(f, "field {field} is not finite; refused")
            }
            EncodeError::WatchdogTimeoutOutOfRange { timeout_us } => write!(
                f,
                "watchdog timeout {timeout_us} us outside {}..={} us",
                crate::message::WATCHDOG_MIN_US,
                crate::message::WATCHDOG_MAX_US
            ),
        }
    }
}

impl std::error::Error for EncodeError {}

/// One validated frame: a known command with exactly its defined payload length.
///
/// Fixed size (no heap); cheap to copy.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    address: u8,
    command: Command,
    seq: u8,
    payload_len: u8,
    payload: [u8; MAX_PAYLOAD_LEN],
}

impl fmt::Debug for Frame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Frame")
            .field("address", &self.address)
            .field("command", &self.command)
            .field("seq", &self.seq)
            .field("payload", &self.payload())
            .finish()
    }
}

impl Frame {
    /// A frame; fails if `payload` is not exactly `command.payload_len()` bytes.
    pub fn new(
        address: u8,
        command: Command,
        seq: u8,
        payload: &[u8],
    ) -> Result<Frame, EncodeError> {
        let expected = command.payload_len();
        if payload.len() != expected {
            return Err(EncodeError::PayloadLength {
                command,
                expected,
                actual: payload.len(),
            });
        }
        let mut frame = Frame {
            address,
            command,
            seq,
            payload_len: 0,
            payload: [0; MAX_PAYLOAD_LEN],
        };
        let dst = frame
            .payload
            .get_mut(..expected)
            .ok_or(EncodeError::PayloadTooLong { actual: expected })?;
        dst.copy_from_slice(payload);
        // expected <= MAX_PAYLOAD_LEN (64) here, so it fits in a u8.
        frame.payload_len = expected as u8;
        Ok(frame)
    }

    /// RS485 address (the target drive in a request, the answering drive in a reply).
    pub const fn address(&self) -> u8 {
        self.address
    }

    /// The command.
    pub const fn command(&self) -> Command {
        self.command
    }

    /// Sequence number: chosen by the PC, echoed by the drive in its reply.
    pub const fn seq(&self) -> u8 {
        self.seq
    }

    /// The payload bytes (little-endian fields).
    pub fn payload(&self) -> &[u8] {
        self.payload
            .get(..usize::from(self.payload_len))
            .unwrap_or(&[])
    }

    /// Length of this frame on the wire, in bytes.
    pub fn wire_len(&self) -> usize {
        FRAME_OVERHEAD + usize::from(self.payload_len)
    }

    /// Writes the frame into `out`; returns the number of bytes written.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        encode_raw(
            self.address,
            self.command.as_u8(),
            self.seq,
            self.payload(),
            out,
        )
    }

    /// The frame's bytes in a fixed-size array (no heap).
    pub fn to_bytes(&self) -> FrameBytes {
        let mut bytes = FrameBytes {
            buf: [0; MAX_FRAME_LEN],
            len: 0,
        };
        // A validated frame always fits in MAX_FRAME_LEN bytes.
        if let Ok(n) = self.encode(&mut bytes.buf) {
            bytes.len = n;
        }
        bytes
    }
}

/// An encoded frame held in a fixed-size array; derefs to the bytes.
#[derive(Clone, Copy)]
pub struct FrameBytes {
    buf: [u8; MAX_FRAME_LEN],
    len: usize,
}

impl FrameBytes {
    /// The encoded bytes.
    pub fn as_slice(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

impl core::ops::Deref for FrameBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.as_slice()
    }
}

impl fmt::Debug for FrameBytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "FrameBytes({:02X?})", self.as_slice())
    }
}

/// Writes a frame with any command byte and payload (up to [`MAX_PAYLOAD_LEN`]) into `out`.
///
/// No validation against the command table: this is for tests and simulators that must
/// produce malformed or unknown frames. Returns the number of bytes written.
pub fn encode_raw(
    address: u8,
    command: u8,
    seq: u8,
    payload: &[u8],
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    write_frame(address, command, seq, payload.len(), out, |body| {
        body.copy_from_slice(payload)
    })
}

/// Writes a frame for `command` whose payload is produced in place by `fill`
/// (given exactly `command.payload_len()` bytes). Used by the typed encoders: no copy.
pub(crate) fn encode_with(
    address: u8,
    command: Command,
    seq: u8,
    out: &mut [u8],
    fill: impl FnOnce(&mut [u8]),
) -> Result<usize, EncodeError> {
    write_frame(
        address,
        command.as_u8(),
        seq,
        command.payload_len(),
        out,
        fill,
    )
}

/// Header, payload of `len` bytes written by `fill` (given exactly `len` bytes), CRC.
fn write_frame(
    address: u8,
    command: u8,
    seq: u8,
    len: usize,
    out: &mut [u8],
    fill: impl FnOnce(&mut [u8]),
) -> Result<usize, EncodeError> {
    let len_byte = match u8::try_from(len) {
        Ok(b) if len <= MAX_PAYLOAD_LEN => b,
        _ => return Err(EncodeError::PayloadTooLong { actual: len }),
    };
    let total = FRAME_OVERHEAD + len;
    let available = out.len();
    let too_small = EncodeError::BufferTooSmall {
        needed: total,
        available,
    };
    let frame = out.get_mut(..total).ok_or(too_small)?;
    let (header, rest) = frame.split_at_mut_checked(HEADER_LEN).ok_or(too_small)?;
    let (body, crc_bytes) = rest.split_at_mut_checked(len).ok_or(too_small)?;
    header.copy_from_slice(&[SYNC0, SYNC1, address, command, seq, len_byte]);
    fill(body);
    let mut crc = Crc16::new();
    crc.update(header.get(OFFSET_ADDRESS..).unwrap_or(&[]));
    crc.update(body);
    crc_bytes.copy_from_slice(&crc.finish().to_le_bytes());
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_bytes_round_trip_and_unknown_bytes_are_none() {
        for c in Command::ALL {
            assert_eq!(Command::from_u8(c.as_u8()), Some(c));
            assert!(c.payload_len() <= MAX_PAYLOAD_LEN);
        }
        let known = (0..=255u8)
            .filter(|b| Command::from_u8(*b).is_some())
            .count();
        assert_eq!(known, Command::ALL.len());
    }

    #[test]
    fn frame_sizes() {
        assert_eq!(Command::SetTorques.frame_len(), 20);
        assert_eq!(Command::State.frame_len(), 50);
        assert_eq!(Command::Enable.frame_len(), 8);
        assert_eq!(Command::ConfigureWatchdog.frame_len(), 12);
        assert_eq!(Command::Ack.frame_len(), 11);
        assert_eq!(Command::Nack.frame_len(), 12);
        assert_eq!(Command::FaultReport.frame_len(), 18);
        assert_eq!(MAX_FRAME_LEN, 72);
    }

    #[test]
    fn encode_layout() {
        let f = Frame::new(3, Command::ConfigureWatchdog, 9, &[0x10, 0x27, 0, 0]).unwrap();
        let bytes = f.to_bytes();
        assert_eq!(bytes.len(), 12);
        assert_eq!(&bytes[..10], &[0xA5, 0x5A, 3, 0x05, 9, 4, 0x10, 0x27, 0, 0]);
        let crc = crate::crc::crc16_modbus(&bytes[2..10]).to_le_bytes();
        assert_eq!(&bytes[10..], &crc);
    }

    #[test]
    fn wrong_payload_length_and_small_buffer_are_errors() {
        assert!(matches!(
            Frame::new(1, Command::SetTorques, 0, &[0; 11]),
            Err(EncodeError::PayloadLength {
                expected: 12,
                actual: 11,
                ..
            })
        ));
        let f = Frame::new(1, Command::Heartbeat, 0, &[]).unwrap();
        let mut small = [0u8; 7];
        assert_eq!(
            f.encode(&mut small),
            Err(EncodeError::BufferTooSmall {
                needed: 8,
                available: 7
            })
        );
        assert!(matches!(
            encode_raw(1, 0x55, 0, &[0; 65], &mut [0u8; 100]),
            Err(EncodeError::PayloadTooLong { actual: 65 })
        ));
    }
}
