//! rosbag2 YAML: `metadata.yaml` (written by hand, parsed with yaml-rust2) and QoS profiles.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use yaml_rust2::{Yaml, YamlLoader};

use crate::{BagError, TopicInfo, METADATA_VERSION, ROS_DISTRO};

/// One offered QoS profile, for [`offered_qos_yaml`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QosProfile {
    /// `reliable` (else `best_effort`).
    pub reliable: bool,
    /// `transient_local` (else `volatile`).
    pub transient_local: bool,
    /// `keep_last` with this depth; `None` = `keep_all`.
    pub keep_last: Option<u32>,
}

/// rosbag2's "infinite" duration (RMW_DURATION_INFINITE) as `sec`, `nsec`.
const INFINITE: (u64, u64) = (9_223_372_036, 854_775_807);

/// The `offered_qos_profiles` YAML text rosbag2 (metadata version 9) stores for these
/// publisher profiles; deadline, lifespan and liveliness lease are infinite, liveliness
/// automatic. Empty input gives "".
pub fn offered_qos_yaml(profiles: &[QosProfile]) -> String {
    let mut out = String::new();
    for p in profiles {
        let (history, depth) = match p.keep_last {
            Some(d) => ("keep_last", d),
            None => ("keep_all", 0),
        };
        let _ = writeln!(out, "- history: {history}");
        let _ = writeln!(out, "  depth: {depth}");
        let reliability = if p.reliable {
            "reliable"
        } else {
            "best_effort"
        };
        let _ = writeln!(out, "  reliability: {reliability}");
        let durability = if p.transient_local {
            "transient_local"
        } else {
            "volatile"
        };
        let _ = writeln!(out, "  durability: {durability}");
        for key in ["deadline", "lifespan"] {
            let _ = writeln!(
                out,
                "  {key}:\n    sec: {}\n    nsec: {}",
                INFINITE.0, INFINITE.1
            );
        }
        let _ = writeln!(out, "  liveliness: automatic");
        let _ = writeln!(
            out,
            "  liveliness_lease_duration:\n    sec: {}\n    nsec: {}",
            INFINITE.0, INFINITE.1
        );
        let _ = writeln!(out, "  avoid_ros_namespace_conventions: false");
    }
    if out.ends_with('\n') {
        out.pop();
    }
    out
}

/// One file of a bag as metadata.yaml lists it (internal model, path relative to the bag).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct FileMeta {
    pub rel: String,
    pub start_ns: u64,
    pub end_ns: u64,
    pub count: u64,
}

/// Start and end over files that hold messages (0, 0 if none).
pub(crate) fn span(files: &[FileMeta]) -> (u64, u64) {
    let mut it = files.iter().filter(|f| f.count > 0);
    match it.next() {
        None => (0, 0),
        Some(first) => it.fold((first.start_ns, first.end_ns), |(s, e), f| {
            (s.min(f.start_ns), e.max(f.end_ns))
        }),
    }
}

