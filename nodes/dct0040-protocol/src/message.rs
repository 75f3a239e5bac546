//! Typed messages: [`Request`] (PC → drive) and [`Reply`] (drive → PC), in SI units.
//!
//! Every float that crosses the wire is finite: the encoders refuse NaN and ±∞ with an
//! [`EncodeError`] and the decoders reject them with a [`MessageError`]. A NaN torque
//! therefore can never reach the drive through this codec (safety property).

use core::fmt;
use core::ops::{BitAnd, BitOr, BitOrAssign};

use crate::frame::{encode_with, Command, EncodeError, Frame, FrameBytes, MAX_FRAME_LEN};

/// Number of actuated axes (limbs of the 3-PUU robot).
pub const AXES: usize = 3;
/// Smallest command-watchdog timeout the protocol allows, in µs.
pub const WATCHDOG_MIN_US: u32 = 100;
/// Largest command-watchdog timeout the protocol allows, in µs (1 s). The watchdog
/// cannot be switched off.
pub const WATCHDOG_MAX_US: u32 = 1_000_000;
/// Watchdog timeout the drive uses after power-up, in µs.
pub const WATCHDOG_DEFAULT_US: u32 = 10_000;

macro_rules! bit_set {
    ($(#[$meta:meta])* $name:ident($int:ty) { $($(#[$cmeta:meta])* $flag:ident = $bit:expr;)* }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
        pub struct $name(pub $int);

        impl $name {
            $($(#[$cmeta])* pub const $flag: $name = $name(1 << $bit);)*
            /// No bit set.
            pub const EMPTY: $name = $name(0);
            /// Every named bit.
            pub const NAMED: &'static [(&'static str, $name)] = &[$((stringify!($flag), $name::$flag)),*];

            /// The raw bits.
            pub const fn bits(self) -> $int {
                self.0
            }
            /// Whether every bit of `other` is set.
            pub const fn contains(self, other: $name) -> bool {
                self.0 & other.0 == other.0
            }
            /// Whether any bit of `other` is set.
            pub const fn intersects(self, other: $name) -> bool {
                self.0 & other.0 != 0
            }
            /// Whether no bit is set.
            pub const fn is_empty(self) -> bool {
                self.0 == 0
            }
            /// Sets the bits of `other`.
            pub fn insert(&mut self, other: $name) {
                self.0 |= other.0;
            }
            /// Clears the bits of `other`.
            pub fn remove(&mut self, other: $name) {
                self.0 &= !other.0;
            }
        }

        impl BitOr for $name {
            type Output = $name;
            fn bitor(self, rhs: $name) -> $name {
                $name(self.0 | rhs.0)
            }
        }
        impl BitOrAssign for $name {
            fn bitor_assign(&mut self, rhs: $name) {
                self.0 |= rhs.0;
            }
        }
        impl BitAnd for $name {
            type Output = $name;
            fn bitand(self, rhs: $name) -> $name {
                $name(self.0 & rhs.0)
            }
        }
        impl fmt::Debug for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{}(", stringify!($name))?;
                let mut rest = self.0;
                let mut first = true;
                for (name, flag) in $name::NAMED {
                    if self.contains(*flag) {
                        write!(f, "{}{}", if first { "" } else { " | " }, name)?;
                        rest &= !flag.0;
                        first = false;
                    }
                }
                if rest != 0 {
                    write!(f, "{}0x{:X}", if first { "" } else { " | " }, rest)?;
                }
                write!(f, ")")
            }
        }
    };
}

bit_set! {
    /// Drive status word, carried by every `State`, `Ack` and `Nack` reply (u16 LE).
    /// Bits 11..=15 are reserved: sent as 0, preserved when received.
    StatusBits(u16) {
        /// Power stage enabled: commanded torques are applied.
        ENABLED = 0;
        /// The command watchdog expired; torque was forced to zero (latched).
        WATCHDOG_TRIPPED = 1;
        /// At least one fault is latched (details via `ReadFaults`); torque is zero.
        FAULT = 2;
        /// Over-current on an axis (latched).
        OVER_CURRENT = 3;
        /// Hardware emergency-stop input active (live, not latched).
        ESTOP = 4;
        /// Power stage or motor over temperature.
        OVER_TEMPERATURE = 5;
        /// DC bus under voltage.
        UNDER_VOLTAGE = 6;
        /// DC bus over voltage.
        OVER_VOLTAGE = 7;
        /// Encoder signal lost or implausible.
        ENCODER_ERROR = 8;
        /// A commanded torque exceeded the drive's limit and was clamped.
        TORQUE_LIMITED = 9;
        /// An axis end-of-travel switch is active.
        LIMIT_SWITCH = 10;
    }
}

