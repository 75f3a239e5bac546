//! `cpr-bag export`: one CSV file per topic, `<out>/<topic without the leading / and
//! with / replaced by _>.csv` (`/cpr/joint_states` → `cpr_joint_states.csv`).
//!
//! Columns: `log_time_ns`, `publish_time_ns`, then the message's fields flattened and
//! sorted by name at each level (nested messages `header.stamp.sec`, arrays
//! `position.0`, `position.1`, …). The columns are every field any message of the topic has
//! (a first pass over the bag collects them: a /diagnostics array with more statuses or
//! values later in the bag keeps them all), in that order with array indices numerically;
//! a message leaves the cells of fields it lacks empty. SI units as in the messages. A topic of a type this tool does not know gets `sequence` and
//! `bytes` (payload size) instead of fields.

use crate::bag::{for_each, Failure, Pass};
use cpr_msgs::cdr::from_payload;
use cpr_msgs::diagnostic_msgs::DiagnosticArray;
use cpr_msgs::geometry_msgs::{PointStamped, Twist};
use cpr_msgs::rcl_interfaces::Log;
use cpr_msgs::sensor_msgs::JointState;
use cpr_msgs::std_msgs::{Bool, Float64MultiArray};
use cpr_msgs::{ControllerState, CprStatus, JointSetpoint, TaskSetpoint};
use serde_json::Value;
use std::cmp::Ordering;
use std::collections::{BTreeSet, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The CSV file name of a topic.
pub fn file_name(topic: &str) -> String {
    let s: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{}.csv", if s.is_empty() { "topic".into() } else { s })
}

fn decode(type_name: &str, data: &[u8]) -> Option<Result<Value, String>> {
    fn j<T: serde::de::DeserializeOwned + serde::Serialize>(data: &[u8]) -> Result<Value, String> {
        let m: T = from_payload(data).map_err(|e| e.to_string())?;
        serde_json::to_value(&m).map_err(|e| e.to_string())
    }
    Some(match type_name {
        "sensor_msgs/msg/JointState" => j::<JointState>(data),
        "std_msgs/msg/Float64MultiArray" => j::<Float64MultiArray>(data),
        "std_msgs/msg/Bool" => j::<Bool>(data),
        "geometry_msgs/msg/PointStamped" => j::<PointStamped>(data),
        "geometry_msgs/msg/Twist" => j::<Twist>(data),
        "cpr_msgs/msg/TaskSetpoint" => j::<TaskSetpoint>(data),
        "cpr_msgs/msg/JointSetpoint" => j::<JointSetpoint>(data),
        "cpr_msgs/msg/ControllerState" => j::<ControllerState>(data),
        "cpr_msgs/msg/CprStatus" => j::<CprStatus>(data),
        "diagnostic_msgs/msg/DiagnosticArray" => j::<DiagnosticArray>(data),
        "rcl_interfaces/msg/Log" => j::<Log>(data),
        _ => return None,
    })
}

/// Flattens a JSON value into (column, cell) pairs in field order.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    let key = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                flatten(&key(k), x, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&key(&i.to_string()), x, out);
            }
        }
        Value::String(s) => out.push((prefix.to_string(), s.clone())),
        Value::Null => out.push((prefix.to_string(), String::new())),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A column name ordered as the flattened fields are: segment by segment, array indices
/// numerically (`position.2` before `position.10`); the two time columns first.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Column(String);

impl Column {
    fn rank(&self) -> u8 {
        match self.0.as_str() {
            "log_time_ns" => 0,
            "publish_time_ns" => 1,
            _ => 2,
        }
    }
}

impl Ord for Column {
    fn cmp(&self, other: &Self) -> Ordering {
        self.rank().cmp(&other.rank()).then_with(|| {
            let mut a = self.0.split('.');
            let mut b = other.0.split('.');
            loop {
                match (a.next(), b.next()) {
                    (None, None) => return Ordering::Equal,
                    (None, Some(_)) => return Ordering::Less,
                    (Some(_), None) => return Ordering::Greater,
                    (Some(x), Some(y)) => {
                        let o = match (x.parse::<u64>(), y.parse::<u64>()) {
                            (Ok(i), Ok(j)) => i.cmp(&j),
                            _ => x.cmp(y),
                        };
                        if o != Ordering::Equal {
                            return o;
                        }
                    }
                }
            }
        })
    }
}

