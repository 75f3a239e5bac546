//! The server side of a WebSocket connection (RFC 6455), as much as the live view needs:
//! the opening handshake with one subprotocol, unmasked text and binary frames out, masked
//! frames in (text, close, ping), and the SHA-1 and base64 the handshake's accept key needs
//! (RFC 3174, RFC 4648), so the recorder links no WebSocket library.

use std::io::{self, BufRead, BufReader, Read, Write};
use std::net::TcpStream;

/// Appended to the client's key before hashing (RFC 6455 §1.3).
const ACCEPT_GUID: &str = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";
/// The largest client frame accepted (the live view's clients send small JSON requests).
pub const MAX_CLIENT_FRAME: u64 = 1 << 20;

/// SHA-1 of `data` (RFC 3174).
pub fn sha1(data: &[u8]) -> [u8; 20] {
    let mut h: [u32; 5] = [
        0x6745_2301,
        0xEFCD_AB89,
        0x98BA_DCFE,
        0x1032_5476,
        0xC3D2_E1F0,
    ];
    let mut message = data.to_vec();
    let bits = (data.len() as u64).wrapping_mul(8);
    message.push(0x80);
    while message.len() % 64 != 56 {
        message.push(0);
    }
    message.extend_from_slice(&bits.to_be_bytes());
    for block in message.chunks_exact(64) {
        let mut w = [0u32; 80];
        for (i, word) in block.chunks_exact(4).enumerate() {
            w[i] = u32::from_be_bytes([word[0], word[1], word[2], word[3]]);
        }
        for i in 16..80 {
            w[i] = (w[i - 3] ^ w[i - 8] ^ w[i - 14] ^ w[i - 16]).rotate_left(1);
        }
        let [mut a, mut b, mut c, mut d, mut e] = h;
        for (i, wi) in w.iter().enumerate() {
            let (f, k) = match i {
                0..=19 => ((b & c) | (!b & d), 0x5A82_7999),
                20..=39 => (b ^ c ^ d, 0x6ED9_EBA1),
                40..=59 => ((b & c) | (b & d) | (c & d), 0x8F1B_BCDC),
                _ => (b ^ c ^ d, 0xCA62_C1D6),
            };
            let t = a
                .rotate_left(5)
                .wrapping_add(f)
                .wrapping_add(e)
                .wrapping_add(k)
                .wrapping_add(*wi);
            e = d;
            d = c;
            c = b.rotate_left(30);
            b = a;
            a = t;
        }
        for (hi, v) in h.iter_mut().zip([a, b, c, d, e]) {
            *hi = hi.wrapping_add(v);
        }
    }
    let mut out = [0u8; 20];
    for (chunk, v) in out.chunks_exact_mut(4).zip(h) {
        chunk.copy_from_slice(&v.to_be_bytes());
    }
    out
}

/// Standard base64 with padding (RFC 4648 §4).
pub fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The `Sec-WebSocket-Accept` value for a client's `Sec-WebSocket-Key`.
pub fn accept_key(client_key: &str) -> String {
    base64(&sha1(
        format!("{}{ACCEPT_GUID}", client_key.trim()).as_bytes(),
    ))
}

