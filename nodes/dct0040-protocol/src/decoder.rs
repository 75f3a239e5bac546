//! Streaming frame decoder: bytes in, validated [`Frame`]s out, with resynchronisation.
//!
//! The decoder owns a fixed buffer of [`DECODER_BUFFER_LEN`] bytes; memory never grows,
//! whatever the input. After a rejected candidate frame it resumes the sync search one
//! byte after that candidate's first sync byte, so a real frame hidden behind a false
//! sync is still found.

use core::fmt;

use crate::crc::crc16_modbus;
use crate::frame::{
    Command, Frame, CRC_LEN, HEADER_LEN, MAX_FRAME_LEN, MAX_PAYLOAD_LEN, OFFSET_ADDRESS,
    OFFSET_COMMAND, OFFSET_LEN, OFFSET_SEQ, SYNC0, SYNC1,
};

/// Size of the decoder's internal buffer (at least one maximal frame plus slack).
pub const DECODER_BUFFER_LEN: usize = 4 * MAX_FRAME_LEN;

/// Why a candidate frame (bytes after a sync pair) was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// The CRC in the frame does not match the CRC of its bytes.
    BadCrc {
        /// CRC computed over address..payload.
        computed: u16,
        /// CRC carried by the frame.
        received: u16,
    },
    /// The length byte exceeds [`MAX_PAYLOAD_LEN`].
    LengthTooLarge {
        /// The length byte.
        len: u8,
    },
    /// The command byte is not a defined command.
    UnknownCommand {
        /// The command byte.
        command: u8,
    },
    /// The length byte is not the payload length the command defines.
    PayloadLengthMismatch {
        /// The command.
        command: Command,
        /// Its defined payload length.
        expected: u8,
        /// The length byte.
        actual: u8,
    },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::BadCrc { computed, received } => write!(
                f,
                "CRC mismatch: computed 0x{computed:04X}, frame carries 0x{received:04X}"
            ),
            DecodeError::LengthTooLarge { len } => {
                write!(
                    f,
                    "length byte {len} exceeds maximum payload {MAX_PAYLOAD_LEN}"
                )
            }
            DecodeError::UnknownCommand { command } => {
                write!(f, "unknown command byte 0x{command:02X}")
            }
            DecodeError::PayloadLengthMismatch {
                command,
                expected,
                actual,
            } => write!(
                f,
                "{command} carries {expected} payload bytes, length byte says {actual}"
            ),
        }
    }
}

impl std::error::Error for DecodeError {}

/// Decoder counters. At any time
/// `bytes_fed == frame_bytes_ok + garbage_bytes_skipped + Decoder::buffered_len()`,
/// and every `Err` returned incremented exactly one of the four error counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Bytes accepted by `feed`.
    pub bytes_fed: u64,
    /// Valid frames returned.
    pub frames_ok: u64,
    /// Bytes belonging to valid frames returned.
    pub frame_bytes_ok: u64,
    /// Candidates rejected for a CRC mismatch.
    pub crc_errors: u64,
    /// Candidates rejected for a length byte above the maximum.
    pub length_errors: u64,
    /// Candidates rejected for an unknown command byte.
    pub unknown_commands: u64,
    /// Candidates rejected for a length byte that does not match the command.
    pub payload_length_errors: u64,
    /// Bytes dropped: noise before a sync, first bytes of rejected candidates,
    /// and partial frames dropped by [`Decoder::discard_partial`].
    pub garbage_bytes_skipped: u64,
}

impl DecoderStats {
    /// Total rejected candidates (sum of the four error counters).
    pub fn errors(&self) -> u64 {
        self.crc_errors + self.length_errors + self.unknown_commands + self.payload_length_errors
    }
}

/// Streaming decoder: [`feed`](Decoder::feed) bytes, then call
/// [`next_frame`](Decoder::next_frame) until it returns `None`; or use
/// [`decode`](Decoder::decode), which does both.
#[derive(Clone)]
pub struct Decoder {
    buf: [u8; DECODER_BUFFER_LEN],
    start: usize,
    end: usize,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl fmt::Debug for Decoder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Decoder")
            .field("buffered", &self.buffered())
            .field("stats", &self.stats)
            .finish()
    }
}