impl PartialOrd for Column {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The cells of one message: the two times, then its fields (or, for a type this tool does
/// not know, its sequence number and size); Err for a payload that does not decode.
fn cells(m: &rosbag2_mcap::BagMessage) -> Result<Vec<(String, String)>, ()> {
    let mut cells = vec![
        ("log_time_ns".to_string(), m.log_time_ns.to_string()),
        ("publish_time_ns".to_string(), m.publish_time_ns.to_string()),
    ];
    match decode(&m.topic.type_name, &m.data) {
        Some(Ok(v)) => flatten("", &v, &mut cells),
        Some(Err(_)) => return Err(()),
        None => {
            cells.push(("sequence".into(), m.sequence.to_string()));
            cells.push(("bytes".into(), m.data.len().to_string()));
        }
    }
    Ok(cells)
}

struct Sink {
    path: PathBuf,
    out: BufWriter<File>,
    columns: Option<Vec<String>>,
    index: HashMap<String, usize>,
    rows: u64,
}

/// One exported topic.
#[derive(Debug, Clone)]
pub struct Exported {
    pub topic: String,
    pub path: PathBuf,
    pub rows: u64,
    pub decode_errors: u64,
}

/// Exports the topics of the bag (all, or those named in `topics`) into `dir`.
pub fn export(
    path: &Path,
    dir: &Path,
    topics: &[String],
) -> Result<(Vec<Exported>, Pass), Failure> {
    let mut sinks: HashMap<String, Sink> = HashMap::new();
    let mut errors: HashMap<String, u64> = HashMap::new();
    let mut order: Vec<String> = Vec::new();
    let out_err = |p: &Path, e: std::io::Error| Failure::Output(format!("{}: {e}", p.display()));
    let selected = |name: &str| topics.is_empty() || topics.iter().any(|t| t == name);
    // First pass: every column of every selected topic.
    let mut columns: HashMap<String, BTreeSet<Column>> = HashMap::new();
    for_each(path, "reading the fields", |m| {
        if selected(&m.topic.name) {
            if let Ok(cells) = cells(m) {
                let set = columns.entry(m.topic.name.clone()).or_default();
                for (k, _) in cells {
                    set.insert(Column(k));
                }
            }
        }
        Ok(())
    })?;
    let pass = for_each(path, "exporting", |m| {
        let name = &m.topic.name;
        if !selected(name) {
            return Ok(());
        }
        if !sinks.contains_key(name) {
            if sinks.is_empty() {
                // Created only once there is something to write (not for a bad bag).
                std::fs::create_dir_all(dir).map_err(|e| {
                    Failure::Output(format!("{}: cannot create: {e}", dir.display()))
                })?;
            }
            let p = dir.join(file_name(name));
            let f = File::create(&p).map_err(|e| out_err(&p, e))?;
            sinks.insert(
                name.clone(),
                Sink {
                    path: p,
                    out: BufWriter::with_capacity(1 << 16, f),
                    columns: None,
                    index: HashMap::new(),
                    rows: 0,
                },
            );
            order.push(name.clone());
        }
        let sink = sinks.get_mut(name).expect("inserted");
        let Ok(cells) = cells(m) else {
            *errors.entry(name.clone()).or_default() += 1;
            return Ok(());
        };
        if sink.columns.is_none() {
            let cols: Vec<String> = match columns.get(name) {
                Some(set) => set.iter().map(|c| c.0.clone()).collect(),
                // Not seen by the first pass (cannot happen on an unchanged bag).
                None => cells.iter().map(|c| c.0.clone()).collect(),
            };
            sink.index = cols
                .iter()
                .enumerate()
                .map(|(i, c)| (c.clone(), i))
                .collect();
            let header: Vec<String> = cols.iter().map(|c| csv_cell(c)).collect();
            writeln!(sink.out, "{}", header.join(",")).map_err(|e| out_err(&sink.path, e))?;
            sink.columns = Some(cols);
        }
        let n = sink.columns.as_ref().map_or(0, |c| c.len());
        let mut row = vec![String::new(); n];
        for (k, v) in cells {
            if let Some(&i) = sink.index.get(&k) {
                row[i] = csv_cell(&v);
            }
        }
        writeln!(sink.out, "{}", row.join(",")).map_err(|e| out_err(&sink.path, e))?;
        sink.rows += 1;
        Ok(())
    })?;
    let mut done = Vec::new();
    for name in order {
        let mut s = sinks.remove(&name).expect("present");
        s.out.flush().map_err(|e| out_err(&s.path, e))?;
        done.push(Exported {
            decode_errors: errors.get(&name).copied().unwrap_or(0),
            topic: name,
            path: s.path,
            rows: s.rows,
        });
    }
    Ok((done, pass))
}