bit_set! {
    /// Fault bits of a `FaultReport` (u32 LE). Bits 16..=18 name the axes involved.
    FaultBits(u32) {
        /// Command watchdog expired.
        WATCHDOG = 0;
        /// Over-current.
        OVER_CURRENT = 1;
        /// Emergency stop.
        ESTOP = 2;
        /// Over temperature.
        OVER_TEMPERATURE = 3;
        /// DC bus under voltage.
        UNDER_VOLTAGE = 4;
        /// DC bus over voltage.
        OVER_VOLTAGE = 5;
        /// Encoder error.
        ENCODER = 6;
        /// End-of-travel switch hit.
        LIMIT_SWITCH = 7;
        /// Internal drive error (firmware, self-test).
        INTERNAL = 8;
        /// Axis 0 involved.
        AXIS0 = 16;
        /// Axis 1 involved.
        AXIS1 = 17;
        /// Axis 2 involved.
        AXIS2 = 18;
    }
}

/// Error code of a `Nack` reply (u8). Codes not named here are carried unchanged.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct NackCode(pub u8);

impl NackCode {
    /// The command byte is not known to the drive.
    pub const UNKNOWN_COMMAND: NackCode = NackCode(1);
    /// The payload length is wrong for the command.
    pub const BAD_PAYLOAD: NackCode = NackCode(2);
    /// A field value is out of range or not finite (e.g. NaN torque, watchdog timeout).
    pub const INVALID_ARGUMENT: NackCode = NackCode(3);
    /// `SetTorques` while the power stage is disabled.
    pub const NOT_ENABLED: NackCode = NackCode(4);
    /// `Enable` refused: a fault is latched (`ClearFaults` first).
    pub const FAULT_LATCHED: NackCode = NackCode(5);
    /// `Enable` or `ClearFaults` refused: the e-stop input is active.
    pub const ESTOP_ACTIVE: NackCode = NackCode(6);
    /// `ClearFaults` refused: the fault condition is still present.
    pub const FAULT_PERSISTS: NackCode = NackCode(7);
    /// The drive cannot process the request now.
    pub const BUSY: NackCode = NackCode(8);

    /// Name of a defined code, or `None`.
    pub const fn name(self) -> Option<&'static str> {
        Some(match self.0 {
            1 => "UNKNOWN_COMMAND",
            2 => "BAD_PAYLOAD",
            3 => "INVALID_ARGUMENT",
            4 => "NOT_ENABLED",
            5 => "FAULT_LATCHED",
            6 => "ESTOP_ACTIVE",
            7 => "FAULT_PERSISTS",
            8 => "BUSY",
            _ => return None,
        })
    }
}

impl fmt::Debug for NackCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(name) => write!(f, "NackCode::{name}"),
            None => write!(f, "NackCode({})", self.0),
        }
    }
}

/// State of one axis (lead-screw motor).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisState {
    /// Encoder position in counts (i32, wraps). Counts per screw revolution is a
    /// property of the hardware and is left to the caller (a parameter).
    pub position_counts: i32,
    /// Screw angular velocity in rad/s.
    pub velocity_rad_s: f32,
    /// Measured motor torque in N·m (from the current loop: current × torque constant).
    pub torque_nm: f32,
}

impl AxisState {
    /// Screw angle in rad for a given encoder resolution; `None` if `counts_per_rev` is 0.
    pub fn screw_angle_rad(&self, counts_per_rev: u32) -> Option<f64> {
        if counts_per_rev == 0 {
            return None;
        }
        Some(f64::from(self.position_counts) * core::f64::consts::TAU / f64::from(counts_per_rev))
    }
}

/// Payload of a `State` reply.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveState {
    /// Status word.
    pub status: StatusBits,
    /// Drive clock at sampling, µs (u32, wraps every ~71.6 min).
    pub timestamp_us: u32,
    /// The three axes.
    pub axes: [AxisState; AXES],
}

/// Payload of a `FaultReport` reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultReport {
    /// Fault conditions present now.
    pub active: FaultBits,
    /// Faults latched since the last successful `ClearFaults`.
    pub latched: FaultBits,
    /// Faults seen since power-up (saturates at 65535).
    pub fault_count: u16,
}