impl Decoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Decoder {
            buf: [0; DECODER_BUFFER_LEN],
            start: 0,
            end: 0,
            stats: DecoderStats {
                bytes_fed: 0,
                frames_ok: 0,
                frame_bytes_ok: 0,
                crc_errors: 0,
                length_errors: 0,
                unknown_commands: 0,
                payload_length_errors: 0,
                garbage_bytes_skipped: 0,
            },
        }
    }

    /// Copies as many of `bytes` as fit into the buffer and returns how many were taken.
    ///
    /// After [`next_frame`](Decoder::next_frame) has returned `None`, fewer than
    /// [`MAX_FRAME_LEN`] bytes are buffered, so `feed` then always takes at least
    /// `DECODER_BUFFER_LEN - MAX_FRAME_LEN + 1` bytes (or all of them).
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        if self.end == self.buf.len() && self.start > 0 {
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
        } else if self.start == self.end {
            self.start = 0;
            self.end = 0;
        }
        let Some(space) = self.buf.get_mut(self.end..) else {
            return 0;
        };
        let n = space.len().min(bytes.len());
        if let (Some(dst), Some(src)) = (space.get_mut(..n), bytes.get(..n)) {
            dst.copy_from_slice(src);
        } else {
            return 0;
        }
        self.end += n;
        self.stats.bytes_fed += n as u64;
        n
    }

    /// The next frame or rejected candidate in the buffered bytes, or `None` when more
    /// bytes are needed.
    pub fn next_frame(&mut self) -> Option<Result<Frame, DecodeError>> {
        // Find the sync pair; drop everything before it.
        let data = self.buffered();
        let sync_at = data.windows(2).position(|w| w == [SYNC0, SYNC1]);
        let skip = match sync_at {
            Some(i) => i,
            // Keep a trailing SYNC0: its SYNC1 may come with the next feed.
            None => data.len() - usize::from(data.last() == Some(&SYNC0)),
        };
        self.skip_garbage(skip);
        sync_at?;

        let data = self.buffered();
        let header = data.get(..HEADER_LEN)?;
        let (address, command_byte, seq, len) = match (
            header.get(OFFSET_ADDRESS),
            header.get(OFFSET_COMMAND),
            header.get(OFFSET_SEQ),
            header.get(OFFSET_LEN),
        ) {
            (Some(&a), Some(&c), Some(&s), Some(&l)) => (a, c, s, l),
            _ => return None,
        };

        if usize::from(len) > MAX_PAYLOAD_LEN {
            self.stats.length_errors += 1;
            self.skip_garbage(1);
            return Some(Err(DecodeError::LengthTooLarge { len }));
        }
        let Some(command) = Command::from_u8(command_byte) else {
            self.stats.unknown_commands += 1;
            self.skip_garbage(1);
            return Some(Err(DecodeError::UnknownCommand {
                command: command_byte,
            }));
        };
        if usize::from(len) != command.payload_len() {
            self.stats.payload_length_errors += 1;
            self.skip_garbage(1);
            return Some(Err(DecodeError::PayloadLengthMismatch {
                command,
                // payload_len() <= MAX_PAYLOAD_LEN (64), fits in u8.
                expected: command.payload_len() as u8,
                actual: len,
            }));
        }

        let payload_end = HEADER_LEN + usize::from(len);
        let total = payload_end + CRC_LEN;
        let frame_bytes = data.get(..total)?;
        let computed = crc16_modbus(frame_bytes.get(OFFSET_ADDRESS..payload_end)?);
        let received = match frame_bytes.get(payload_end..total)? {
            [lo, hi] => u16::from_le_bytes([*lo, *hi]),
            _ => return None,
        };
        if computed != received {
            self.stats.crc_errors += 1;
            self.skip_garbage(1);
            return Some(Err(DecodeError::BadCrc { computed, received }));
        }
        let payload = frame_bytes.get(HEADER_LEN..payload_end)?;
        let frame = Frame::new(address, command, seq, payload);
        match frame {
            Ok(frame) => {
                self.start += total;
                self.stats.frames_ok += 1;
                self.stats.frame_bytes_ok += total as u64;
                Some(Ok(frame))
            }
            // Unreachable: the length was checked against the command above. Treat as a
            // length mismatch rather than panic.
            Err(_) => {
                self.stats.payload_length_errors += 1;
                self.skip_garbage(1);
                Some(Err(DecodeError::PayloadLengthMismatch {
                    command,
                    expected: command.payload_len() as u8,
                    actual: len,
                }))
            }
        }
    }

    /// Feeds `input` piece by piece and yields every frame or error in it.
    ///
    /// Bytes of a trailing partial frame stay buffered for the next call.
    pub fn decode<'d, 'i>(&'d mut self, input: &'i [u8]) -> DecodeIter<'d, 'i> {
        DecodeIter {
            decoder: self,
            input,
        }
    }

    /// Drops the buffered bytes (a partial frame), counting them as garbage.
    ///
    /// Call this when the line has been idle longer than a frame's wire time: a partial
    /// frame then will never complete (the decoder itself knows no time).
    pub fn discard_partial(&mut self) {
        let n = self.buffered_len();
        self.skip_garbage(n);
    }

    /// Bytes held in the buffer, waiting for the rest of a frame.
    pub fn buffered_len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// The counters.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// Resets the counters to zero (the buffer is kept; the identity in
    /// [`DecoderStats`] then holds only with the buffered bytes left out).
    pub fn reset_stats(&mut self) {
        self.stats = DecoderStats::default();
    }

    fn buffered(&self) -> &[u8] {
        self.buf.get(self.start..self.end).unwrap_or(&[])
    }

    fn skip_garbage(&mut self, n: usize) {
        let n = n.min(self.buffered_len());
        self.start += n;
        self.stats.garbage_bytes_skipped += n as u64;
    }
}

/// Iterator returned by [`Decoder::decode`].
#[derive(Debug)]
pub struct DecodeIter<'d, 'i> {
    decoder: &'d mut Decoder,
    input: &'i [u8],
}

