//! rosbag2 bag directories in MCAP, without ROS.
//!
//! A bag is a directory `DIR/` holding `DIR_0.mcap`, `DIR_1.mcap`, … and `metadata.yaml`,
//! laid out the way rosbag2's MCAP storage plugin (`rosbag2_storage_mcap`, ROS 2 Jazzy)
//! writes it, so `ros2 bag info|play DIR` on a ROS 2 machine and Foxglove open it.
//!
//! # On-disk format
//!
//! Each `.mcap` file:
//! - header profile `ros2`; library `rosbag2-mcap/<version> (mcap-rust)`;
//! - one schema per message type: name = ROS type (`sensor_msgs/msg/JointState`),
//!   encoding `ros2msg`, data = the full definition text (dependencies appended after
//!   `=====…` / `MSG: pkg/msg/Type` separators, as `cpr_msgs::RosMessage::definition()` gives);
//! - one channel per topic: message encoding `cdr`, metadata `offered_qos_profiles`
//!   (rosbag2's QoS YAML text, see [`offered_qos_yaml`]) and `topic_type_hash` (the type's
//!   RIHS01 hash, [`TopicInfo::type_description_hash`], as `rosbag2_storage_mcap` writes the
//!   topic's `type_description_hash`; empty when the writer does not know it, which rosbag2
//!   accepts);
//! - messages: the CDR payload as on the wire (4-byte encapsulation header included),
//!   log time = receive time, publish time = the sender's stamp where known, sequence as given;
//! - zstd-compressed chunks (default 1 MiB uncompressed, level 1) with chunk CRCs, message
//!   indexes, and a summary (schemas, channels, statistics, chunk and metadata indexes);
//! - before the summary, a metadata record `rosbag2` with key `serialized_metadata`: the bag's
//!   `BagMetadata` YAML (the body of `metadata.yaml` without its top key), as rosbag2 writes it.
//!
//! The chunk compression is MCAP-internal, so `metadata.yaml` has empty `compression_format`
//! and `compression_mode` (rosbag2's own file compression is not used).
//!
//! `metadata.yaml` (`rosbag2_bagfile_information`, version 9, storage `mcap`, times in
//! nanoseconds, topics with QoS as a YAML list and their `type_description_hash`, `files`,
//! `custom_data: ~`, `ros_distro: jazzy`)
//! is written with a temporary file and a rename, at [`BagWriter::finish`] and at every split
//! (then listing only the finished files), so a killed recorder leaves a usable bag for the
//! files it completed.
//!
//! # Crash safety
//!
//! Schemas and channels live inside chunks, so every byte a reader trusts is covered by a chunk
//! CRC. [`BagWriter::flush`] closes the open chunk and hands it to the kernel: after `kill -9`
//! at most the data since the last flush (one chunk) is lost. [`recover`] rewrites each file
//! without a summary from its complete chunks (temporary file, then rename) and writes
//! `metadata.yaml`.
//!
//! # Reading
//!
//! [`BagReader`] streams a directory (files in `metadata.yaml` order, then any other `*.mcap`
//! in numeric order) or one `.mcap` file. It frames top-level records itself (so it knows exact
//! byte offsets) and hands each chunk to `mcap::sans_io::LinearReader`, which decompresses it
//! and checks its CRC before any of its messages are yielded. Memory stays at about one chunk.
//! A truncated or corrupt file ends iteration with [`BagReader::damage`] naming the file, the
//! offset of the record where reading stopped and why; it never panics.

mod read;
mod recover;
mod write;
mod yaml;

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use read::{bag_info, BagReader};
pub use recover::{recover, RecoverReport, RecoveredFile};
pub use write::BagWriter;
pub use yaml::{offered_qos_yaml, read_metadata_yaml, MetadataFile, MetadataYaml, QosProfile};

/// The `ros_distro` written into `metadata.yaml`.
pub const ROS_DISTRO: &str = "jazzy";
/// The `version` of `metadata.yaml` written (rosbag2 in Jazzy writes 9).
pub const METADATA_VERSION: i64 = 9;

/// One topic of a bag (rosbag2's TopicMetadata).
#[derive(Clone, Debug, PartialEq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/cpr/joint_states`.
    pub name: String,
    /// ROS type, e.g. `sensor_msgs/msg/JointState`.
    pub type_name: String,
    /// Full `ros2msg` definition text.
    pub definition: String,
    /// rosbag2's QoS YAML text ("" allowed).
    pub offered_qos_profiles: String,
    /// The type's RIHS01 hash (`RIHS01_<64 hex digits>`, REP 2011), as rosbag2 stores it
    /// (`type_description_hash` in metadata.yaml, `topic_type_hash` in the MCAP channel);
    /// "" if unknown.
    pub type_description_hash: String,
}