/// A request from the PC (bus master) to the drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// Enable the power stage. Reply: `Ack`, or `Nack` (`FAULT_LATCHED`, `ESTOP_ACTIVE`).
    Enable,
    /// Disable the power stage (zero torque). Reply: `Ack` (never refused).
    Disable,
    /// Set the torques of the three axes, N·m, and feed the command watchdog.
    /// Reply: `State` sampled after applying them, or `Nack` (`NOT_ENABLED`, ...).
    SetTorques {
        /// Torque per axis in N·m; must be finite.
        torques_nm: [f32; AXES],
    },
    /// Read the state. Reply: `State`.
    ReadState,
    /// Set the command-watchdog timeout. Reply: `Ack`, or `Nack` (`INVALID_ARGUMENT`).
    ConfigureWatchdog {
        /// Timeout in µs, `WATCHDOG_MIN_US..=WATCHDOG_MAX_US`.
        timeout_us: u32,
    },
    /// Read faults. Reply: `FaultReport`.
    ReadFaults,
    /// Clear latched faults. Reply: `Ack`, or `Nack` (`FAULT_PERSISTS`, `ESTOP_ACTIVE`).
    ClearFaults,
    /// Link check. Reply: `Ack`. Does not feed the command watchdog.
    Heartbeat,
}

/// A reply from the drive to the PC. It echoes the request's sequence number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reply {
    /// Drive state.
    State(DriveState),
    /// The request `command` was accepted.
    Ack {
        /// The command being acknowledged.
        command: Command,
        /// Status after executing it.
        status: StatusBits,
    },
    /// The request was refused.
    Nack {
        /// The refused command byte (raw: it may be one this codec does not know).
        command: u8,
        /// Why.
        code: NackCode,
        /// Status word.
        status: StatusBits,
    },
    /// Fault report.
    FaultReport(FaultReport),
}

/// Why a valid [`Frame`] is not a valid typed message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MessageError {
    /// Decoding a request from a reply frame.
    NotARequest(Command),
    /// Decoding a reply from a request frame.
    NotAReply(Command),
    /// A torque is NaN or infinite.
    NonFiniteTorque {
        /// Axis index.
        axis: usize,
    },
    /// A float field of a reply is NaN or infinite.
    NonFiniteValue {
        /// Field name.
        field: &'static str,
    },
    /// Watchdog timeout outside `WATCHDOG_MIN_US..=WATCHDOG_MAX_US`.
    WatchdogTimeoutOutOfRange {
        /// The timeout, µs.
        timeout_us: u32,
    },
    /// An `Ack` names a command byte that is not defined.
    UnknownAckedCommand(u8),
    /// The payload is shorter than the message (cannot happen for decoder output).
    Truncated,
}

impl fmt::Display for MessageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MessageError::NotARequest(c) => write!(f, "{c} is a reply, not a request"),
            MessageError::NotAReply(c) => write!(f, "{c} is a request, not a reply"),
            MessageError::NonFiniteTorque { axis } => {
                write!(f, "torque of axis {axis} is not finite")
            }
            MessageError::NonFiniteValue { field } => write!(f, "field {field} is not finite"),
            MessageError::WatchdogTimeoutOutOfRange { timeout_us } => write!(
                f,
                "watchdog timeout {timeout_us} us outside {WATCHDOG_MIN_US}..={WATCHDOG_MAX_US} us"
            ),
            MessageError::UnknownAckedCommand(b) => {
                write!(f, "ack names unknown command 0x{b:02X}")
            }
            MessageError::Truncated => write!(f, "payload too short"),
        }
    }
}

impl std::error::Error for MessageError {}

/// Little-endian writer over a payload buffer of exactly the right size.
struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        let end = self.pos.saturating_add(bytes.len());
        if let Some(dst) = self.buf.get_mut(self.pos..end) {
            dst.copy_from_slice(bytes);
        }
        self.pos = end;
    }
    fn u8(&mut self, v: u8) {
        self.put(&[v]);
    }
    fn u16(&mut self, v: u16) {
        self.put(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.put(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.put(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.put(&v.to_le_bytes());
    }
}

/// Little-endian reader; every read is bounds-checked.
struct Reader<'a> {
    buf: &'a [u8],
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], MessageError> {
        let (head, tail) = self
            .buf
            .split_at_checked(N)
            .ok_or(MessageError::Truncated)?;
        self.buf = tail;
        head.try_into().map_err(|_| MessageError::Truncated)
    }
    fn u8(&mut self) -> Result<u8, MessageError> {
        Ok(u8::from_le_bytes(self.take()?))
    }
    fn u16(&mut self) -> Result<u16, MessageError> {
        Ok(u16::from_le_bytes(self.take()?))
    }
    fn u32(&mut self) -> Result<u32, MessageError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn i32(&mut self) -> Result<i32, MessageError> {
        Ok(i32::from_le_bytes(self.take()?))
    }
    fn f32(&mut self) -> Result<f32, MessageError> {
        Ok(f32::from_le_bytes(self.take()?))
    }
}