/// A YAML double-quoted string.
pub(crate) fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                let _ = write!(out, "\\x{:02x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A string YAML reads back as the same string without quotes.
fn is_plain(s: &str) -> bool {
    let mut chars = s.chars();
    let first_ok = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    let special = matches!(
        s.to_ascii_lowercase().as_str(),
        "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "y" | "n"
    );
    first_ok && !special && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn scalar(y: &Yaml) -> Option<String> {
    Some(match y {
        Yaml::String(s) if is_plain(s) => s.clone(),
        Yaml::String(s) => quote(s),
        Yaml::Integer(i) => i.to_string(),
        Yaml::Real(r) => r.clone(),
        Yaml::Boolean(b) => b.to_string(),
        Yaml::Null => "~".to_string(),
        Yaml::Hash(h) if h.is_empty() => "{}".to_string(),
        Yaml::Array(a) if a.is_empty() => "[]".to_string(),
        Yaml::Hash(_) | Yaml::Array(_) => return None,
        Yaml::Alias(_) | Yaml::BadValue => "~".to_string(),
    })
}

fn key(y: &Yaml) -> String {
    match y {
        Yaml::String(s)
            if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') =>
        {
            s.clone()
        }
        other => scalar(other).unwrap_or_else(|| "~".to_string()),
    }
}

/// Emits a parsed YAML node in block style at `indent` spaces.
fn emit_block(y: &Yaml, indent: usize, out: &mut String) {
    let pad = " ".repeat(indent);
    match y {
        Yaml::Hash(h) => {
            for (k, v) in h {
                match scalar(v) {
                    Some(s) => {
                        let _ = writeln!(out, "{pad}{}: {s}", key(k));
                    }
                    None => {
                        let _ = writeln!(out, "{pad}{}:", key(k));
                        emit_block(v, indent + 2, out);
                    }
                }
            }
        }
        Yaml::Array(a) => {
            for item in a {
                match scalar(item) {
                    Some(s) => {
                        let _ = writeln!(out, "{pad}- {s}");
                    }
                    None => {
                        let mut inner = String::new();
                        emit_block(item, indent + 2, &mut inner);
                        // Put the first line of the nested block on the "- " line.
                        out.push_str(&pad);
                        out.push_str("- ");
                        out.push_str(&inner[indent + 2..]);
                    }
                }
            }
        }
        other => {
            let _ = writeln!(out, "{pad}{}", scalar(other).unwrap_or_default());
        }
    }
}

/// The QoS YAML text as a nested YAML list at `indent` (after `offered_qos_profiles:`).
fn qos_block(text: &str, indent: usize) -> String {
    let parsed = YamlLoader::load_from_str(text).ok();
    match parsed.as_ref().and_then(|docs| docs.first()) {
        Some(y @ Yaml::Array(a)) if !a.is_empty() => {
            let mut out = String::from("\n");
            emit_block(y, indent, &mut out);
            out.pop();
            out
        }
        _ => " []".to_string(),
    }
}

/// A type hash as rosbag2 writes it: plain (`RIHS01_…`) when it is one, else quoted (`""`).
fn hash_scalar(hash: &str) -> String {
    let plain = hash.starts_with("RIHS01_")
        && hash.len() == 7 + 64
        && hash[7..].bytes().all(|b| b.is_ascii_hexdigit());
    if plain {
        hash.to_string()
    } else {
        quote(hash)
    }
}

/// The BagMetadata mapping (without the `rosbag2_bagfile_information` key) at `indent`.
pub(crate) fn metadata_body(
    files: &[FileMeta],
    topics: &[(TopicInfo, u64)],
    indent: usize,
) -> String {
    let p = " ".repeat(indent);
    let (start, end) = span(files);
    let count: u64 = files.iter().map(|f| f.count).sum();
    let mut o = String::new();
    let _ = writeln!(o, "{p}version: {METADATA_VERSION}");
    let _ = writeln!(o, "{p}storage_identifier: mcap");
    let _ = writeln!(o, "{p}duration:\n{p}  nanoseconds: {}", end - start);
    let _ = writeln!(
        o,
        "{p}starting_time:\n{p}  nanoseconds_since_epoch: {start}"
    );
    let _ = writeln!(o, "{p}message_count: {count}");
    if topics.is_empty() {
        let _ = writeln!(o, "{p}topics_with_message_count: []");
    } else {
        let _ = writeln!(o, "{p}topics_with_message_count:");
        for (t, n) in topics {
            let _ = writeln!(o, "{p}  - topic_metadata:");
            let _ = writeln!(o, "{p}      name: {}", quote(&t.name));
            let _ = writeln!(o, "{p}      type: {}", quote(&t.type_name));
            let _ = writeln!(o, "{p}      serialization_format: cdr");
            let _ = writeln!(
                o,
                "{p}      offered_qos_profiles:{}",
                qos_block(&t.offered_qos_profiles, indent + 8)
            );
            let _ = writeln!(
                o,
                "{p}      type_description_hash: {}",
                hash_scalar(&t.type_description_hash)
            );
            let _ = writeln!(o, "{p}    message_count: {n}");
        }
    }
    let _ = writeln!(o, "{p}compression_format: \"\"");
    let _ = writeln!(o, "{p}compression_mode: \"\"");
    if files.is_empty() {
        let _ = writeln!(o, "{p}relative_file_paths: []");
        let _ = writeln!(o, "{p}files: []");
    } else {
        let _ = writeln!(o, "{p}relative_file_paths:");
        for f in files {
            let _ = writeln!(o, "{p}  - {}", quote(&f.rel));
        }
        let _ = writeln!(o, "{p}files:");
        for f in files {
            let (s, e) = if f.count > 0 {
                (f.start_ns, f.end_ns)
            } else {
                (0, 0)
            };
            let _ = writeln!(o, "{p}  - path: {}", quote(&f.rel));
            let _ = writeln!(
                o,
                "{p}    starting_time:\n{p}      nanoseconds_since_epoch: {s}"
            );
            let _ = writeln!(o, "{p}    duration:\n{p}      nanoseconds: {}", e - s);
            let _ = writeln!(o, "{p}    message_count: {}", f.count);
        }
    }
    let _ = writeln!(o, "{p}custom_data: ~");
    let _ = writeln!(o, "{p}ros_distro: {ROS_DISTRO}");
    o
}

/// Writes `dir/metadata.yaml` atomically (temporary file, then rename).
pub(crate) fn write_metadata_yaml(
    dir: &Path,
    files: &[FileMeta],
    topics: &[(TopicInfo, u64)],
) -> Result<(), BagError> {
    let text = format!(
        "rosbag2_bagfile_information:\n{}",
        metadata_body(files, topics, 2)
    );
    let path = dir.join("metadata.yaml");
    let tmp = dir.join(".metadata.yaml.tmp");
    std::fs::write(&tmp, text.as_bytes())
        .map_err(|e| BagError::io(&tmp, "cannot write metadata", &e))?;
    std::fs::rename(&tmp, &path).map_err(|e| BagError::io(&path, "cannot write metadata", &e))
}

/// One entry of `files` in metadata.yaml.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MetadataFile {
    pub path: String,
    pub starting_time_ns: u64,
    pub duration_ns: u64,
    pub message_count: u64,
}

/// A parsed `metadata.yaml` (the fields this crate writes).
#[derive(Clone, Debug, PartialEq)]
pub struct MetadataYaml {
    pub version: i64,
    pub storage_identifier: String,
    pub duration_ns: u64,
    pub starting_time_ns: u64,
    pub message_count: u64,
    /// Topics with their counts; `definition` is empty (metadata.yaml has none) and
    /// `offered_qos_profiles` is the QoS list re-emitted as YAML text ("" if empty).
    pub topics: Vec<(TopicInfo, u64)>,
    pub compression_format: String,
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    pub files: Vec<MetadataFile>,
    pub ros_distro: String,
}

fn get_u64(y: &Yaml, what: &str) -> Result<u64, String> {
    match y {
        Yaml::Integer(i) if *i >= 0 => Ok(*i as u64),
        Yaml::String(s) | Yaml::Real(s) => s.parse().map_err(|_| format!("{what} is not a count")),
        _ => Err(format!("{what} missing or not a non-negative integer")),
    }
}

fn get_str(y: &Yaml, what: &str) -> Result<String, String> {
    match y {
        Yaml::String(s) => Ok(s.clone()),
        Yaml::Integer(i) => Ok(i.to_string()),
        Yaml::Real(r) => Ok(r.clone()),
        Yaml::Boolean(b) => Ok(b.to_string()),
        Yaml::Null => Ok(String::new()),
        _ => Err(format!("{what} missing or not a string")),
    }
}

fn parse_body(root: &Yaml) -> Result<MetadataYaml, String> {
    let m = &root["rosbag2_bagfile_information"];
    if m.is_badvalue() {
        return Err("no rosbag2_bagfile_information mapping".into());
    }
    let version = m["version"].as_i64().ok_or("version missing")?;
    let mut topics = Vec::new();
    if let Some(list) = m["topics_with_message_count"].as_vec() {
        for (i, t) in list.iter().enumerate() {
            let tm = &t["topic_metadata"];
            let what = |f: &str| format!("topics_with_message_count[{i}].{f}");
            let qos = match &tm["offered_qos_profiles"] {
                Yaml::String(s) => s.clone(),
                y @ Yaml::Array(a) if !a.is_empty() => {
                    let mut s = String::new();
                    emit_block(y, 0, &mut s);
                    s.trim_end().to_string()
                }
                _ => String::new(),
            };
            topics.push((
                TopicInfo {
                    name: get_str(&tm["name"], &what("name"))?,
                    type_name: get_str(&tm["type"], &what("type"))?,
                    definition: String::new(),
                    offered_qos_profiles: qos,
                    type_description_hash: get_str(
                        &tm["type_description_hash"],
                        &what("type_description_hash"),
                    )?,
                },
                get_u64(&t["message_count"], &what("message_count"))?,
            ));
        }
    }
    let mut relative_file_paths = Vec::new();
    if let Some(list) = m["relative_file_paths"].as_vec() {
        for p in list {
            relative_file_paths.push(get_str(p, "relative_file_paths")?);
        }
    }
    let mut files = Vec::new();
    if let Some(list) = m["files"].as_vec() {
        for (i, f) in list.iter().enumerate() {
            let what = |k: &str| format!("files[{i}].{k}");
            files.push(MetadataFile {
                path: get_str(&f["path"], &what("path"))?,
                starting_time_ns: get_u64(
                    &f["starting_time"]["nanoseconds_since_epoch"],
                    &what("starting_time"),
                )?,
                duration_ns: get_u64(&f["duration"]["nanoseconds"], &what("duration"))?,
                message_count: get_u64(&f["message_count"], &what("message_count"))?,
            });
        }
    }
    let opt_str = |y: &Yaml| get_str(y, "").unwrap_or_default();
    Ok(MetadataYaml {
        version,
        storage_identifier: get_str(&m["storage_identifier"], "storage_identifier")?,
        duration_ns: get_u64(&m["duration"]["nanoseconds"], "duration")?,
        starting_time_ns: get_u64(
            &m["starting_time"]["nanoseconds_since_epoch"],
            "starting_time",
        )?,
        message_count: get_u64(&m["message_count"], "message_count")?,
        topics,
        compression_format: opt_str(&m["compression_format"]),
        compression_mode: opt_str(&m["compression_mode"]),
        relative_file_paths,
        files,
        ros_distro: opt_str(&m["ros_distro"]),
    })
}

/// Reads `metadata.yaml` of a bag directory (or the file itself if `path` is the yaml).
pub fn read_metadata_yaml(path: &Path) -> Result<MetadataYaml, BagError> {
    let file: PathBuf = if path.is_dir() {
        path.join("metadata.yaml")
    } else {
        path.to_path_buf()
    };
    let text = std::fs::read_to_string(&file)
        .map_err(|e| BagError::io(&file, "cannot read metadata", &e))?;
    let docs = YamlLoader::load_from_str(&text)
        .map_err(|e| BagError::new(&file, format!("not valid YAML: {e}")))?;
    let root = docs
        .first()
        .ok_or_else(|| BagError::new(&file, "empty metadata file"))?;
    parse_body(root).map_err(|e| BagError::new(&file, format!("not rosbag2 metadata: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qos_text_round_trips_through_metadata_yaml() {
        let qos = offered_qos_yaml(&[QosProfile {
            reliable: true,
            transient_local: false,
            keep_last: Some(10),
        }]);
        let topics = vec![(
            TopicInfo {
                name: "/a \"b\"".into(),
                type_name: "std_msgs/msg/String".into(),
                definition: "string data".into(),
                offered_qos_profiles: qos.clone(),
                type_description_hash:
                    "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18".into(),
            },
            3,
        )];
        let files = vec![FileMeta {
            rel: "x_0.mcap".into(),
            start_ns: 1_700_000_000_000_000_000,
            end_ns: 1_700_000_000_500_000_000,
            count: 3,
        }];
        let text = format!(
            "rosbag2_bagfile_information:\n{}",
            metadata_body(&files, &topics, 2)
        );
        let docs = YamlLoader::load_from_str(&text).unwrap();
        let m = parse_body(&docs[0]).unwrap();
        assert_eq!(m.topics[0].0.name, "/a \"b\"");
        assert_eq!(m.topics[0].0.offered_qos_profiles, qos);
        assert_eq!(
            m.topics[0].0.type_description_hash,
            topics[0].0.type_description_hash
        );
        // Written plain, as rosbag2 does.
        assert!(text.contains(
            "      type_description_hash: RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18\n"
        ));
        assert_eq!(m.duration_ns, 500_000_000);
        let nested = &docs[0]["rosbag2_bagfile_information"]["topics_with_message_count"][0]
            ["topic_metadata"]["offered_qos_profiles"][0];
        assert_eq!(nested["history"].as_str(), Some("keep_last"));
        assert_eq!(nested["depth"].as_i64(), Some(10));
        assert_eq!(nested["deadline"]["sec"].as_i64(), Some(9_223_372_036));
    }

    #[test]
    fn unparseable_qos_becomes_empty_list() {
        assert_eq!(qos_block("", 8), " []");
        assert_eq!(qos_block(": : [", 8), " []");
    }
}
