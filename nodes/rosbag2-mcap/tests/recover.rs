//! Recovery after the writer died: every flushed chunk is kept, summary and metadata.yaml
//! are rewritten, and a second recovery changes nothing.

mod common;

use common::*;
use rosbag2_mcap::{bag_info, read_metadata_yaml, recover, BagReader, BagWriter, WriterOptions};

#[test]
fn recover_after_a_kill_keeps_every_flushed_message() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("crash");
    let copy = tmp.path().join("snapshot");
    std::fs::create_dir(&copy).unwrap();
    let mut w = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let mut at_flush = (0usize, 0u64);
    let expected = write_stream(&mut w, 2000, 300, |w, n| {
        if n > 2000 && at_flush.0 == 0 {
            // The file as a kill -9 right after this flush would leave it.
            std::fs::copy(dir.join("crash_0.mcap"), copy.join("snapshot_0.mcap")).unwrap();
            at_flush = (n, w.bytes_written());
        }
    });
    w.finish().unwrap();
    let (flushed, size) = at_flush;
    assert_eq!(
        std::fs::metadata(copy.join("snapshot_0.mcap"))
            .unwrap()
            .len(),
        size
    );

    // Before recovery: readable up to the end of the flushed data, then reported.
    let (got, damage) = read_all(&copy);
    assert_eq!(got[..], expected[..flushed]);
    assert_eq!(damage.unwrap().offset, size);

    let report = recover(&copy).unwrap();
    assert_eq!(report.rewritten(), 1);
    assert_eq!(report.message_count, flushed as u64);
    let f = &report.files[0];
    assert!(f.rewritten);
    assert_eq!(f.messages_kept, flushed as u64);
    assert_eq!(f.bytes_before, size);
    let lost = f.damage.as_ref().unwrap();
    assert_eq!(lost.offset, size, "loss starts where the file ends");

    let (got, damage) = read_all(&copy);
    assert!(damage.is_none(), "{damage:?}");
    assert_eq!(got[..], expected[..flushed]);
    let bytes = std::fs::read(copy.join("snapshot_0.mcap")).unwrap();
    let s = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary written");
    assert_eq!(s.stats.unwrap().message_count, flushed as u64);
    assert!(s.metadata_indexes.iter().any(|m| m.name == "rosbag2"));
    let m = read_metadata_yaml(&copy).unwrap();
    assert_eq!(m.message_count, flushed as u64);
    assert_eq!(m.relative_file_paths, vec!["snapshot_0.mcap"]);
    assert_eq!(m.starting_time_ns, expected[0].log_time_ns);
    assert_eq!(
        m.duration_ns,
        expected[flushed - 1].log_time_ns - expected[0].log_time_ns
    );
    assert_eq!(m.topics[0].0, {
        let mut t = joint_topic();
        t.definition.clear();
        t
    });

    // Idempotent.
    let again = recover(&copy).unwrap();
    assert_eq!(again.rewritten(), 0);
    assert_eq!(again.message_count, flushed as u64);
}

#[test]
fn recover_a_split_bag_killed_mid_file() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("split");
    let mut w = writer_splitting_every_second(&dir);
    let mut flushed = 0;
    let expected = write_stream(&mut w, 2450, 100, |_, n| flushed = n);
    std::mem::forget(w); // kill -9
    let report = recover(&dir).unwrap();
    assert_eq!(report.files.len(), 3);
    assert_eq!(
        report.files.iter().map(|f| f.rewritten).collect::<Vec<_>>(),
        vec![false, false, true]
    );
    assert_eq!(report.message_count, flushed as u64);
    let m = read_metadata_yaml(&dir).unwrap();
    assert_eq!(
        m.relative_file_paths,
        vec!["split_0.mcap", "split_1.mcap", "split_2.mcap"]
    );
    assert_eq!(
        m.files.iter().map(|f| f.message_count).collect::<Vec<_>>(),
        vec![1250, 1250, flushed as u64 - 2500]
    );
    let (got, damage) = read_all(&dir);
    assert!(damage.is_none());
    assert_eq!(got[..], expected[..flushed]);
    let info = bag_info(&dir).unwrap();
    assert_eq!(info.message_count, flushed as u64);
    assert!(info.damage.is_none());
}