fn check_watchdog(timeout_us: u32) -> bool {
    (WATCHDOG_MIN_US..=WATCHDOG_MAX_US).contains(&timeout_us)
}

impl Request {
    /// The command byte of this request.
    pub const fn command(&self) -> Command {
        match self {
            Request::Enable => Command::Enable,
            Request::Disable => Command::Disable,
            Request::SetTorques { .. } => Command::SetTorques,
            Request::ReadState => Command::ReadState,
            Request::ConfigureWatchdog { .. } => Command::ConfigureWatchdog,
            Request::ReadFaults => Command::ReadFaults,
            Request::ClearFaults => Command::ClearFaults,
            Request::Heartbeat => Command::Heartbeat,
        }
    }

    /// Frame length on the wire, bytes.
    pub const fn frame_len(&self) -> usize {
        self.command().frame_len()
    }

    /// The reply commands a drive may answer this request with (`Nack` always possible).
    pub const fn expected_replies(&self) -> &'static [Command] {
        match self {
            Request::SetTorques { .. } | Request::ReadState => &[Command::State, Command::Nack],
            Request::ReadFaults => &[Command::FaultReport, Command::Nack],
            _ => &[Command::Ack, Command::Nack],
        }
    }

    /// Checks the fields: finite torques, watchdog timeout in range.
    pub fn validate(&self) -> Result<(), EncodeError> {
        match *self {
            Request::SetTorques { torques_nm } => {
                match torques_nm.iter().position(|t| !t.is_finite()) {
                    Some(axis) => Err(EncodeError::NonFiniteTorque { axis }),
                    None => Ok(()),
                }
            }
            Request::ConfigureWatchdog { timeout_us } if !check_watchdog(timeout_us) => {
                Err(EncodeError::WatchdogTimeoutOutOfRange { timeout_us })
            }
            _ => Ok(()),
        }
    }

    /// Encodes the request as a frame into `out`; returns the bytes written.
    /// No heap allocation. Fails on a non-finite torque or a bad watchdog timeout.
    pub fn encode(&self, address: u8, seq: u8, out: &mut [u8]) -> Result<usize, EncodeError> {
        self.validate()?;
        encode_with(address, self.command(), seq, out, |p| {
            let mut w = Writer { buf: p, pos: 0 };
            match *self {
                Request::SetTorques { torques_nm } => torques_nm.iter().for_each(|t| w.f32(*t)),
                Request::ConfigureWatchdog { timeout_us } => w.u32(timeout_us),
                _ => {}
            }
        })
    }

    /// Encodes into a fixed-size array.
    pub fn to_bytes(&self, address: u8, seq: u8) -> Result<FrameBytes, EncodeError> {
        Ok(self.to_frame(address, seq)?.to_bytes())
    }

    /// The request as a raw [`Frame`].
    pub fn to_frame(&self, address: u8, seq: u8) -> Result<Frame, EncodeError> {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = self.encode(address, seq, &mut buf)?;
        let payload = buf
            .get(crate::frame::HEADER_LEN..n.saturating_sub(crate::frame::CRC_LEN))
            .unwrap_or(&[]);
        Frame::new(address, self.command(), seq, payload)
    }

    /// Decodes a request from a validated frame.
    pub fn decode(frame: &Frame) -> Result<Request, MessageError> {
        let mut r = Reader {
            buf: frame.payload(),
        };
        Ok(match frame.command() {
            Command::Enable => Request::Enable,
            Command::Disable => Request::Disable,
            Command::SetTorques => {
                let torques_nm = [r.f32()?, r.f32()?, r.f32()?];
                if let Some(axis) = torques_nm.iter().position(|t| !t.is_finite()) {
                    return Err(MessageError::NonFiniteTorque { axis });
                }
                Request::SetTorques { torques_nm }
            }
            Command::ReadState => Request::ReadState,
            Command::ConfigureWatchdog => {
                let timeout_us = r.u32()?;
                if !check_watchdog(timeout_us) {
                    return Err(MessageError::WatchdogTimeoutOutOfRange { timeout_us });
                }
                Request::ConfigureWatchdog { timeout_us }
            }
            Command::ReadFaults => Request::ReadFaults,
            Command::ClearFaults => Request::ClearFaults,
            Command::Heartbeat => Request::Heartbeat,
            c @ (Command::State | Command::Ack | Command::Nack | Command::FaultReport) => {
                return Err(MessageError::NotARequest(c))
            }
        })
    }
}

