//! `cpr-bag` is the offline tool: nothing of the DDS stack is linked into it (`cpr-bag play`
//! runs the separate program `cpr-play`). Checked on the dependency graph cargo resolves
//! for this crate (`cargo tree -e normal`), so a DDS crate is caught whichever way it comes
//! back: a direct dependency, one of our own crates that grows one, or a third-party crate's
//! feature.

use std::path::Path;
use std::process::Command;

/// Crates of the DDS stack (ros2-client over RustDDS, the async runtime and socket layer
/// they bring, and our crates built on them).
const DDS: [&str; 6] = [
    "rustdds",
    "ros2-client",
    "tokio",
    "mio",
    "cpr-ros",
    "cpr-recorder",
];

#[test]
fn cpr_bag_links_no_dds() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../Cargo.toml");
    // --frozen: no network and no rewrite of Cargo.lock (the build just brought it up to date).
    let out = Command::new(env!("CARGO"))
        .arg("tree")
        .arg("--manifest-path")
        .arg(&workspace)
        .args(["-p", "cpr-bag", "-e", "normal", "--prefix", "none"])
        .args(["--format", "{p}", "--frozen"])
        .output()
        .expect("runs cargo tree");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "cargo tree failed: {stderr}");
    let tree = String::from_utf8_lossy(&out.stdout);
    let crates: std::collections::BTreeSet<&str> = tree
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    // The graph is there: cpr-bag and what it reads bags with.
    for needed in ["cpr-bag", "rosbag2-mcap", "mcap", "cpr-msgs"] {
        assert!(crates.contains(needed), "{needed} not in:\n{tree}");
    }
    let dds: Vec<&&str> = DDS.iter().filter(|c| crates.contains(**c)).collect();
    assert!(
        dds.is_empty(),
        "cpr-bag links the DDS stack again ({dds:?}); `cargo tree -p cpr-bag -e normal -i {}` shows why",
        dds.first().map_or("", |c| **c)
    );
}
