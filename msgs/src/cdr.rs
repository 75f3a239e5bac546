//! CDR encoding of whole serialized payloads, as DDS puts them on the wire and
//! rosbag2 stores them in MCAP (feature `cdr`, which pulls in `cdr-encoding`, the
//! CDR serializer of RustDDS).
//!
//! A payload is a 4-byte encapsulation header (`00 01 00 00` = plain CDR little
//! endian, `00 00 00 00` = big endian; the last two bytes are options, which some
//! writers use to count trailing padding) followed by the CDR body.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};
use std::fmt;

/// Encapsulation header of plain CDR, little endian.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Encapsulation header of plain CDR, big endian.
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Why a payload could not be encoded or decoded.
#[derive(Debug)]
pub enum CdrError {
    /// Fewer than 4 bytes: no encapsulation header.
    TooShort(usize),
    /// An encapsulation other than plain CDR (e.g. XCDR2, PL_CDR).
    UnsupportedEncapsulation([u8; 2]),
    /// The CDR body is malformed or does not fit the type.
    Cdr(cdr_encoding::Error),
}

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CdrError::TooShort(n) => {
                write!(f, "CDR payload of {n} bytes has no encapsulation header")
            }
            CdrError::UnsupportedEncapsulation(id) => {
                write!(
                    f,
                    "unsupported encapsulation {:02x}{:02x} (want plain CDR 0000/0001)",
                    id[0], id[1]
                )
            }
            CdrError::Cdr(e) => write!(f, "CDR: {e}"),
        }
    }
}

impl std::error::Error for CdrError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CdrError::Cdr(e) => Some(e),
            _ => None,
        }
    }
}

/// Serializes a message as a little-endian plain-CDR payload with its header.
pub fn to_payload<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value).map_err(CdrError::Cdr)?;
    Ok(out)
}

/// Deserializes a plain-CDR payload (either byte order) with its header. Bytes
/// after the message (padding) are ignored.
pub fn from_payload<T: DeserializeOwned>(payload: &[u8]) -> Result<T, CdrError> {
    if payload.len() < 4 {
        return Err(CdrError::TooShort(payload.len()));
    }
    let body = &payload[4..];
    let result = match [payload[0], payload[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        id => return Err(CdrError::UnsupportedEncapsulation(id)),
    };
    result.map(|(v, _)| v).map_err(CdrError::Cdr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry_msgs::PointStamped;
    use crate::std_msgs::Header;

    #[test]
    fn payload_round_trip_and_errors() {
        let m = PointStamped {
            header: Header::new(crate::builtin_interfaces::Time::new(1, 2), "cpr_base"),
            ..Default::default()
        };
        let bytes = to_payload(&m).unwrap();
        assert_eq!(bytes[..4], CDR_LE_HEADER);
        assert_eq!(from_payload::<PointStamped>(&bytes).unwrap(), m);
        // Trailing padding, as some DDS writers add, is ignored.
        let mut padded = bytes.clone();
        padded.extend([0, 0, 0]);
        assert_eq!(from_payload::<PointStamped>(&padded).unwrap(), m);
        assert!(matches!(
            from_payload::<PointStamped>(&bytes[..3]),
            Err(CdrError::TooShort(3))
        ));
        assert!(matches!(
            from_payload::<PointStamped>(&[0, 7, 0, 0]),
            Err(CdrError::UnsupportedEncapsulation([0, 7]))
        ));
        assert!(matches!(
            from_payload::<PointStamped>(&bytes[..20]),
            Err(CdrError::Cdr(_))
        ));
        assert!(!from_payload::<PointStamped>(&bytes[..20])
            .unwrap_err()
            .to_string()
            .is_empty());
    }
}