impl Reply {
    /// The command byte of this reply.
    pub const fn command(&self) -> Command {
        match self {
            Reply::State(_) => Command::State,
            Reply::Ack { .. } => Command::Ack,
            Reply::Nack { .. } => Command::Nack,
            Reply::FaultReport(_) => Command::FaultReport,
        }
    }

    /// Frame length on the wire, bytes.
    pub const fn frame_len(&self) -> usize {
        self.command().frame_len()
    }

    /// The status word, for the replies that carry one.
    pub const fn status(&self) -> Option<StatusBits> {
        match self {
            Reply::State(s) => Some(s.status),
            Reply::Ack { status, .. } | Reply::Nack { status, .. } => Some(*status),
            Reply::FaultReport(_) => None,
        }
    }

    /// Checks that every float is finite.
    pub fn validate(&self) -> Result<(), EncodeError> {
        if let Reply::State(s) = self {
            for a in &s.axes {
                if !a.velocity_rad_s.is_finite() {
                    return Err(EncodeError::NonFiniteValue {
                        field: "velocity_rad_s",
                    });
                }
                if !a.torque_nm.is_finite() {
                    return Err(EncodeError::NonFiniteValue { field: "torque_nm" });
                }
            }
        }
        Ok(())
    }

    /// Encodes the reply as a frame into `out`; returns the bytes written. No heap.
    pub fn encode(&self, address: u8, seq: u8, out: &mut [u8]) -> Result<usize, EncodeError> {
        self.validate()?;
        encode_with(address, self.command(), seq, out, |p| {
            let mut w = Writer { buf: p, pos: 0 };
            match *self {
                Reply::State(s) => {
                    w.u16(s.status.0);
                    w.u32(s.timestamp_us);
                    for a in &s.axes {
                        w.i32(a.position_counts);
                        w.f32(a.velocity_rad_s);
                        w.f32(a.torque_nm);
                    }
                }
                Reply::Ack { command, status } => {
                    w.u8(command.as_u8());
                    w.u16(status.0);
                }
                Reply::Nack {
                    command,
                    code,
                    status,
                } => {
                    w.u8(command);
                    w.u8(code.0);
                    w.u16(status.0);
                }
                Reply::FaultReport(f) => {
                    w.u32(f.active.0);
                    w.u32(f.latched.0);
                    w.u16(f.fault_count);
                }
            }
        })
    }

    /// Encodes into a fixed-size array.
    pub fn to_bytes(&self, address: u8, seq: u8) -> Result<FrameBytes, EncodeError> {
        Ok(self.to_frame(address, seq)?.to_bytes())
    }

    /// The reply as a raw [`Frame`].
    pub fn to_frame(&self, address: u8, seq: u8) -> Result<Frame, EncodeError> {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = self.encode(address, seq, &mut buf)?;
        let payload = buf
            .get(crate::frame::HEADER_LEN..n.saturating_sub(crate::frame::CRC_LEN))
            .unwrap_or(&[]);
        Frame::new(address, self.command(), seq, payload)
    }