/// Reads the client's opening handshake from `stream` and answers it: 101 with
/// `subprotocol` when the client offers it, otherwise 400 and an error naming what was
/// missing.
pub fn accept(stream: &mut TcpStream, subprotocol: &str) -> Result<(), String> {
    let mut reader = BufReader::new(stream.try_clone().map_err(|e| e.to_string())?);
    let mut request_line = String::new();
    reader
        .read_line(&mut request_line)
        .map_err(|e| e.to_string())?;
    let mut key = None;
    let mut protocols = Vec::new();
    let mut upgrade = false;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).map_err(|e| e.to_string())? == 0 {
            return Err("the connection closed during the handshake".into());
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        let Some((name, value)) = line.split_once(':') else {
            continue;
        };
        let value = value.trim();
        match name.trim().to_ascii_lowercase().as_str() {
            "sec-websocket-key" => key = Some(value.to_string()),
            "sec-websocket-protocol" => {
                protocols.extend(value.split(',').map(|p| p.trim().to_string()))
            }
            "upgrade" => upgrade = value.eq_ignore_ascii_case("websocket"),
            _ => {}
        }
    }
    let refuse = |stream: &mut TcpStream, why: String| {
        let _ = stream.write_all(
            format!(
                "HTTP/1.1 400 Bad Request\r\nContent-Length: {}\r\n\r\n{why}",
                why.len()
            )
            .as_bytes(),
        );
        Err(why)
    };
    if !request_line.starts_with("GET ") || !upgrade {
        return refuse(stream, "not a WebSocket upgrade request".into());
    }
    let Some(key) = key else {
        return refuse(stream, "no Sec-WebSocket-Key".into());
    };
    if !protocols.iter().any(|p| p == subprotocol) {
        return refuse(
            stream,
            format!("the client offers no subprotocol {subprotocol} (offered: {protocols:?})"),
        );
    }
    let response = format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Accept: {}\r\nSec-WebSocket-Protocol: {subprotocol}\r\n\r\n",
        accept_key(&key)
    );
    stream
        .write_all(response.as_bytes())
        .map_err(|e| e.to_string())
}

/// Frame opcodes (RFC 6455 §5.2).
pub mod opcode {
    pub const CONTINUATION: u8 = 0x0;
    pub const TEXT: u8 = 0x1;
    pub const BINARY: u8 = 0x2;
    pub const CLOSE: u8 = 0x8;
    pub const PING: u8 = 0x9;
    pub const PONG: u8 = 0xA;
}

/// One unmasked, final frame from the server.
pub fn frame(opcode: u8, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 10);
    out.push(0x80 | opcode);
    match payload.len() {
        n if n < 126 => out.push(n as u8),
        n if n <= usize::from(u16::MAX) => {
            out.push(126);
            out.extend_from_slice(&(n as u16).to_be_bytes());
        }
        n => {
            out.push(127);
            out.extend_from_slice(&(n as u64).to_be_bytes());
        }
    }
    out.extend_from_slice(payload);
    out
}

/// A message from the client: its opcode (of the first frame) and the unmasked payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClientMessage {
    pub opcode: u8,
    pub payload: Vec<u8>,
}

/// Reads client messages from one connection, joining continuation frames; a control frame
/// between the fragments of a message is returned on its own, and the message goes on.
/// Client frames must be masked (RFC 6455 §5.1).
#[derive(Debug, Default)]
pub struct MessageReader {
    partial: Option<ClientMessage>,
}