#[test]
fn recover_a_file_killed_before_its_first_chunk() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("early");
    let mut w = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    w.add_topic(&joint_topic()).unwrap();
    w.write(rosbag2_mcap::TopicId(0), 0, T0, T0, &[0, 1, 0, 0])
        .unwrap();
    std::mem::forget(w); // nothing flushed: only what the 256 KiB buffer let through (none)
    let report = recover(&dir).unwrap();
    assert_eq!(report.message_count, 0);
    assert!(report.files[0].rewritten);
    let mut r = BagReader::open(&dir).unwrap();
    assert!(r.next().is_none());
    assert!(r.damage().is_none());
    assert_eq!(read_metadata_yaml(&dir).unwrap().message_count, 0);
}

#[test]
fn append_after_a_kill_recovers_and_continues_the_bag_as_a_new_split() {
    // A recorder killed mid-file, then started again on the same directory (as the launcher
    // restarts it): the dead one's flushed messages are kept and the new ones follow in a
    // new file; metadata.yaml lists both; a reader sees one bag.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut w = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let mut flushed = 0;
    let first = write_stream(&mut w, 1000, 250, |_, n| flushed = n);
    std::mem::forget(w); // kill -9 after the last flush: the tail after it is lost
    let (mut w, report) = BagWriter::append(&dir, WriterOptions::default()).unwrap();
    let report = report.expect("an existing bag is recovered");
    assert_eq!(report.message_count, flushed as u64);
    assert_eq!(w.message_count(), flushed as u64);
    // The new recorder writes the same topics on (plus a new one) from where time goes on.
    let second = write_stream(&mut w, 500, 0, |_, _| {});
    let extra = w
        .add_topic(&common::topic::<cpr_msgs::std_msgs::Bool>(
            "/cpr/estop",
            true,
        ))
        .unwrap();
    w.write(
        extra,
        0,
        T0 + 2_000_000_000,
        T0 + 2_000_000_000,
        &[0, 1, 0, 0, 1],
    )
    .unwrap();
    let summary = w.finish().unwrap();
    assert_eq!(
        summary.message_count,
        flushed as u64 + second.len() as u64 + 1
    );
    let m = read_metadata_yaml(&dir).unwrap();
    assert_eq!(m.relative_file_paths, vec!["run_0.mcap", "run_1.mcap"]);
    assert_eq!(m.message_count, summary.message_count);
    let joint_count = m
        .topics
        .iter()
        .find(|(t, _)| t.name == "/cpr/joint_states")
        .map(|(_, n)| *n);
    let expected_joints = first[..flushed]
        .iter()
        .chain(&second)
        .filter(|e| e.topic == "/cpr/joint_states")
        .count() as u64;
    assert_eq!(joint_count, Some(expected_joints));
    assert!(m
        .topics
        .iter()
        .any(|(t, n)| t.name == "/cpr/estop" && *n == 1));
    let (got, damage) = read_all(&dir);
    assert!(damage.is_none(), "{damage:?}");
    assert_eq!(got.len() as u64, summary.message_count);
    assert_eq!(got[..flushed], first[..flushed]);
    assert_eq!(got[flushed..flushed + second.len()], second[..]);
}

#[test]
fn append_to_a_missing_or_empty_directory_starts_a_new_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let (w, report) = BagWriter::append(&tmp.path().join("new"), WriterOptions::default()).unwrap();
    assert!(report.is_none());
    w.finish().unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let (w, report) = BagWriter::append(&empty, WriterOptions::default()).unwrap();
    assert!(report.is_none());
    assert_eq!(w.files()[0].file_name().unwrap(), "empty_0.mcap");
}
