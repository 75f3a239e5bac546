//! encode ∘ decode = identity for every typed request and reply.

mod common;

use common::{finite_f32, reply, request};
use dct0040_protocol::{Decoder, EncodeError, Reply, Request, MAX_FRAME_LEN};
use proptest::prelude::*;

/// Decodes `bytes` with a fresh decoder and expects exactly one valid frame, nothing left.
fn single_frame(bytes: &[u8]) -> dct0040_protocol::Frame {
    let mut dec = Decoder::new();
    let out: Vec<_> = dec.decode(bytes).collect();
    assert_eq!(out.len(), 1, "{out:?}");
    assert_eq!(dec.buffered_len(), 0);
    assert_eq!(dec.stats().frames_ok, 1);
    out[0].unwrap()
}

proptest! {
    #[test]
    fn request_round_trips(req in request(), address in any::<u8>(), seq in any::<u8>()) {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = req.encode(address, seq, &mut buf).unwrap();
        prop_assert_eq!(n, req.frame_len());
        prop_assert_eq!(&buf[..n], &req.to_bytes(address, seq).unwrap()[..]);
        let frame = single_frame(&buf[..n]);
        prop_assert_eq!(frame.address(), address);
        prop_assert_eq!(frame.seq(), seq);
        prop_assert_eq!(frame.command(), req.command());
        prop_assert_eq!(frame, req.to_frame(address, seq).unwrap());
        prop_assert_eq!(Request::decode(&frame).unwrap(), req);
        prop_assert!(Reply::decode(&frame).is_err());
    }

    #[test]
    fn reply_round_trips(rep in reply(), address in any::<u8>(), seq in any::<u8>()) {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = rep.encode(address, seq, &mut buf).unwrap();
        prop_assert_eq!(n, rep.frame_len());
        let frame = single_frame(&buf[..n]);
        prop_assert_eq!(frame.address(), address);
        prop_assert_eq!(frame.seq(), seq);
        prop_assert_eq!(frame, rep.to_frame(address, seq).unwrap());
        let back = Reply::decode(&frame).unwrap();
        prop_assert_eq!(back, rep);
        prop_assert!(Request::decode(&frame).is_err());
    }

    /// The safety property: a non-finite torque never gets encoded.
    #[test]
    fn non_finite_torques_are_refused(
        mut torques in [finite_f32(), finite_f32(), finite_f32()],
        axis in 0usize..3,
        bad in prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY),
                           any::<u32>().prop_map(|b| f32::from_bits(b | 0x7F80_0001))],
    ) {
        torques[axis] = bad;
        let req = Request::SetTorques { torques_nm: torques };
        let mut buf = [0u8; MAX_FRAME_LEN];
        prop_assert_eq!(req.encode(1, 0, &mut buf), Err(EncodeError::NonFiniteTorque { axis }));
        prop_assert!(req.to_bytes(1, 0).is_err());
        prop_assert_eq!(buf, [0u8; MAX_FRAME_LEN]);
    }

    /// Too-small output buffers are an error, never a panic or a partial frame claim.
    #[test]
    fn small_buffers_are_refused(req in request(), len in 0usize..MAX_FRAME_LEN) {
        let mut buf = vec![0u8; len];
        let r = req.encode(1, 0, &mut buf);
        if len < req.frame_len() {
            let is_too_small = matches!(r, Err(EncodeError::BufferTooSmall { .. }));
            prop_assert!(is_too_small);
        } else {
            prop_assert_eq!(r, Ok(req.frame_len()));
        }
    }
}
