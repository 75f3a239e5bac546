//! A small blocking PC-side client over the simulator's pty: what the bridge does, in a
//! few lines, for tests and measurements. Opens the link with plain file I/O (raw mode,
//! stale input flushed), writes requests, reads replies with a timeout through the
//! codec's streaming [`Decoder`].

use crate::pty;
use dct0040_protocol::{Decoder, DecoderStats, EncodeError, MessageError, Reply, Request};
use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;
use std::time::{Duration, Instant};

/// Why an exchange failed.
#[derive(Debug)]
pub enum ClientError {
    /// I/O error on the link (e.g. EIO after the simulator closed the pty).
    Io(io::Error),
    /// No reply with the request's sequence number within the timeout.
    Timeout,
    /// The request could not be encoded.
    Encode(EncodeError),
    /// A reply frame that is not a valid reply.
    Message(MessageError),
    /// The other side closed the pty (read returned 0).
    Closed,
}

impl fmt::Display for ClientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClientError::Io(e) => write!(f, "I/O error: {e}"),
            ClientError::Timeout => write!(f, "reply timeout"),
            ClientError::Encode(e) => write!(f, "cannot encode: {e:?}"),
            ClientError::Message(e) => write!(f, "bad reply: {e}"),
            ClientError::Closed => write!(f, "link closed"),
        }
    }
}

impl std::error::Error for ClientError {}

/// The PC end of the link.
#[derive(Debug)]
pub struct PtyClient {
    file: File,
    decoder: Decoder,
    address: u8,
    seq: u8,
}

impl PtyClient {
    /// Opens the link (the symlink the simulator made) for drive `address`.
    pub fn open(path: &Path, address: u8) -> io::Result<Self> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOCTTY | libc::O_NONBLOCK)
            .open(path)?;
        pty::set_raw(file.as_raw_fd())?;
        pty::flush_input(file.as_raw_fd())?;
        Ok(PtyClient {
            file,
            decoder: Decoder::new(),
            address,
            seq: 0,
        })
    }

    /// The PC-side decoder's counters (CRC errors, garbage, ...).
    pub fn decoder_stats(&self) -> DecoderStats {
        *self.decoder.stats()
    }

    /// Writes raw bytes (garbage tests).
    pub fn write_raw(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.file.write_all(bytes)
    }

    /// Sends a request to `address` (this client's by default); returns its sequence number.
    pub fn send_to(&mut self, address: u8, request: &Request) -> Result<u8, ClientError> {
        self.seq = self.seq.wrapping_add(1);
        let bytes = request
            .to_bytes(address, self.seq)
            .map_err(ClientError::Encode)?;
        self.file
            .write_all(bytes.as_slice())
            .map_err(ClientError::Io)?;
        Ok(self.seq)
    }

    /// Sends a request to this client's drive.
    pub fn send(&mut self, request: &Request) -> Result<u8, ClientError> {
        self.send_to(self.address, request)
    }

    /// Waits for the reply with sequence number `seq`; other frames are skipped.
    pub fn receive(&mut self, seq: u8, timeout: Duration) -> Result<Reply, ClientError> {
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 512];
        loop {
            while let Some(item) = self.decoder.next_frame() {
                if let Ok(frame) = item {
                    if frame.seq() == seq && frame.command().is_reply() {
                        return Reply::decode(&frame).map_err(ClientError::Message);
                    }
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(ClientError::Timeout);
            }
            pty::wait_readable(self.file.as_raw_fd(), deadline - now).map_err(ClientError::Io)?;
            match self.file.read(&mut buf) {
                Ok(0) => return Err(ClientError::Closed),
                Ok(n) => {
                    let mut rest = buf.get(..n).unwrap_or(&[]);
                    while !rest.is_empty() {
                        let taken = self.decoder.feed(rest);
                        rest = rest.get(taken..).unwrap_or(&[]);
                        if taken == 0 {
                            break;
                        }
                        while let Some(item) = self.decoder.next_frame() {
                            if let Ok(frame) = item {
                                if frame.seq() == seq && frame.command().is_reply() {
                                    return Reply::decode(&frame).map_err(ClientError::Message);
                                }
                            }
                        }
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(ClientError::Io(e)),
            }
        }
    }

    /// Drops a partial frame left in the decoder (after a timeout).
    pub fn discard_partial(&mut self) {
        self.decoder.discard_partial();
    }

    /// One request/reply exchange.
    pub fn exchange(&mut self, request: &Request, timeout: Duration) -> Result<Reply, ClientError> {
        let seq = self.send(request)?;
        self.receive(seq, timeout)
    }
}
