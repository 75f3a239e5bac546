//! Stream robustness: any byte stream never panics, never yields a frame that was not
//! in the input with a matching CRC, recovers every intact frame, and keeps counters
//! that add up.

mod common;

use common::valid_frame_bytes;
use dct0040_protocol::{
    crc16_modbus, DecodeError, Decoder, Frame, DECODER_BUFFER_LEN, HEADER_LEN, MAX_FRAME_LEN,
};
use proptest::prelude::*;

/// Everything one decoding run produced.
struct Run {
    frames: Vec<Frame>,
    errors: Vec<DecodeError>,
    decoder: Decoder,
}

/// Feeds `input` in chunks of the given sizes (cycled), then `idle_padding` zero bytes
/// (a quiet line that lets any pending false candidate complete and fail).
fn run(input: &[u8], chunks: &[usize], idle_padding: bool) -> Run {
    let mut decoder = Decoder::new();
    let mut frames = vec![];
    let mut errors = vec![];
    let mut sizes = chunks.iter().copied().filter(|&c| c > 0).cycle();
    let mut rest = input;
    let mut max_buffered = 0;
    while !rest.is_empty() {
        let n = sizes.next().unwrap_or(rest.len()).min(rest.len());
        let (chunk, tail) = rest.split_at(n);
        rest = tail;
        for r in decoder.decode(chunk) {
            match r {
                Ok(f) => frames.push(f),
                Err(e) => errors.push(e),
            }
        }
        max_buffered = max_buffered.max(decoder.buffered_len());
    }
    if idle_padding {
        for r in decoder.decode(&[0u8; MAX_FRAME_LEN]) {
            match r {
                Ok(f) => frames.push(f),
                Err(e) => errors.push(e),
            }
        }
    }
    // Bounded memory: after draining, less than one frame is ever buffered.
    assert!(max_buffered < MAX_FRAME_LEN);
    const _: () = assert!(MAX_FRAME_LEN < DECODER_BUFFER_LEN);
    Run {
        frames,
        errors,
        decoder,
    }
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    needle.is_empty() || haystack.windows(needle.len()).any(|w| w == needle)
}

/// Invariants that hold for any input.
fn check_invariants(input: &[u8], run: &Run, padded: bool) -> Result<(), TestCaseError> {
    let s = *run.decoder.stats();
    let fed = input.len() + if padded { MAX_FRAME_LEN } else { 0 };
    prop_assert_eq!(s.bytes_fed, fed as u64);
    prop_assert_eq!(
        s.bytes_fed,
        s.frame_bytes_ok + s.garbage_bytes_skipped + run.decoder.buffered_len() as u64
    );
    prop_assert_eq!(s.frames_ok, run.frames.len() as u64);
    prop_assert_eq!(
        s.frame_bytes_ok,
        run.frames.iter().map(|f| f.wire_len() as u64).sum::<u64>()
    );
    let count = |p: fn(&DecodeError) -> bool| run.errors.iter().filter(|e| p(e)).count() as u64;
    prop_assert_eq!(
        s.crc_errors,
        count(|e| matches!(e, DecodeError::BadCrc { .. }))
    );
    prop_assert_eq!(
        s.length_errors,
        count(|e| matches!(e, DecodeError::LengthTooLarge { .. }))
    );
    prop_assert_eq!(
        s.unknown_commands,
        count(|e| matches!(e, DecodeError::UnknownCommand { .. }))
    );
    prop_assert_eq!(
        s.payload_length_errors,
        count(|e| matches!(e, DecodeError::PayloadLengthMismatch { .. }))
    );
    prop_assert_eq!(s.errors(), run.errors.len() as u64);
    // What the decoder saw: the input, then the idle zeros (a frame cut just before a CRC
    // byte of 0x00 is completed by them, rightly: those are its bytes on the wire).
    let mut wire = input.to_vec();
    if padded {
        wire.extend([0u8; MAX_FRAME_LEN]);
    }
    for f in &run.frames {
        let bytes = f.to_bytes();
        // The frame's exact bytes were on the wire ...
        prop_assert!(contains(&wire, &bytes), "frame not in input: {:?}", f);
        // ... and their CRC matched.
        let (body, crc) = bytes.split_at(bytes.len() - 2);
        prop_assert_eq!(crc16_modbus(&body[2..]).to_le_bytes(), [crc[0], crc[1]]);
        prop_assert_eq!(usize::from(body[5]), f.payload().len());
        prop_assert!(body.len() >= HEADER_LEN);
    }
    Ok(())
}