/// How a [`BagWriter`] chunks, compresses and splits.
#[derive(Clone, Debug)]
pub struct WriterOptions {
    /// Start a new `.mcap` file once the current one holds this many bytes.
    pub split_max_bytes: Option<u64>,
    /// Start a new `.mcap` file once its messages span this much log time (ns).
    pub split_max_duration_ns: Option<u64>,
    /// Uncompressed bytes per chunk (default 1 MiB).
    pub chunk_size: u64,
    /// zstd level (default 1, fast; clamped to 1..=22).
    pub zstd_level: i32,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            split_max_bytes: None,
            split_max_duration_ns: None,
            chunk_size: 1024 * 1024,
            zstd_level: 1,
        }
    }
}

/// Handle of a topic registered with [`BagWriter::add_topic`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TopicId(pub u16);

/// One message read back from a bag.
#[derive(Clone, Debug)]
pub struct BagMessage {
    pub topic: Arc<TopicInfo>,
    pub sequence: u32,
    /// Receive time (ns since the epoch).
    pub log_time_ns: u64,
    /// Sender's stamp (ns since the epoch).
    pub publish_time_ns: u64,
    /// CDR payload including its 4-byte encapsulation header.
    pub data: Vec<u8>,
}

/// Where and why reading stopped early.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Damage {
    pub file: PathBuf,
    /// Byte offset of the record (or chunk) that could not be read.
    pub offset: u64,
    pub reason: String,
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: stopped at byte {}: {}",
            self.file.display(),
            self.offset,
            self.reason
        )
    }
}

/// Facts about one `.mcap` file of a bag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileInfo {
    pub path: PathBuf,
    pub bytes: u64,
    pub message_count: u64,
    /// Earliest log time (0 if the file has no messages).
    pub start_ns: u64,
    /// Latest log time (0 if the file has no messages).
    pub end_ns: u64,
}

/// `ros2 bag info`-like facts about a bag.
#[derive(Clone, Debug)]
pub struct BagInfo {
    pub files: Vec<FileInfo>,
    pub start_ns: u64,
    pub end_ns: u64,
    pub message_count: u64,
    pub bytes: u64,
    /// MCAP chunk compression: `zstd`, `none`, or several joined by `,`.
    pub compression: String,
    pub topics: Vec<(TopicInfo, u64)>,
    /// The first damage met while scanning files without a summary.
    pub damage: Option<Damage>,
}

/// What [`BagWriter::finish`] wrote.
#[derive(Clone, Debug)]
pub struct BagSummary {
    pub dir: PathBuf,
    pub files: Vec<FileInfo>,
    pub message_count: u64,
    pub start_ns: u64,
    pub end_ns: u64,
    /// Total bytes of the `.mcap` files.
    pub bytes: u64,
    pub topics: Vec<(TopicInfo, u64)>,
}

/// Error with a one-line Display naming the path and what was wrong.
#[derive(Debug)]
pub struct BagError {
    path: PathBuf,
    message: String,
    io_kind: Option<std::io::ErrorKind>,
}

impl BagError {
    pub(crate) fn new(path: &Path, message: impl Into<String>) -> BagError {
        BagError {
            path: path.to_path_buf(),
            message: message.into(),
            io_kind: None,
        }
    }

    pub(crate) fn io(path: &Path, what: &str, err: &std::io::Error) -> BagError {
        BagError {
            path: path.to_path_buf(),
            message: format!("{what}: {err}"),
            io_kind: Some(err.kind()),
        }
    }

    pub(crate) fn mcap(path: &Path, what: &str, err: &mcap::McapError) -> BagError {
        match err {
            mcap::McapError::Io(e) => BagError::io(path, what, e),
            other => BagError::new(path, format!("{what}: {other}")),
        }
    }

    /// The file or directory the error is about.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What went wrong (without the path).
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The OS error kind, if an I/O call failed.
    pub fn io_kind(&self) -> Option<std::io::ErrorKind> {
        self.io_kind
    }
}

impl fmt::Display for BagError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

impl std::error::Error for BagError {}

/// Base name of a bag directory, used for its file names (`<name>_<n>.mcap`).
pub(crate) fn bag_name(dir: &Path) -> String {
    dir.file_name()
        .and_then(|n| n.to_str())
        .filter(|n| !n.is_empty() && *n != "." && *n != "..")
        .map(str::to_string)
        .or_else(|| {
            std::fs::canonicalize(dir)
                .ok()
                .and_then(|p| p.file_name().and_then(|n| n.to_str()).map(str::to_string))
        })
        .unwrap_or_else(|| "bag".to_string())
}
