//! Feeds arbitrary bytes to the streaming decoder, in chunks whose sizes come from the
//! input, and checks that it never panics, that its counters add up, and that every
//! frame it yields re-encodes to bytes that were in the input.
//!
//! Run from the crate folder: `cargo +nightly fuzz run decode`.

#![no_main]

use dct0040_protocol::{Decoder, Reply, Request, MAX_FRAME_LEN};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // First byte picks the chunk size (1..=256), the rest is the stream.
    let Some((&first, stream)) = data.split_first() else {
        return;
    };
    let chunk = usize::from(first) + 1;

    let mut decoder = Decoder::new();
    let mut frames_ok = 0u64;
    let mut errors = 0u64;
    for piece in stream.chunks(chunk) {
        for result in decoder.decode(piece) {
            match result {
                Ok(frame) => {
                    frames_ok += 1;
                    let bytes = frame.to_bytes();
                    assert_eq!(bytes.len(), frame.wire_len());
                    assert!(stream.windows(bytes.len()).any(|w| w == &bytes[..]));
                    // Typed layer: decoding is total; what decodes re-encodes identically.
                    if let Ok(req) = Request::decode(&frame) {
                        let mut buf = [0u8; MAX_FRAME_LEN];
                        let n = req.encode(frame.address(), frame.seq(), &mut buf).unwrap();
                        assert_eq!(&buf[..n], &bytes[..]);
                    }
                    if let Ok(rep) = Reply::decode(&frame) {
                        let mut buf = [0u8; MAX_FRAME_LEN];
                        let n = rep.encode(frame.address(), frame.seq(), &mut buf).unwrap();
                        assert_eq!(&buf[..n], &bytes[..]);
                    }
                }
                Err(_) => errors += 1,
            }
        }
        assert!(decoder.buffered_len() < MAX_FRAME_LEN);
    }

    let s = *decoder.stats();
    assert_eq!(s.bytes_fed, stream.len() as u64);
    assert_eq!(s.frames_ok, frames_ok);
    assert_eq!(s.errors(), errors);
    assert_eq!(
        s.bytes_fed,
        s.frame_bytes_ok + s.garbage_bytes_skipped + decoder.buffered_len() as u64
    );
    decoder.discard_partial();
    assert_eq!(decoder.buffered_len(), 0);
});