impl DecodeIter<'_, '_> {
    /// Input bytes not yet fed to the decoder.
    pub fn remaining_input(&self) -> usize {
        self.input.len()
    }
}

impl Iterator for DecodeIter<'_, '_> {
    type Item = Result<Frame, DecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(item) = self.decoder.next_frame() {
                return Some(item);
            }
            if self.input.is_empty() {
                return None;
            }
            let mut taken = self.decoder.feed(self.input);
            if taken == 0 {
                // Cannot happen (see `feed`); never loop forever or lose count if it did.
                self.decoder.discard_partial();
                taken = self.decoder.feed(self.input);
                if taken == 0 {
                    return None;
                }
            }
            self.input = self.input.get(taken..).unwrap_or(&[]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{encode_raw, Frame};

    fn heartbeat(seq: u8) -> Vec<u8> {
        Frame::new(1, Command::Heartbeat, seq, &[])
            .unwrap()
            .to_bytes()
            .to_vec()
    }

    fn collect(dec: &mut Decoder, bytes: &[u8]) -> Vec<Result<Frame, DecodeError>> {
        dec.decode(bytes).collect()
    }

    #[test]
    fn decodes_back_to_back_frames_fed_byte_by_byte() {
        let mut stream = heartbeat(1);
        stream.extend(heartbeat(2));
        let mut dec = Decoder::new();
        let mut seqs = vec![];
        for b in &stream {
            for r in dec.decode(core::slice::from_ref(b)) {
                seqs.push(r.unwrap().seq());
            }
        }
        assert_eq!(seqs, [1, 2]);
        assert_eq!(dec.stats().frames_ok, 2);
        assert_eq!(dec.buffered_len(), 0);
    }

    #[test]
    fn false_header_before_a_real_frame_is_recovered() {
        // A fake SetTorques header claiming 12 payload bytes, then a real heartbeat.
        let mut stream = vec![0xA5, 0x5A, 0x01, 0x03, 0x00, 12];
        stream.extend(heartbeat(7));
        stream.extend([0u8; 6]); // let the false candidate complete
        let mut dec = Decoder::new();
        let out = collect(&mut dec, &stream);
        assert!(matches!(out[0], Err(DecodeError::BadCrc { .. })));
        assert_eq!(out[1].as_ref().unwrap().seq(), 7);
        assert_eq!(dec.stats().crc_errors, 1);
        assert_eq!(dec.stats().frames_ok, 1);
    }

    #[test]
    fn rejects_bad_length_unknown_command_and_mismatch() {
        let mut dec = Decoder::new();
        let mut buf = [0u8; 80];
        let mut stream = vec![0xA5, 0x5A, 1, 0x04, 0, 200];
        let n = encode_raw(1, 0x42, 0, &[], &mut buf).unwrap();
        stream.extend(&buf[..n]);
        let n = encode_raw(1, Command::SetTorques.as_u8(), 0, &[0; 4], &mut buf).unwrap();
        stream.extend(&buf[..n]);
        stream.extend(heartbeat(3));
        let out = collect(&mut dec, &stream);
        assert!(matches!(
            out[0],
            Err(DecodeError::LengthTooLarge { len: 200 })
        ));
        assert!(matches!(
            out[1],
            Err(DecodeError::UnknownCommand { command: 0x42 })
        ));
        assert!(matches!(
            out[2],
            Err(DecodeError::PayloadLengthMismatch {
                expected: 12,
                actual: 4,
                ..
            })
        ));
        assert_eq!(out[3].as_ref().unwrap().seq(), 3);
        assert_eq!(out.len(), 4);
        let s = dec.stats();
        assert_eq!(
            (s.length_errors, s.unknown_commands, s.payload_length_errors),
            (1, 1, 1)
        );
        assert_eq!(
            s.bytes_fed,
            s.frame_bytes_ok + s.garbage_bytes_skipped + dec.buffered_len() as u64
        );
    }

    #[test]
    fn endless_garbage_keeps_memory_bounded() {
        let mut dec = Decoder::new();
        let garbage = [SYNC0; 1000];
        for _ in 0..100 {
            assert_eq!(collect(&mut dec, &garbage).len(), 0);
            assert!(dec.buffered_len() <= 1);
        }
        // A stuck partial frame is at most one frame long and can be discarded.
        let partial = [0xA5, 0x5A, 1, 0x81, 0, 42, 1, 2, 3];
        assert_eq!(collect(&mut dec, &partial).len(), 0);
        assert_eq!(dec.buffered_len(), partial.len());
        dec.discard_partial();
        assert_eq!(dec.buffered_len(), 0);
        let s = dec.stats();
        assert_eq!(s.bytes_fed, s.garbage_bytes_skipped);
    }

    #[test]
    fn split_sync_pair_across_feeds() {
        let frame = heartbeat(9);
        let mut dec = Decoder::new();
        assert_eq!(collect(&mut dec, &frame[..1]).len(), 0);
        let out = collect(&mut dec, &frame[1..]);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].as_ref().unwrap().seq(), 9);
    }
}
