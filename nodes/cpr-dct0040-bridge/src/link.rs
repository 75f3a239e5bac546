//! One request/reply exchange on the serial line (PROTOCOL.md §1): write the request,
//! optionally wait the turnaround, read until the reply with the request's sequence number
//! arrives or the reply timeout expires. Bytes go through the sans-I/O `Decoder`, which
//! counts CRC errors and garbage. No heap allocation per exchange.

use crate::config::{BridgeConfig, Parity};
use dct0040_protocol::{Decoder, Reply, Request, MAX_FRAME_LEN};
use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

/// A byte stream with a settable read timeout (a serial port, or one end of a pty pair).
pub trait Port: Read + Write {
    fn set_read_timeout(&mut self, timeout: Duration);
}

impl Port for serialport::TTYPort {
    fn set_read_timeout(&mut self, timeout: Duration) {
        let _ = serialport::SerialPort::set_timeout(self, timeout);
    }
}

/// Opens the serial port of the configuration (8 data bits, 1 stop bit, no flow control).
pub fn open_port(config: &BridgeConfig) -> Result<serialport::TTYPort, serialport::Error> {
    let parity = match config.parity {
        Parity::None => serialport::Parity::None,
        Parity::Even => serialport::Parity::Even,
        Parity::Odd => serialport::Parity::Odd,
    };
    let port = serialport::new(config.port.to_string_lossy(), config.baud_rate)
        .data_bits(serialport::DataBits::Eight)
        .stop_bits(serialport::StopBits::One)
        .parity(parity)
        .flow_control(serialport::FlowControl::None)
        .timeout(config.timeout)
        .open_native()?;
    let _ = serialport::SerialPort::clear(&port, serialport::ClearBuffer::All);
    Ok(port)
}

/// Why an exchange produced no reply.
#[derive(Debug)]
pub enum ExchangeError {
    /// No matching reply before the timeout (counted).
    Timeout,
    /// The port failed (unplugged, closed, hung up): reconnect.
    Link(io::Error),
    /// The request could not be encoded (a non-finite torque; the bridge never sends one).
    Encode,
}

/// Counters of the exchanges (the decoder keeps the framing counters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExchangeCounters {
    pub timeouts: u64,
    /// Matching address but old sequence number: a reply that came after its timeout.
    pub late_replies: u64,
    /// Request frames read back (an echoing half-duplex adapter) or other addresses.
    pub ignored_frames: u64,
    /// Frames that passed the CRC but are not valid replies (e.g. non-finite floats).
    pub bad_replies: u64,
}

/// The PC side of the bus: sequence numbers, the decoder and the buffers.
pub struct Exchanger {
    address: u8,
    seq: u8,
    timeout: Duration,
    turnaround: Duration,
    decoder: Decoder,
    out: [u8; MAX_FRAME_LEN],
    input: [u8; 200],
    /// When the last request was handed to the port, and its length in bytes.
    last_written: Option<(Instant, usize)>,
    pub counters: ExchangeCounters,
}

impl Exchanger {
    pub fn new(address: u8, timeout: Duration, turnaround: Duration) -> Exchanger {
        Exchanger {
            address,
            seq: 0,
            timeout,
            turnaround,
            decoder: Decoder::new(),
            out: [0; MAX_FRAME_LEN],
            input: [0; 200],
            last_written: None,
            counters: ExchangeCounters::default(),
        }
    }

    /// When the last request was handed to the port, and its length in bytes (the drive acts
    /// on it, and samples its State, once its last byte is on the wire).
    pub fn last_written(&self) -> Option<(Instant, usize)> {
        self.last_written
    }

    /// The decoder (its `stats()` are the framing counters).
    pub fn decoder(&self) -> &Decoder {
        &self.decoder
    }

    /// Sends `request` and waits for its reply. Returns the reply and when it was decoded.
    pub fn exchange<P: Port + ?Sized>(
        &mut self,
        port: &mut P,
        request: &Request,
    ) -> Result<(Reply, Instant), ExchangeError> {
        // Whatever is still buffered belongs to an earlier, finished exchange.
        if self.decoder.buffered_len() > 0 {
            self.decoder.discard_partial();
        }
        self.seq = self.seq.wrapping_add(1);
        let n = request
            .encode(self.address, self.seq, &mut self.out)
            .map_err(|_| ExchangeError::Encode)?;
        let frame = self.out.get(..n).ok_or(ExchangeError::Encode)?;
        port.write_all(frame).map_err(ExchangeError::Link)?;
        let written = Instant::now();
        self.last_written = Some((written, n));
        if !self.turnaround.is_zero() {
            std::thread::sleep(self.turnaround);
        }
        let deadline = written + self.timeout;
        loop {
            if let Some(reply) = self.drain() {
                return Ok((reply, Instant::now()));
            }
            let now = Instant::now();
            if now >= deadline {
                self.counters.timeouts += 1;
                return Err(ExchangeError::Timeout);
            }
            port.set_read_timeout(deadline - now);
            match port.read(&mut self.input) {
                Ok(0) => {
                    return Err(ExchangeError::Link(io::Error::new(
                        io::ErrorKind::UnexpectedEof,
                        "end of file on the serial port",
                    )))
                }
                Ok(n) => {
                    let mut pos = 0;
                    while pos < n {
                        let taken = self.decoder.feed(self.input.get(pos..n).unwrap_or(&[]));
                        if taken == 0 {
                            // Cannot happen after a full drain (the buffer holds < 72 bytes
                            // and the read is ≤ 200); drop what is buffered to make room.
                            self.decoder.discard_partial();
                        }
                        pos += taken;
                        if pos < n {
                            if let Some(reply) = self.drain() {
                                return Ok((reply, Instant::now()));
                            }
                        }
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    continue
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(ExchangeError::Link(e)),
            }
        }
    }

    /// Sends a request that expects no reply (broadcast).
    pub fn send_only<P: Port + ?Sized>(
        &mut self,
        port: &mut P,
        address: u8,
        request: &Request,
    ) -> Result<(), ExchangeError> {
        self.seq = self.seq.wrapping_add(1);
        let n = request
            .encode(address, self.seq, &mut self.out)
            .map_err(|_| ExchangeError::Encode)?;
        let frame = self.out.get(..n).ok_or(ExchangeError::Encode)?;
        port.write_all(frame).map_err(ExchangeError::Link)
    }

    /// The reply to the current request, if a decoded frame is it.
    fn drain(&mut self) -> Option<Reply> {
        while let Some(item) = self.decoder.next_frame() {
            let Ok(frame) = item else {
                continue; // counted by the decoder
            };
            if !frame.command().is_reply() || frame.address() != self.address {
                self.counters.ignored_frames += 1;
                continue;
            }
            if frame.seq() != self.seq {
                self.counters.late_replies += 1;
                continue;
            }
            match Reply::decode(&frame) {
                Ok(reply) => return Some(reply),
                Err(_) => self.counters.bad_replies += 1,
            }
        }
        None
    }
}
