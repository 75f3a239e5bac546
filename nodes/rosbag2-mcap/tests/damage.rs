//! Truncated and corrupted bags: the reader yields a prefix of the messages, reports where it
//! stopped, and never panics.

mod common;

use common::*;
use proptest::prelude::*;
use rosbag2_mcap::{bag_info, BagReader, WriterOptions};

/// (file bytes, expected messages, (chunk end offset, messages before its end time)).
type Sample = (Vec<u8>, Vec<Expected>, Vec<(u64, u64)>);

/// A finished single-file bag with small chunks.
fn sample() -> Sample {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    let expected = reference_bag(
        &dir,
        1200,
        WriterOptions {
            chunk_size: 8 * 1024,
            ..Default::default()
        },
    );
    let bytes = std::fs::read(dir.join("d_0.mcap")).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().unwrap();
    // (end offset of each chunk, messages with log time before the chunk's end time)
    let ends = s
        .chunk_indexes
        .iter()
        .map(|c| {
            let n = expected
                .iter()
                .filter(|e| e.log_time_ns < c.message_end_time)
                .count() as u64;
            (c.chunk_start_offset + c.chunk_length, n)
        })
        .collect();
    (bytes, expected, ends)
}

fn read_bytes(bytes: &[u8]) -> (Vec<Expected>, Option<rosbag2_mcap::Damage>) {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("x.mcap");
    std::fs::write(&p, bytes).unwrap();
    read_all(&p)
}

#[test]
fn truncation_at_many_offsets_keeps_every_complete_chunk() {
    let (bytes, expected, ends) = sample();
    assert!(
        ends.len() >= 10,
        "sample needs several chunks, has {}",
        ends.len()
    );
    let len = bytes.len();
    let mut offsets: Vec<usize> = (0..len).step_by(97).collect();
    offsets.extend(len.saturating_sub(400)..len);
    offsets.extend(0..64);
    for &cut in &offsets {
        let (got, damage) = read_bytes(&bytes[..cut]);
        assert!(got.len() <= expected.len());
        assert_eq!(got[..], expected[..got.len()], "cut at {cut}: not a prefix");
        let damage = damage.unwrap_or_else(|| panic!("cut at {cut}: no damage reported"));
        assert!(
            damage.offset <= cut as u64,
            "cut {cut}: damage at {}",
            damage.offset
        );
        let must = ends
            .iter()
            .filter(|(end, _)| *end <= cut as u64)
            .map(|(_, n)| *n)
            .max()
            .unwrap_or(0);
        assert!(
            got.len() as u64 >= must,
            "cut at {cut}: {} messages, but complete chunks hold {must}",
            got.len()
        );
    }
    // Cut inside the summary: every message is there, the missing footer is reported.
    let data_end = ends.last().unwrap().0 as usize + 200;
    let (got, damage) = read_bytes(&bytes[..data_end.min(len - 10)]);
    assert_eq!(got.len(), expected.len());
    assert!(damage.is_some());
}

#[test]
fn damage_names_file_offset_and_reason() {
    let (bytes, expected, ends) = sample();
    // Cut in the middle of the 4th chunk.
    let cut = ((ends[2].0 + ends[3].0) / 2) as usize;
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("cut.mcap");
    std::fs::write(&p, &bytes[..cut]).unwrap();
    let mut r = BagReader::open(&p).unwrap();
    let n = r.by_ref().count() as u64;
    let d = r.damage().unwrap().clone();
    assert_eq!(d.file, p);
    assert_eq!(
        d.offset,
        ends[2].0 + message_index_bytes(&bytes, ends[2].0),
        "{d}"
    );
    assert!(d.reason.contains("truncated"), "{d}");
    assert!(n >= ends[2].1 && n < expected.len() as u64);
    assert!(d.to_string().contains("cut.mcap"));
    // bag_info scans a file without summary and reports the same damage.
    let info = bag_info(&p).unwrap();
    assert_eq!(info.message_count, n);
    assert_eq!(info.damage.as_ref().unwrap().offset, d.offset);
}

/// Bytes of the message index records right after the chunk ending at `at`.
fn message_index_bytes(bytes: &[u8], at: u64) -> u64 {
    let mut p = at as usize;
    while bytes[p] == 0x07 {
        let len = u64::from_le_bytes(bytes[p + 1..p + 9].try_into().unwrap()) as usize;
        p += 9 + len;
    }
    p as u64 - at
}

#[test]
fn a_corrupt_chunk_opcode_or_length_is_not_skipped_silently() {
    let (bytes, expected, _) = sample_cached();
    let s = mcap::Summary::read(bytes).unwrap().unwrap();
    for c in s.chunk_indexes.iter().skip(1).step_by(3) {
        let at = c.chunk_start_offset as usize;
        // Opcode byte, then the low and a middle byte of the record length.
        for (i, x) in [
            (at, 0x01u8),
            (at, 0x80),
            (at, 0x09),
            (at, 0x0a),
            (at + 1, 0x40),
            (at + 2, 0x01),
        ] {
            let mut b = bytes.clone();
            b[i] ^= x;
            let (got, damage) = read_bytes(&b);
            assert_eq!(
                got[..],
                expected[..got.len()],
                "flip {x:#x} at {i}: not a prefix"
            );
            let d = damage.unwrap_or_else(|| panic!("flip {x:#x} at {i}: no damage"));
            assert_eq!(d.offset, at as u64, "flip {x:#x} at {i}: {d}");
        }
    }
}

#[test]
fn garbage_and_tiny_files_are_reported_not_panicked() {
    for bytes in [&b""[..], &b"\x89MCA"[..], &b"not an mcap file at all"[..]] {
        let (got, damage) = read_bytes(bytes);
        assert!(got.is_empty());
        assert!(damage.is_some());
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(48),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_truncation_and_byte_flips_yield_a_prefix(
        cut in 0.0f64..1.0,
        flips in proptest::collection::vec((0.0f64..1.0, 1u8..=255), 0..6),
    ) {
        let (bytes, expected, _) = sample_cached();
        let mut b = bytes.clone();
        for (pos, x) in &flips {
            let i = ((b.len() as f64 * pos) as usize).min(b.len() - 1);
            b[i] ^= x;
        }
        let keep = if flips.is_empty() { (b.len() as f64 * cut) as usize } else { b.len() };
        let (got, damage) = read_bytes(&b[..keep]);
        prop_assert!(got.len() <= expected.len());
        prop_assert_eq!(&got[..], &expected[..got.len()]);
        if damage.is_none() {
            prop_assert_eq!(got.len(), expected.len());
        }
        // The summary path must not panic either.
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("y.mcap");
        std::fs::write(&p, &b[..keep]).unwrap();
        let _ = bag_info(&p);
        if let Ok(r) = BagReader::open(&p) {
            let _ = r.topics();
        }
    }
}

fn sample_cached() -> &'static Sample {
    static S: std::sync::OnceLock<Sample> = std::sync::OnceLock::new();
    S.get_or_init(sample)
}