    /// Decodes a reply from a validated frame.
    pub fn decode(frame: &Frame) -> Result<Reply, MessageError> {
        let mut r = Reader {
            buf: frame.payload(),
        };
        Ok(match frame.command() {
            Command::State => {
                let status = StatusBits(r.u16()?);
                let timestamp_us = r.u32()?;
                let mut axes = [AxisState::default(); AXES];
                for a in &mut axes {
                    a.position_counts = r.i32()?;
                    a.velocity_rad_s = r.f32()?;
                    a.torque_nm = r.f32()?;
                    if !a.velocity_rad_s.is_finite() {
                        return Err(MessageError::NonFiniteValue {
                            field: "velocity_rad_s",
                        });
                    }
                    if !a.torque_nm.is_finite() {
                        return Err(MessageError::NonFiniteValue { field: "torque_nm" });
                    }
                }
                Reply::State(DriveState {
                    status,
                    timestamp_us,
                    axes,
                })
            }
            Command::Ack => {
                let byte = r.u8()?;
                let command =
                    Command::from_u8(byte).ok_or(MessageError::UnknownAckedCommand(byte))?;
                Reply::Ack {
                    command,
                    status: StatusBits(r.u16()?),
                }
            }
            Command::Nack => Reply::Nack {
                command: r.u8()?,
                code: NackCode(r.u8()?),
                status: StatusBits(r.u16()?),
            },
            Command::FaultReport => Reply::FaultReport(FaultReport {
                active: FaultBits(r.u32()?),
                latched: FaultBits(r.u32()?),
                fault_count: r.u16()?,
            }),
            c => return Err(MessageError::NotAReply(c)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decoder::Decoder;

    #[test]
    fn nan_and_infinite_torques_are_refused() {
        let mut buf = [0u8; MAX_FRAME_LEN];
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let req = Request::SetTorques {
                torques_nm: [0.0, bad, 1.0],
            };
            assert_eq!(
                req.encode(1, 0, &mut buf),
                Err(EncodeError::NonFiniteTorque { axis: 1 })
            );
        }
    }

    #[test]
    fn nan_torque_on_the_wire_is_rejected_by_the_decoder() {
        let mut payload = [0u8; 12];
        payload[8..].copy_from_slice(&f32::NAN.to_le_bytes());
        let frame = Frame::new(1, Command::SetTorques, 0, &payload).unwrap();
        assert_eq!(
            Request::decode(&frame),
            Err(MessageError::NonFiniteTorque { axis: 2 })
        );
    }

    #[test]
    fn watchdog_range_is_enforced() {
        let mut buf = [0u8; MAX_FRAME_LEN];
        for bad in [0, WATCHDOG_MIN_US - 1, WATCHDOG_MAX_US + 1] {
            assert!(Request::ConfigureWatchdog { timeout_us: bad }
                .encode(1, 0, &mut buf)
                .is_err());
        }
        assert!(Request::ConfigureWatchdog { timeout_us: 3000 }
            .encode(1, 0, &mut buf)
            .is_ok());
    }

    #[test]
    fn set_torques_payload_layout() {
        let req = Request::SetTorques {
            torques_nm: [1.0, -2.5, 0.125],
        };
        let bytes = req.to_bytes(2, 0x10).unwrap();
        assert_eq!(bytes.len(), 20);
        assert_eq!(&bytes[..6], &[0xA5, 0x5A, 2, 0x03, 0x10, 12]);
        assert_eq!(&bytes[6..10], &1.0f32.to_le_bytes());
        assert_eq!(&bytes[10..14], &(-2.5f32).to_le_bytes());
        assert_eq!(&bytes[14..18], &0.125f32.to_le_bytes());
    }

    #[test]
    fn state_reply_round_trips_through_the_decoder() {
        let reply = Reply::State(DriveState {
            status: StatusBits::ENABLED | StatusBits::TORQUE_LIMITED,
            timestamp_us: 123_456,
            axes: [
                AxisState {
                    position_counts: -40_000,
                    velocity_rad_s: 3.5,
                    torque_nm: 0.25,
                },
                AxisState::default(),
                AxisState {
                    position_counts: i32::MAX,
                    velocity_rad_s: -1.0,
                    torque_nm: -0.5,
                },
            ],
        });
        let bytes = reply.to_bytes(1, 77).unwrap();
        assert_eq!(bytes.len(), 50);
        let mut dec = Decoder::new();
        let frames: Vec<_> = dec.decode(&bytes).collect();
        assert_eq!(frames.len(), 1);
        let frame = frames[0].unwrap();
        assert_eq!(frame.seq(), 77);
        assert_eq!(Reply::decode(&frame), Ok(reply));
        assert_eq!(
            Request::decode(&frame),
            Err(MessageError::NotARequest(Command::State))
        );
    }

    #[test]
    fn status_debug_names_bits() {
        let s = StatusBits::ENABLED | StatusBits::ESTOP | StatusBits(1 << 15);
        assert_eq!(format!("{s:?}"), "StatusBits(ENABLED | ESTOP | 0x8000)");
        assert_eq!(
            format!("{:?}", NackCode::NOT_ENABLED),
            "NackCode::NOT_ENABLED"
        );
        assert_eq!(format!("{:?}", NackCode(200)), "NackCode(200)");
    }

    #[test]
    fn screw_angle() {
        let a = AxisState {
            position_counts: 2048,
            ..AxisState::default()
        };
        assert!((a.screw_angle_rad(4096).unwrap() - core::f64::consts::PI).abs() < 1e-12);
        assert_eq!(a.screw_angle_rad(0), None);
    }
}
