//! The RIHS01 hashes of every type of this crate, and of the ros2msg definitions of its
//! message types, computed by rosbags (`tests/support/type_hash_check.py`, software this
//! project did not write) from the same `.msg` / `.srv` / `.action` texts.
//!
//! Needs python3 with rosbags (`pip install rosbags==0.11.9`); without them these tests
//! fail and say so.

use cpr_msgs::definition::full_definition;
use cpr_msgs::type_hash::{all_type_hashes, type_names};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/support/type_hash_check.py")
}

fn require_rosbags() {
    let ok = Command::new("python3")
        .args(["-c", "import rosbags.typesys"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(
        ok,
        "these tests need python3 with rosbags: run `python3 -m pip install rosbags==0.11.9`"
    );
}

/// Runs the script on this crate's texts with `hashes` on standard input.
fn run(hashes: &str, extra: &[&str]) -> Output {
    require_rosbags();
    let msgs_dir = env!("CARGO_MANIFEST_DIR");
    let mut child = Command::new("python3")
        .arg(script())
        .args([msgs_dir, "-"])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python3");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(hashes.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn hash_lines() -> String {
    all_type_hashes()
        .unwrap()
        .into_iter()
        .map(|(name, hash)| format!("{name} {hash}\n"))
        .collect()
}

/// A fresh directory for this test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cpr-msgs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn rosbags_computes_the_same_hash_for_every_type_and_definition() {
    // The ros2msg definition (MCAP schema) of every message type, as DIR/pkg/kind/Name.msg.
    let dir = scratch("definitions");
    let mut written = 0;
    for name in type_names() {
        let Some(def) = full_definition(&name) else {
            continue; // services, actions and events have no definition of their own
        };
        let path = dir.join(format!("{name}.msg"));
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, def).unwrap();
        written += 1;
    }
    let out = run(&hash_lines(), &["--definitions", dir.to_str().unwrap()]);
    let _ = std::fs::remove_dir_all(&dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "type_hash_check.py failed ({}):\n{stdout}{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let types = type_names().len();
    assert!(
        stdout.contains(&format!(
            ": {types} types from the texts, {written} ros2msg definitions"
        )),
        "{stdout}"
    );
    // Every message, service part and action part has a definition; the 8 services (their
    // events) and the action with its 2 services (and their events) have none.
    assert_eq!(types - written, 8 * 2 + 1 + 2 * 2);
}

#[test]
fn rosbags_check_notices_a_wrong_or_missing_hash() {
    let lines = hash_lines();
    // One hash changed in its last digit.
    let wrong: String = lines
        .lines()
        .map(|l| {
            if l.starts_with("lifecycle_msgs/msg/State ") {
                let flipped = if l.ends_with('0') { '1' } else { '0' };
                format!("{}{flipped}\n", &l[..l.len() - 1])
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let out = run(&wrong, &[]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("lifecycle_msgs/msg/State: rosbags RIHS01_"),
        "{stderr}"
    );
    // One type left out.
    let missing: String = lines
        .lines()
        .filter(|l| !l.starts_with("cpr_msgs/action/Compress_FeedbackMessage "))
        .map(|l| format!("{l}\n"))
        .collect();
    let out = run(&missing, &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("cpr_msgs/action/Compress_FeedbackMessage: rosbags RIHS01_"));
    // Bad input: one line naming it, exit code 2.
    let out = run("not a hash line\n", &[]);
    assert_eq!(out.status.code(), Some(2));
}