fn frame_bytes(run: &Run) -> Vec<Vec<u8>> {
    run.frames.iter().map(|f| f.to_bytes().to_vec()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes_never_panic(
        input in prop::collection::vec(any::<u8>(), 0..3000),
        chunks in prop::collection::vec(0usize..400, 1..8),
    ) {
        let r = run(&input, &chunks, false);
        check_invariants(&input, &r, false)?;
    }

    /// Sync-rich noise: bytes drawn mostly from sync and header-like values.
    #[test]
    fn sync_rich_noise_never_panics(
        input in prop::collection::vec(
            prop_oneof![Just(0xA5u8), Just(0x5A), Just(0x03), Just(0x81), Just(12), Just(42), any::<u8>()],
            0..3000),
        chunks in prop::collection::vec(0usize..100, 1..8),
    ) {
        let r = run(&input, &chunks, true);
        check_invariants(&input, &r, true)?;
    }

    #[test]
    fn truncated_frames_never_panic(
        parts in prop::collection::vec((valid_frame_bytes(), 0usize..80), 0..30),
        chunks in prop::collection::vec(0usize..100, 1..8),
    ) {
        let input: Vec<u8> = parts
            .iter()
            .flat_map(|(f, cut)| f[..(*cut).min(f.len())].to_vec())
            .collect();
        let r = run(&input, &chunks, true);
        check_invariants(&input, &r, true)?;
    }

    /// Every valid frame surrounded by random garbage is recovered, in order.
    #[test]
    fn frames_between_garbage_are_all_recovered(
        parts in prop::collection::vec(
            (prop::collection::vec(any::<u8>(), 0..120), valid_frame_bytes()), 0..25),
        tail in prop::collection::vec(any::<u8>(), 0..120),
        chunks in prop::collection::vec(0usize..200, 1..8),
    ) {
        let mut input = vec![];
        for (garbage, frame) in &parts {
            input.extend(garbage);
            input.extend(frame);
        }
        input.extend(&tail);
        let r = run(&input, &chunks, true);
        check_invariants(&input, &r, true)?;
        let expected: Vec<Vec<u8>> = parts.iter().map(|(_, f)| f.clone()).collect();
        let got = frame_bytes(&r);
        // Expected frames form a subsequence of what was decoded (garbage could, with
        // probability ~2^-40 per position, itself contain a valid frame).
        let mut it = got.iter();
        for e in &expected {
            prop_assert!(it.any(|g| g == e), "frame lost: {:02X?}", e);
        }
    }

    /// A single bit flip loses exactly the frame it hits; all others are recovered.
    #[test]
    fn single_bit_flip_loses_only_the_hit_frame(
        frames in prop::collection::vec(valid_frame_bytes(), 1..20),
        pick in any::<prop::sample::Index>(),
        bit in 0u8..8,
        chunks in prop::collection::vec(0usize..200, 1..8),
    ) {
        let mut input: Vec<u8> = frames.concat();
        let pos = pick.index(input.len());
        input[pos] ^= 1 << bit;
        let r = run(&input, &chunks, true);
        check_invariants(&input, &r, true)?;
        // Which frame was hit.
        let mut start = 0;
        let mut hit = 0;
        for (i, f) in frames.iter().enumerate() {
            if pos >= start && pos < start + f.len() {
                hit = i;
            }
            start += f.len();
        }
        let expected: Vec<Vec<u8>> = frames
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != hit)
            .map(|(_, f)| f.clone())
            .collect();
        prop_assert_eq!(frame_bytes(&r), expected);
        // The hit frame was rejected (CRC-16 detects every single-bit error), unless
        // the flip hit a sync byte, in which case its sync was never seen.
        let hit_start: usize = frames[..hit].iter().map(Vec::len).sum();
        if pos >= hit_start + 2 {
            prop_assert!(r.decoder.stats().errors() >= 1);
        }
    }

    /// Chunking never changes the outcome.
    #[test]
    fn chunking_is_invisible(
        parts in prop::collection::vec(
            (prop::collection::vec(any::<u8>(), 0..40), valid_frame_bytes()), 0..10),
        chunks in prop::collection::vec(1usize..50, 1..8),
    ) {
        let input: Vec<u8> = parts.iter().flat_map(|(g, f)| [g.clone(), f.clone()].concat()).collect();
        let whole = run(&input, &[input.len().max(1)], false);
        let split = run(&input, &chunks, false);
        let bytewise = run(&input, &[1], false);
        prop_assert_eq!(frame_bytes(&whole), frame_bytes(&split));
        prop_assert_eq!(frame_bytes(&whole), frame_bytes(&bytewise));
        prop_assert_eq!(&whole.errors, &split.errors);
        prop_assert_eq!(whole.decoder.stats(), split.decoder.stats());
    }
}

#[test]
fn endless_garbage_does_not_grow_the_buffer() {
    let mut dec = Decoder::new();
    let mut x: u32 = 12345;
    let mut chunk = [0u8; 4096];
    for _ in 0..256 {
        for b in chunk.iter_mut() {
            // xorshift noise, biased towards the sync bytes.
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            *b = match x % 3 {
                0 => 0xA5,
                1 => 0x5A,
                _ => x as u8,
            };
        }
        let _ = dec.decode(&chunk).count();
        assert!(dec.buffered_len() < MAX_FRAME_LEN);
    }
    let s = dec.stats();
    assert_eq!(s.bytes_fed, 256 * 4096);
    assert_eq!(
        s.bytes_fed,
        s.frame_bytes_ok + s.garbage_bytes_skipped + dec.buffered_len() as u64
    );
}
