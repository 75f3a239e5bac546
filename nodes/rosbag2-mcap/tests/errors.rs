//! I/O failures surface as one-line errors naming the path, never as panics.

mod common;

use common::*;
use rosbag2_mcap::{BagReader, BagWriter, WriterOptions};

#[test]
fn unwritable_directory_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let target = file.join("bag");
    let e = BagWriter::create(&target, WriterOptions::default())
        .err()
        .unwrap();
    let msg = e.to_string();
    assert!(msg.contains(&*target.to_string_lossy()), "{msg}");
    assert!(msg.contains("cannot create bag directory"), "{msg}");
    assert!(msg.contains("Not a directory"), "{msg}");
    assert!(!msg.contains('\n'));

    // Even root cannot create directories in sysfs.
    if std::path::Path::new("/sys/kernel").is_dir() {
        let target = std::path::Path::new("/sys/kernel/rosbag2-mcap-test-bag");
        let msg = BagWriter::create(target, WriterOptions::default())
            .err()
            .unwrap()
            .to_string();
        assert!(
            msg.starts_with("/sys/kernel/rosbag2-mcap-test-bag: cannot create bag directory"),
            "{msg}"
        );
    }

    // A non-empty directory is refused (it may hold another bag).
    let busy = tmp.path().join("busy");
    std::fs::create_dir(&busy).unwrap();
    std::fs::write(busy.join("other.txt"), b"x").unwrap();
    let msg = BagWriter::create(&busy, WriterOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("busy") && msg.contains("not empty"), "{msg}");

    let missing = tmp.path().join("no-such-bag");
    let msg = BagReader::open(&missing).err().unwrap().to_string();
    assert!(
        msg.contains("no-such-bag") && msg.contains("No such file"),
        "{msg}"
    );
    let msg = BagReader::open(tmp.path()).err().unwrap().to_string();
    assert!(msg.contains("no .mcap files"), "{msg}");
}

const CHILD_ENV: &str = "ROSBAG2_MCAP_FULL_DISK_DIR";

/// Runs in a child process: the file size limit stands in for a full disk.
#[test]
#[ignore = "run by full_disk_is_an_error_not_a_panic in a child process"]
fn full_disk_child() {
    let Ok(dir) = std::env::var(CHILD_ENV) else {
        panic!("{CHILD_ENV} not set: this test only runs as a child");
    };
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
        let lim = libc::rlimit {
            rlim_cur: 200 * 1024,
            rlim_max: libc::RLIM_INFINITY,
        };
        assert_eq!(libc::setrlimit(libc::RLIMIT_FSIZE, &lim), 0);
    }
    let mut w = BagWriter::create(std::path::Path::new(&dir), WriterOptions::default()).unwrap();
    let id = w.add_topic(&joint_topic()).unwrap();
    let mut failure = None;
    for i in 0..1_000_000u64 {
        let data = cpr_msgs::cdr::to_payload(&joint_state(i)).unwrap();
        let r = w.write(id, i as u32, T0 + i, T0 + i, &data);
        let r = r.and_then(|_| if i % 100 == 99 { w.flush() } else { Ok(()) });
        if let Err(e) = r {
            failure = Some(e);
            break;
        }
    }
    let e = failure.expect("the size limit must stop the writer");
    println!("FIRST: {e}");
    println!("KIND: {:?}", e.io_kind());
    let again = w.write(id, 0, T0, T0, &[0, 1, 0, 0]).unwrap_err();
    println!("AGAIN: {again}");
    match w.finish() {
        Ok(_) => println!("FINISH: ok"),
        Err(e) => println!("FINISH: {e}"),
    }
}

#[test]
fn full_disk_is_an_error_not_a_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("full");
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "full_disk_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "child failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = |tag: &str| {
        stdout
            .lines()
            .find_map(|l| l.find(tag).map(|i| &l[i + tag.len()..]))
            .unwrap_or_else(|| panic!("no {tag} in {stdout}"))
            .to_string()
    };
    let first = line("FIRST: ");
    assert!(first.contains("full_0.mcap"), "{first}");
    assert!(first.contains("File too large"), "{first}");
    assert_eq!(line("KIND: "), "Some(FileTooLarge)");
    assert!(line("AGAIN: ").contains("earlier error"));
    assert!(line("FINISH: ").contains("earlier error"));
    // What reached the disk is still readable up to the last whole chunk.
    let (got, _damage) = read_all(&dir);
    assert!(!got.is_empty());
}