impl MessageReader {
    pub fn read(&mut self, reader: &mut impl Read) -> io::Result<ClientMessage> {
        let invalid = |why: &str| io::Error::new(io::ErrorKind::InvalidData, why.to_string());
        loop {
            let mut head = [0u8; 2];
            reader.read_exact(&mut head)?;
            let fin = head[0] & 0x80 != 0;
            let code = head[0] & 0x0F;
            if head[1] & 0x80 == 0 {
                return Err(invalid("an unmasked client frame"));
            }
            let len = match head[1] & 0x7F {
                126 => {
                    let mut b = [0u8; 2];
                    reader.read_exact(&mut b)?;
                    u64::from(u16::from_be_bytes(b))
                }
                127 => {
                    let mut b = [0u8; 8];
                    reader.read_exact(&mut b)?;
                    u64::from_be_bytes(b)
                }
                n => u64::from(n),
            };
            let joined = self.partial.as_ref().map_or(0, |m| m.payload.len() as u64);
            if len + joined > MAX_CLIENT_FRAME {
                return Err(invalid("a client message over 1 MiB"));
            }
            let mut mask = [0u8; 4];
            reader.read_exact(&mut mask)?;
            let mut payload = vec![0u8; len as usize];
            reader.read_exact(&mut payload)?;
            for (i, b) in payload.iter_mut().enumerate() {
                *b ^= mask[i % 4];
            }
            if code >= opcode::CLOSE {
                return Ok(ClientMessage {
                    opcode: code,
                    payload,
                });
            }
            match (&mut self.partial, code) {
                (None, opcode::CONTINUATION) => return Err(invalid("a continuation of nothing")),
                (None, _) => {
                    self.partial = Some(ClientMessage {
                        opcode: code,
                        payload,
                    })
                }
                (Some(m), opcode::CONTINUATION) => m.payload.extend_from_slice(&payload),
                (Some(_), _) => return Err(invalid("a new message inside a fragmented one")),
            }
            if fin {
                return self.partial.take().ok_or_else(|| invalid("no message"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha1_and_base64_give_the_published_test_vectors() {
        // RFC 3174 §7.3, test 1 and 2.
        let hex = |d: [u8; 20]| d.iter().map(|b| format!("{b:02x}")).collect::<String>();
        assert_eq!(
            hex(sha1(b"abc")),
            "a9993e364706816aba3e25717850c26c9cd0d89d"
        );
        assert_eq!(
            hex(sha1(
                b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"
            )),
            "84983e441c3bd26ebaae4aa1f95129e5e54670f1"
        );
        // RFC 4648 §10.
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }

    #[test]
    fn the_accept_key_of_the_rfc_6455_example() {
        // RFC 6455 §1.3.
        assert_eq!(
            accept_key("dGhlIHNhbXBsZSBub25jZQ=="),
            "s3pPLMBiTxaQ9kYGzzhZRbK+xOo="
        );
    }

    /// A masked client frame, as a browser sends it.
    fn client_frame(fin: bool, opcode: u8, payload: &[u8]) -> Vec<u8> {
        let mask = [0x37, 0xfa, 0x21, 0x3d];
        let mut out = vec![if fin { 0x80 } else { 0 } | opcode];
        match payload.len() {
            n if n < 126 => out.push(0x80 | n as u8),
            n => {
                out.push(0x80 | 126);
                out.extend_from_slice(&(n as u16).to_be_bytes());
            }
        }
        out.extend_from_slice(&mask);
        out.extend(payload.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        out
    }

    #[test]
    fn masked_and_fragmented_client_messages_are_read_whole() {
        let mut wire = client_frame(false, opcode::TEXT, b"{\"op\":");
        wire.extend(client_frame(true, opcode::PING, b"hi"));
        wire.extend(client_frame(true, opcode::CONTINUATION, b"\"subscribe\"}"));
        let long = vec![b'x'; 300];
        wire.extend(client_frame(true, opcode::BINARY, &long));
        let mut reader = wire.as_slice();
        let mut messages = MessageReader::default();
        let ping = messages.read(&mut reader).unwrap();
        assert_eq!(
            (ping.opcode, ping.payload.as_slice()),
            (opcode::PING, &b"hi"[..])
        );
        let text = messages.read(&mut reader).unwrap();
        assert_eq!(text.opcode, opcode::TEXT);
        assert_eq!(text.payload, b"{\"op\":\"subscribe\"}");
        assert_eq!(messages.read(&mut reader).unwrap().payload, long);
    }

    #[test]
    fn an_unmasked_client_frame_is_refused() {
        let wire = frame(opcode::TEXT, b"{}");
        assert!(MessageReader::default().read(&mut wire.as_slice()).is_err());
    }

    #[test]
    fn server_frames_carry_the_length_in_the_shortest_form() {
        assert_eq!(frame(opcode::TEXT, b"abc")[..2], [0x81, 3]);
        let medium = frame(opcode::BINARY, &[0; 300]);
        assert_eq!(medium[..4], [0x82, 126, 1, 44]);
        let large = frame(opcode::BINARY, &[0; 70_000]);
        assert_eq!(large[1], 127);
        assert_eq!(u64::from_be_bytes(large[2..10].try_into().unwrap()), 70_000);
    }
}
