//! Serialized payloads as they travel on the wire: RustDDS reader and writer adapters that
//! hand over the CDR bytes untouched (no decode and re-encode), so a bag holds exactly what
//! the publisher sent and a replay sends exactly what was recorded.

use ros2_client::dds::rustdds::bytes::Bytes;
use ros2_client::dds::rustdds::no_key::{
    Decode, DefaultDecoder, DeserializerAdapter, SerializerAdapter,
};
use ros2_client::dds::rustdds::RepresentationIdentifier;
use std::fmt;

/// One serialized message: the 4-byte encapsulation header followed by the CDR body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawPayload(pub Vec<u8>);

/// Why a payload was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawError(pub String);

impl fmt::Display for RawError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RawError {}

/// Plain CDR (XCDR1) in either byte order: what ROS 2 middlewares put on the wire.
const ENCODINGS: [RepresentationIdentifier; 2] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
];

/// The encapsulation header bytes of a representation.
fn header_of(encoding: RepresentationIdentifier) -> Option<[u8; 4]> {
    if encoding == RepresentationIdentifier::CDR_LE {
        Some([0x00, 0x01, 0x00, 0x00])
    } else if encoding == RepresentationIdentifier::CDR_BE {
        Some([0x00, 0x00, 0x00, 0x00])
    } else {
        None
    }
}

/// Reader/writer adapter for [`RawPayload`].
pub struct RawAdapter;

/// The decoder of [`RawAdapter`]: copies the bytes behind a rebuilt header.
#[derive(Clone, Copy)]
pub struct RawDecoder;

impl Decode<'_, RawPayload> for RawDecoder {
    type Error = RawError;

    fn decode_bytes(
        self,
        input_bytes: &[u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawPayload, RawError> {
        let header = header_of(encoding)
            .ok_or_else(|| RawError(format!("unsupported encapsulation {encoding:?}")))?;
        let mut data = Vec::with_capacity(4 + input_bytes.len());
        data.extend_from_slice(&header);
        data.extend_from_slice(input_bytes);
        Ok(RawPayload(data))
    }
}

impl DeserializerAdapter<RawPayload> for RawAdapter {
    type Error = RawError;
    type Decoded = RawPayload;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ENCODINGS
    }

    fn transform_decoded(decoded: RawPayload) -> RawPayload {
        decoded
    }
}

impl DefaultDecoder<RawPayload> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

/// Writes little-endian payloads only (see [`RawPayload::is_little_endian_cdr`]).
impl SerializerAdapter<RawPayload> for RawAdapter {
    type Error = RawError;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &RawPayload) -> Result<Bytes, RawError> {
        if !value.is_little_endian_cdr() {
            return Err(RawError(
                "only little-endian plain CDR payloads can be republished".into(),
            ));
        }
        Ok(Bytes::copy_from_slice(&value.0[4..]))
    }
}

impl RawPayload {
    /// Whether the payload starts with the plain-CDR little-endian header.
    pub fn is_little_endian_cdr(&self) -> bool {
        self.0.len() >= 4 && self.0[0] == 0x00 && self.0[1] == 0x01
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn fixture(name: &str) -> Vec<u8> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../msgs/tests/fixtures")
            .join(name);
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    /// Bytes made by Cyclone DDS go through the adapters unchanged, both ways.
    #[test]
    fn cyclone_payloads_round_trip_byte_for_byte() {
        for name in [
            "joint_state.bin",
            "cpr_status.bin",
            "log.bin",
            "diagnostic_array.bin",
        ] {
            let wire = fixture(name);
            assert_eq!(wire[..2], [0x00, 0x01], "{name}: little-endian fixture");
            let raw = RawDecoder
                .decode_bytes(&wire[4..], RepresentationIdentifier::CDR_LE)
                .unwrap();
            assert_eq!(raw.0[..4], wire[..4], "{name}");
            assert_eq!(raw.0[4..], wire[4..], "{name}");
            let body = RawAdapter::to_bytes(&raw).unwrap();
            assert_eq!(&body[..], &wire[4..], "{name}");
            // And the recorded bytes decode to the message the fixture holds.
            if name == "joint_state.bin" {
                let m: cpr_msgs::sensor_msgs::JointState =
                    cpr_msgs::cdr::from_payload(&raw.0).unwrap();
                assert_eq!(m.name, ["screw_1", "screw_2", "screw_3"]);
                assert_eq!(m.position, [0.1, -0.25, 3.5]);
            }
        }
    }

    #[test]
    fn other_encodings_are_refused() {
        let e = RawDecoder
            .decode_bytes(&[1, 2, 3, 4], RepresentationIdentifier::PL_CDR_LE)
            .unwrap_err();
        assert!(e.0.contains("unsupported"), "{e}");
        let be = RawDecoder
            .decode_bytes(&[0, 0, 0, 1], RepresentationIdentifier::CDR_BE)
            .unwrap();
        assert_eq!(be.0, [0, 0, 0, 0, 0, 0, 0, 1]);
        assert!(RawAdapter::to_bytes(&be).is_err());
    }
}
