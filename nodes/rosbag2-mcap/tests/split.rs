//! Splitting by size and by duration: the files, metadata.yaml, reading across files.

mod common;

use common::*;
use rosbag2_mcap::{bag_info, read_metadata_yaml, BagReader, WriterOptions};

fn file_names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    v.sort_by_key(|n| {
        n.trim_end_matches(".mcap")
            .rsplit('_')
            .next()
            .unwrap()
            .parse::<u32>()
            .unwrap()
    });
    v
}

#[test]
fn split_by_size_keeps_files_near_the_limit_and_reads_in_order() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sized");
    let limit = 48 * 1024;
    let chunk = 16 * 1024;
    let options = WriterOptions {
        split_max_bytes: Some(limit),
        chunk_size: chunk,
        ..Default::default()
    };
    let expected = reference_bag(&dir, 12_000, options);
    let names = file_names(&dir);
    assert!(names.len() >= 4, "expected several files, got {names:?}");
    for (i, n) in names.iter().enumerate() {
        assert_eq!(n, &format!("sized_{i}.mcap"));
    }
    let m = read_metadata_yaml(&dir).unwrap();
    assert_eq!(m.relative_file_paths, names);
    assert_eq!(m.files.len(), names.len());
    assert_eq!(m.message_count, expected.len() as u64);
    assert_eq!(
        m.files.iter().map(|f| f.message_count).sum::<u64>(),
        expected.len() as u64
    );
    assert_eq!(
        m.topics.iter().map(|t| t.1).sum::<u64>(),
        expected.len() as u64
    );
    for (i, n) in names.iter().enumerate() {
        let bytes = std::fs::read(dir.join(n)).unwrap();
        let size = bytes.len() as u64;
        if i + 1 < names.len() {
            // Split when a closed chunk reaches the limit: at most one chunk (compressed, so
            // under `chunk` bytes) plus the summary past it.
            assert!(size >= limit, "{n}: {size} < {limit}");
            assert!(
                size < limit + chunk + 8 * 1024,
                "{n}: {size} too far past {limit}"
            );
        }
        // Every file is a complete MCAP with both topics and its own rosbag2 record.
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(s.channels.len(), 2, "{n}");
        assert_eq!(
            s.stats.as_ref().unwrap().message_count,
            m.files[i].message_count,
            "{n}"
        );
        assert!(
            s.metadata_indexes.iter().any(|x| x.name == "rosbag2"),
            "{n}"
        );
    }
    let (got, damage) = read_all(&dir);
    assert!(damage.is_none(), "{damage:?}");
    assert_eq!(got, expected);
    let info = bag_info(&dir).unwrap();
    assert_eq!(info.files.len(), names.len());
    assert_eq!(info.message_count, expected.len() as u64);
}

#[test]
fn split_by_duration_starts_a_file_each_second() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("timed");
    let options = WriterOptions {
        split_max_duration_ns: Some(1_000_000_000),
        ..Default::default()
    };
    // 3.5 s at 1 kHz.
    let expected = reference_bag(&dir, 3500, options);
    let m = read_metadata_yaml(&dir).unwrap();
    assert_eq!(
        m.relative_file_paths,
        vec![
            "timed_0.mcap",
            "timed_1.mcap",
            "timed_2.mcap",
            "timed_3.mcap"
        ]
    );
    let counts: Vec<u64> = m.files.iter().map(|f| f.message_count).collect();
    assert_eq!(
        counts,
        vec![1250, 1250, 1250, 625],
        "1000 states + 250 torques per second"
    );
    for (k, f) in m.files.iter().enumerate() {
        assert_eq!(f.starting_time_ns, T0 + 150_000 + k as u64 * 1_000_000_000);
        assert!(f.duration_ns < 1_000_000_000);
    }
    assert_eq!(m.duration_ns, 3_499_000_000);
    let (got, damage) = read_all(&dir);
    assert!(damage.is_none());
    assert_eq!(got, expected);
    let info = bag_info(&dir).unwrap();
    assert_eq!(
        info.files
            .iter()
            .map(|f| f.message_count)
            .collect::<Vec<_>>(),
        counts
    );
    assert_eq!(info.start_ns, T0 + 150_000);
    assert_eq!(info.end_ns, T0 + 150_000 + 3_499_000_000);
}

#[test]
fn a_killed_writer_leaves_metadata_for_the_finished_files() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("killed");
    let mut w = writer_splitting_every_second(&dir);
    let mut flushed = 0;
    let expected = write_stream(&mut w, 2600, 100, |_, n| flushed = n);
    // kill -9: nothing more reaches the file (buffers in this process are lost).
    std::mem::forget(w);
    let m = read_metadata_yaml(&dir).unwrap();
    assert_eq!(
        m.relative_file_paths,
        vec!["killed_0.mcap", "killed_1.mcap"]
    );
    assert_eq!(m.message_count, 2500);
    // The reader also finds the unfinished third file and reads it up to its last chunk.
    let mut r = BagReader::open(&dir).unwrap();
    assert_eq!(r.files().len(), 3);
    let got: Vec<_> = r
        .by_ref()
        .map(|m| (m.topic.name.clone(), m.sequence))
        .collect();
    let damage = r.damage().expect("the unfinished file is reported");
    assert!(damage.file.ends_with("killed_2.mcap"), "{damage}");
    assert!(damage.reason.contains("without a summary"), "{damage}");
    assert_eq!(got.len(), flushed, "all flushed messages, nothing more");
    let want: Vec<_> = expected[..flushed]
        .iter()
        .map(|e| (e.topic.clone(), e.sequence))
        .collect();
    assert_eq!(got, want);
}
