//! The streaming reader, summaries and `bag_info`.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{op, Record, Statistics};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::yaml::read_metadata_yaml;
use crate::{BagError, BagInfo, BagMessage, Damage, FileInfo, TopicInfo};

/// Largest chunk (compressed or not) the reader accepts.
const MAX_CHUNK: u64 = 1 << 30;
/// Largest other record the reader accepts.
const MAX_RECORD: u64 = 256 << 20;

/// CRC-32 (IEEE), for the summary section.
pub(crate) fn crc32(parts: &[&[u8]]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
            *e = c;
        }
        t
    });
    let mut crc = !0u32;
    for p in parts {
        for &b in *p {
            crc = table[((crc ^ b as u32) & 0xff) as usize] ^ (crc >> 8);
        }
    }
    !crc
}

fn op_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

/// Topics seen so far, shared across files so one topic keeps one `Arc`.
#[derive(Default)]
pub(crate) struct Registry {
    pub known: Vec<Arc<TopicInfo>>,
}

impl Registry {
    fn intern(&mut self, t: TopicInfo) -> Arc<TopicInfo> {
        if let Some(a) = self.known.iter().find(|a| ***a == t) {
            return a.clone();
        }
        let a = Arc::new(t);
        self.known.push(a.clone());
        a
    }
}

/// Schema id → (type name, ros2msg definition).
type Schemas = HashMap<u16, (String, String)>;

/// A channel record as the bag's topic: type and definition from its schema (empty if the
/// schema is unknown), QoS and type hash from the channel's `offered_qos_profiles` and
/// `topic_type_hash` metadata.
fn topic_info(channel: mcap::records::Channel, schemas: &Schemas) -> TopicInfo {
    let (type_name, definition) = schemas.get(&channel.schema_id).cloned().unwrap_or_default();
    let meta = |key: &str| channel.metadata.get(key).cloned().unwrap_or_default();
    TopicInfo {
        type_name,
        definition,
        offered_qos_profiles: meta("offered_qos_profiles"),
        type_description_hash: meta("topic_type_hash"),
        name: channel.topic,
    }
}

/// Schemas and channels of one file.
#[derive(Default)]
struct Channels {
    schemas: Schemas,
    by_id: Vec<Option<Arc<TopicInfo>>>,
}

impl Channels {
    /// Registers a schema or channel record; Err is a reason for damage.
    fn add(&mut self, opcode: u8, data: &[u8], registry: &mut Registry) -> Result<(), String> {
        match mcap::parse_record(opcode, data) {
            Ok(Record::Schema { header, data }) => {
                let definition = String::from_utf8_lossy(&data).into_owned();
                self.schemas.insert(header.id, (header.name, definition));
                Ok(())
            }
            Ok(Record::Channel(c)) => {
                let id = c.id as usize;
                let info = topic_info(c, &self.schemas);
                if self.by_id.len() <= id {
                    self.by_id.resize(id + 1, None);
                }
                self.by_id[id] = Some(registry.intern(info));
                Ok(())
            }
            Ok(_) => Ok(()),
            Err(e) => Err(format!("bad {} record: {e}", op_name(opcode))),
        }
    }
}

/// A message as read, with the channel id it had in its file.
pub(crate) struct RawMessage {
    pub channel_id: u16,
    pub msg: BagMessage,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    Start,
    Top,
    InChunk { offset: u64 },
    Done,
}

/// Linear scan of one `.mcap` file.
pub(crate) struct FileScan {
    pub path: PathBuf,
    reader: BufReader<File>,
    pub len: u64,
    /// Offset of the next top-level record.
    pub pos: u64,
    state: State,
    inner: LinearReader,
    scratch: Vec<u8>,
    channels: Channels,
    pub compressions: BTreeSet<String>,
    pub damage: Option<Damage>,
    after_data_end: bool,
    /// Messages yielded so far from this file.
    pub messages: u64,
}

impl FileScan {
    pub fn open(path: &Path) -> Result<FileScan, BagError> {
        let file = File::open(path).map_err(|e| BagError::io(path, "cannot open bag file", &e))?;
        let len = file
            .metadata()
            .map_err(|e| BagError::io(path, "cannot open bag file", &e))?
            .len();
        Ok(FileScan {
            path: path.to_path_buf(),
            reader: BufReader::with_capacity(1 << 20, file),
            len,
            pos: 0,
            state: State::Start,
            inner: LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_skip_start_magic(true)
                    .with_skip_end_magic(true)
                    .with_validate_chunk_crcs(true)
                    .with_prevalidate_chunk_crcs(true)
                    .with_record_length_limit(MAX_CHUNK as usize),
            ),
            scratch: Vec::new(),
            channels: Channels::default(),
            compressions: BTreeSet::new(),
            damage: None,
            after_data_end: false,
            messages: 0,
        })
    }

    fn stop(&mut self, offset: u64, reason: String) {
        self.damage = Some(Damage {
            file: self.path.clone(),
            offset,
            reason,
        });
        self.state = State::Done;
    }

    /// The next message, or None at the end of the file or at damage (then `damage` is set).
    pub fn next_message(&mut self, registry: &mut Registry) -> Option<RawMessage> {
        loop {
            match self.state {
                State::Done => return None,
                State::Start => {
                    let mut magic = [0u8; 8];
                    if self.len < 8 {
                        let len = self.len;
                        self.stop(0, format!("file is {len} bytes, too short for MCAP"));
                        return None;
                    }
                    if let Err(e) = self.reader.read_exact(&mut magic) {
                        self.stop(0, format!("read error: {e}"));
                        return None;
                    }
                    if magic != mcap::MAGIC {
                        self.stop(0, "not an MCAP file (bad magic)".into());
                        return None;
                    }
                    self.pos = 8;
                    self.state = State::Top;
                }
                State::InChunk { offset } => match self.inner.next_event() {
                    None | Some(Ok(LinearReadEvent::ReadRequest(_))) => {
                        self.state = State::Top;
                    }
                    Some(Ok(LinearReadEvent::Record { opcode, data })) => match opcode {
                        op::MESSAGE => match parse_message(data) {
                            Some((channel_id, sequence, log_time_ns, publish_time_ns, payload)) => {
                                match self.channels.by_id.get(channel_id as usize) {
                                    Some(Some(topic)) => {
                                        self.messages += 1;
                                        return Some(RawMessage {
                                            channel_id,
                                            msg: BagMessage {
                                                topic: topic.clone(),
                                                sequence,
                                                log_time_ns,
                                                publish_time_ns,
                                                data: payload.to_vec(),
                                            },
                                        });
                                    }
                                    _ => {
                                        let reason = format!(
                                            "chunk: message on channel {channel_id}, \
                                             which no channel record defines"
                                        );
                                        self.damage = Some(Damage {
                                            file: self.path.clone(),
                                            offset,
                                            reason,
                                        });
                                        self.state = State::Done;
                                        return None;
                                    }
                                }
                            }
                            None => {
                                self.damage = Some(Damage {
                                    file: self.path.clone(),
                                    offset,
                                    reason: "chunk: message record too short".into(),
                                });
                                self.state = State::Done;
                                return None;
                            }
                        },
                        op::SCHEMA | op::CHANNEL => {
                            if let Err(reason) = self.channels.add(opcode, data, registry) {
                                self.damage = Some(Damage {
                                    file: self.path.clone(),
                                    offset,
                                    reason: format!("chunk: {reason}"),
                                });
                                self.state = State::Done;
                                return None;
                            }
                        }
                        _ => {}
                    },
                    Some(Err(e)) => {
                        self.stop(offset, format!("chunk unreadable: {e}"));
                        return None;
                    }
                },
                State::Top => {
                    let offset = self.pos;
                    let remaining = self.len - offset;
                    if remaining == 0 {
                        self.stop(
                            offset,
                            "file ends without a summary and footer \
                             (the writer did not finish, or the file is truncated)"
                                .into(),
                        );
                        return None;
                    }
                    if remaining < 9 {
                        self.stop(
                            offset,
                            format!("truncated record header ({remaining} bytes)"),
                        );
                        return None;
                    }
                    let mut hdr = [0u8; 9];
                    if let Err(e) = self.reader.read_exact(&mut hdr) {
                        self.stop(offset, format!("read error: {e}"));
                        return None;
                    }
                    let opcode = hdr[0];
                    let rlen = u64::from_le_bytes(hdr[1..9].try_into().expect("8 bytes"));
                    let avail = remaining - 9;
                    if rlen > avail {
                        self.stop(
                            offset,
                            format!(
                                "{} record declares {rlen} bytes but the file has only {avail} \
                                 more (truncated)",
                                op_name(opcode)
                            ),
                        );
                        return None;
                    }
                    let limit = if opcode == op::CHUNK {
                        MAX_CHUNK
                    } else {
                        MAX_RECORD
                    };
                    if rlen > limit {
                        self.stop(
                            offset,
                            format!("{} record of {rlen} bytes is too large", op_name(opcode)),
                        );
                        return None;
                    }
                    let total = 9 + rlen as usize;
                    let next = offset + 9 + rlen;
                    if opcode == op::CHUNK {
                        if self.after_data_end {
                            self.stop(offset, "chunk after the data end record".into());
                            return None;
                        }
                        let buf = self.inner.insert(total);
                        buf[..9].copy_from_slice(&hdr);
                        let r = self.reader.read_exact(&mut buf[9..]);
                        if let Some(c) = chunk_compression(&buf[9..]) {
                            if !self.compressions.contains(c) {
                                self.compressions.insert(c.to_string());
                            }
                        }
                        let layout_ok = chunk_layout_ok(&buf[9..]);
                        self.inner.notify_read(total);
                        if let Err(e) = r {
                            self.stop(offset, format!("read error: {e}"));
                            return None;
                        }
                        if !layout_ok {
                            self.stop(offset, "chunk record: length fields disagree".into());
                            return None;
                        }
                        self.pos = next;
                        self.state = State::InChunk { offset };
                        continue;
                    }
                    if opcode == op::DATA_END && self.after_data_end {
                        self.stop(offset, "second data end record".into());
                        return None;
                    }
                    if rlen > 4096 && matches!(opcode, op::ATTACHMENT) {
                        // Attachments are not needed; skip without loading them.
                        if let Err(e) = self.reader.seek_relative(rlen as i64) {
                            self.stop(offset, format!("read error: {e}"));
                            return None;
                        }
                        self.pos = next;
                        continue;
                    }
                    self.scratch.resize(rlen as usize, 0);
                    if let Err(e) = self.reader.read_exact(&mut self.scratch) {
                        self.stop(offset, format!("read error: {e}"));
                        return None;
                    }
                    self.pos = next;
                    if let Err(reason) =
                        check_record(opcode, &self.scratch, offset, self.after_data_end)
                    {
                        self.stop(offset, reason);
                        return None;
                    }
                    if opcode == op::DATA_END {
                        self.after_data_end = true;
                        continue;
                    }
                    if self.after_data_end && matches!(opcode, op::SCHEMA | op::CHANNEL) {
                        // The summary repeats them; the data section's copies are the ones used.
                        continue;
                    }
                    match opcode {
                        op::FOOTER => {
                            let mut magic = [0u8; 8];
                            if self.len - next < 8 || self.reader.read_exact(&mut magic).is_err() {
                                self.stop(
                                    next,
                                    "file ends after the footer without the end magic".into(),
                                );
                                return None;
                            }
                            if magic != mcap::MAGIC {
                                self.stop(next, "bad end magic after the footer".into());
                                return None;
                            }
                            self.state = State::Done;
                            return None;
                        }
                        op::SCHEMA | op::CHANNEL => {
                            if let Err(reason) = self.channels.add(opcode, &self.scratch, registry)
                            {
                                self.stop(offset, reason);
                                return None;
                            }
                        }
                        op::MESSAGE => {
                            let Some((channel_id, sequence, log_time_ns, publish_time_ns, _)) =
                                parse_message(&self.scratch)
                            else {
                                self.stop(offset, "message record too short".into());
                                return None;
                            };
                            let Some(Some(topic)) = self.channels.by_id.get(channel_id as usize)
                            else {
                                self.stop(
                                    offset,
                                    format!(
                                        "message on channel {channel_id}, which no channel \
                                         record defines"
                                    ),
                                );
                                return None;
                            };
                            self.messages += 1;
                            return Some(RawMessage {
                                channel_id,
                                msg: BagMessage {
                                    topic: topic.clone(),
                                    sequence,
                                    log_time_ns,
                                    publish_time_ns,
                                    data: self.scratch[22..].to_vec(),
                                },
                            });
                        }
                        _ => {}
                    }
                }
            }
        }
    }
}

/// (channel, sequence, log time, publish time, payload) of a message record body.
#[inline]
fn parse_message(d: &[u8]) -> Option<(u16, u32, u64, u64, &[u8])> {
    if d.len() < 22 {
        return None;
    }
    let channel = u16::from_le_bytes([d[0], d[1]]);
    let sequence = u32::from_le_bytes(d[2..6].try_into().ok()?);
    let log = u64::from_le_bytes(d[6..14].try_into().ok()?);
    let publish = u64::from_le_bytes(d[14..22].try_into().ok()?);
    Some((channel, sequence, log, publish, &d[22..]))
}

/// Whether a chunk body's compressed size and compression string fill it exactly.
fn chunk_layout_ok(body: &[u8]) -> bool {
    let Some(n) = body.get(28..32) else {
        return false;
    };
    let n = u32::from_le_bytes(n.try_into().expect("4 bytes")) as usize;
    let Some(size) = body.get(32 + n..40 + n) else {
        return false;
    };
    let size = u64::from_le_bytes(size.try_into().expect("8 bytes"));
    (40 + n) as u64 + size == body.len() as u64
}

/// Structural checks on a top-level record, so a corrupt byte cannot make the reader skip
/// data silently. Err is the reason for damage.
fn check_record(opcode: u8, body: &[u8], offset: u64, after_data_end: bool) -> Result<(), String> {
    let name = op_name(opcode);
    match opcode {
        op::HEADER if offset != 8 => Err("header record after the start of the file".into()),
        _ if offset == 8 && opcode != op::HEADER => {
            Err(format!("first record is a {name} record, not a header"))
        }
        op::MESSAGE_INDEX => {
            let ok = body.len() >= 6
                && u32::from_le_bytes(body[2..6].try_into().expect("4 bytes")) as usize
                    == body.len() - 6
                && (body.len() - 6) & 15 == 0;
            if after_data_end {
                Err("message index after the data end record".into())
            } else if ok {
                Ok(())
            } else {
                Err("malformed message index record".into())
            }
        }
        op::DATA_END if body.len() != 4 => Err("data end record of the wrong length".into()),
        op::FOOTER if body.len() != 20 => Err("footer record of the wrong length".into()),
        op::MESSAGE if after_data_end => Err("message after the data end record".into()),
        op::MESSAGE => Ok(()),
        op::HEADER | op::SCHEMA | op::CHANNEL | op::METADATA | op::ATTACHMENT | op::DATA_END => {
            mcap::parse_record(opcode, body)
                .map(|_| ())
                .map_err(|e| format!("bad {name} record: {e}"))
        }
        op::CHUNK_INDEX
        | op::STATISTICS
        | op::ATTACHMENT_INDEX
        | op::METADATA_INDEX
        | op::SUMMARY_OFFSET => {
            if after_data_end {
                mcap::parse_record(opcode, body)
                    .map(|_| ())
                    .map_err(|e| format!("bad {name} record: {e}"))
            } else {
                Err(format!("{name} record in the data section"))
            }
        }
        op::FOOTER => Ok(()),
        _ if !after_data_end && chunk_layout_ok(body) => Err(format!(
            "record with unknown opcode {opcode:#04x} is laid out like a chunk (corrupt opcode)"
        )),
        _ => Ok(()),
    }
}

/// The compression string of a chunk record body.
fn chunk_compression(body: &[u8]) -> Option<&str> {
    let n = u32::from_le_bytes(body.get(28..32)?.try_into().ok()?) as usize;
    std::str::from_utf8(body.get(32..32 + n)?).ok()
}

/// The summary section of one file.
pub(crate) struct FileSummary {
    /// Channels by id, with their topic info.
    pub channels: Vec<(u16, TopicInfo)>,
    pub stats: Statistics,
    pub compressions: BTreeSet<String>,
}

/// Reads the summary of a finished file. Ok(None): no footer or no statistics
/// (the file was not finished); Err: a footer whose summary is corrupt.
pub(crate) fn read_summary(path: &Path) -> Result<Option<FileSummary>, String> {
    let mut f = File::open(path).map_err(|e| e.to_string())?;
    let len = f.metadata().map_err(|e| e.to_string())?.len();
    const TAIL: u64 = 9 + 20 + 8;
    if len < 8 + TAIL {
        return Ok(None);
    }
    let mut tail = [0u8; TAIL as usize];
    f.seek(SeekFrom::Start(len - TAIL))
        .map_err(|e| e.to_string())?;
    f.read_exact(&mut tail).map_err(|e| e.to_string())?;
    if tail[29..] != *mcap::MAGIC || tail[0] != op::FOOTER || tail[1..9] != 20u64.to_le_bytes() {
        return Ok(None);
    }
    let u64_at = |i: usize| u64::from_le_bytes(tail[i..i + 8].try_into().expect("8 bytes"));
    let summary_start = u64_at(9);
    let summary_crc = u32::from_le_bytes(tail[25..29].try_into().expect("4 bytes"));
    let footer_at = len - TAIL;
    if summary_start == 0 {
        return Ok(None);
    }
    if summary_start < 8 || summary_start > footer_at || footer_at - summary_start > MAX_RECORD {
        return Err("footer points outside the file".into());
    }
    let mut section = vec![0u8; (footer_at - summary_start) as usize];
    f.seek(SeekFrom::Start(summary_start))
        .map_err(|e| e.to_string())?;
    f.read_exact(&mut section).map_err(|e| e.to_string())?;
    if summary_crc != 0 && crc32(&[&section, &tail[..25]]) != summary_crc {
        return Err("summary section CRC mismatch".into());
    }
    let mut schemas = Schemas::new();
    let mut channels = Vec::new();
    let mut stats = None;
    let mut compressions = BTreeSet::new();
    let mut i = 0usize;
    while i < section.len() {
        if section.len() - i < 9 {
            return Err("truncated record in summary".into());
        }
        let opcode = section[i];
        let rlen = u64::from_le_bytes(section[i + 1..i + 9].try_into().expect("8 bytes"));
        if rlen > (section.len() - i - 9) as u64 {
            return Err("record overruns the summary section".into());
        }
        let body = &section[i + 9..i + 9 + rlen as usize];
        i += 9 + rlen as usize;
        let rec = match mcap::parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) => return Err(format!("bad {} record in summary: {e}", op_name(opcode))),
        };
        match rec {
            Record::Schema { header, data } => {
                let def = String::from_utf8_lossy(&data).into_owned();
                schemas.insert(header.id, (header.name, def));
            }
            Record::Channel(c) => {
                let id = c.id;
                channels.push((id, topic_info(c, &schemas)));
            }
            Record::Statistics(s) => stats = Some(s),
            Record::ChunkIndex(ci) => {
                compressions.insert(ci.compression);
            }
            _ => {}
        }
    }
    Ok(stats.map(|stats| FileSummary {
        channels,
        stats,
        compressions,
    }))
}

/// Sort key for `<name>_<n>.mcap`: numeric suffixes in numeric order.
fn file_key(p: &Path) -> (String, u64, String) {
    let stem = p
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("")
        .to_string();
    let digits: String = stem
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    let prefix = stem[..stem.len() - digits.len()].to_string();
    (prefix, digits.parse().unwrap_or(0), stem)
}

/// The `.mcap` files of a bag: metadata.yaml order first, then the others in numeric order.
pub(crate) fn bag_files(path: &Path) -> Result<Vec<PathBuf>, BagError> {
    let meta = std::fs::metadata(path).map_err(|e| BagError::io(path, "cannot open bag", &e))?;
    if meta.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let mut files = Vec::new();
    if let Ok(m) = read_metadata_yaml(path) {
        for rel in &m.relative_file_paths {
            let p = path.join(rel);
            if p.is_file() && !files.contains(&p) {
                files.push(p);
            }
        }
    }
    let mut others = Vec::new();
    let entries = std::fs::read_dir(path).map_err(|e| BagError::io(path, "cannot list bag", &e))?;
    for e in entries {
        let e = e.map_err(|e| BagError::io(path, "cannot list bag", &e))?;
        let p = e.path();
        if p.extension().is_some_and(|x| x == "mcap") && p.is_file() && !files.contains(&p) {
            others.push(p);
        }
    }
    others.sort_by_key(|p| file_key(p));
    files.extend(others);
    if files.is_empty() {
        return Err(BagError::new(path, "no .mcap files in this directory"));
    }
    Ok(files)
}

/// Streaming reader over a bag directory (files in metadata.yaml order, else sorted *.mcap)
/// or a single .mcap file. Memory does not grow with the bag's length.
pub struct BagReader {
    files: Vec<PathBuf>,
    sizes: Vec<u64>,
    index: usize,
    scan: Option<FileScan>,
    registry: Registry,
    damage: Option<Damage>,
    done_bytes: u64,
    total: u64,
}

impl BagReader {
    pub fn open(path: &Path) -> Result<BagReader, BagError> {
        let files = bag_files(path)?;
        let mut sizes = Vec::with_capacity(files.len());
        let mut registry = Registry::default();
        for f in &files {
            let len = std::fs::metadata(f)
                .map_err(|e| BagError::io(f, "cannot open bag file", &e))?
                .len();
            sizes.push(len);
            if let Ok(Some(s)) = read_summary(f) {
                for (_, t) in s.channels {
                    registry.intern(t);
                }
            }
        }
        let scan = Some(FileScan::open(&files[0])?);
        Ok(BagReader {
            total: sizes.iter().sum(),
            files,
            sizes,
            index: 0,
            scan,
            registry,
            damage: None,
            done_bytes: 0,
        })
    }

    /// Topics known so far (from summaries where present, then as met while reading).
    pub fn topics(&self) -> Vec<TopicInfo> {
        self.registry.known.iter().map(|t| (**t).clone()).collect()
    }

    /// Where reading stopped early, if it did (truncated/corrupt file, offset, reason).
    pub fn damage(&self) -> Option<&Damage> {
        self.damage.as_ref()
    }

    /// Total size of the bag's files (for progress bars).
    pub fn total_bytes(&self) -> u64 {
        self.total
    }

    /// Bytes consumed so far.
    pub fn bytes_read(&self) -> u64 {
        self.done_bytes + self.scan.as_ref().map_or(0, |s| s.pos)
    }

    /// The bag's files in reading order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

impl Iterator for BagReader {
    type Item = BagMessage;

    fn next(&mut self) -> Option<BagMessage> {
        loop {
            if self.damage.is_some() {
                return None;
            }
            if self.scan.is_none() {
                if self.index >= self.files.len() {
                    return None;
                }
                match FileScan::open(&self.files[self.index]) {
                    Ok(s) => self.scan = Some(s),
                    Err(e) => {
                        self.damage = Some(Damage {
                            file: self.files[self.index].clone(),
                            offset: 0,
                            reason: e.message().to_string(),
                        });
                        return None;
                    }
                }
            }
            let scan = self.scan.as_mut().expect("set above");
            if let Some(m) = scan.next_message(&mut self.registry) {
                return Some(m.msg);
            }
            if let Some(d) = scan.damage.take() {
                self.damage = Some(d);
                return None;
            }
            self.done_bytes += self.sizes[self.index];
            self.index += 1;
            self.scan = None;
        }
    }
}

/// Accumulates per-topic counts by topic name, in order of first appearance.
#[derive(Default)]
pub(crate) struct TopicCounts {
    pub list: Vec<(TopicInfo, u64)>,
    index: HashMap<String, usize>,
}

impl TopicCounts {
    pub fn add(&mut self, t: &TopicInfo, n: u64) {
        match self.index.get(&t.name) {
            Some(&i) => self.list[i].1 += n,
            None => {
                self.index.insert(t.name.clone(), self.list.len());
                self.list.push((t.clone(), n));
            }
        }
    }
}

/// Facts about one file: from its summary, else by scanning (then maybe with damage).
pub(crate) struct FileFacts {
    pub info: FileInfo,
    pub topics: Vec<(TopicInfo, u64)>,
    pub compressions: BTreeSet<String>,
    pub damage: Option<Damage>,
}

pub(crate) fn file_facts(path: &Path) -> Result<FileFacts, BagError> {
    let bytes = std::fs::metadata(path)
        .map_err(|e| BagError::io(path, "cannot open bag file", &e))?
        .len();
    if let Ok(Some(s)) = read_summary(path) {
        let st = &s.stats;
        let topics = s
            .channels
            .iter()
            .map(|(id, t)| {
                (
                    t.clone(),
                    st.channel_message_counts.get(id).copied().unwrap_or(0),
                )
            })
            .collect();
        let (start_ns, end_ns) = if st.message_count > 0 {
            (st.message_start_time, st.message_end_time)
        } else {
            (0, 0)
        };
        return Ok(FileFacts {
            info: FileInfo {
                path: path.to_path_buf(),
                bytes,
                message_count: st.message_count,
                start_ns,
                end_ns,
            },
            topics,
            compressions: s.compressions,
            damage: None,
        });
    }
    let mut scan = FileScan::open(path)?;
    let mut registry = Registry::default();
    let mut counts: BTreeMap<u16, (Arc<TopicInfo>, u64)> = BTreeMap::new();
    let (mut start, mut end, mut n) = (u64::MAX, 0u64, 0u64);
    while let Some(RawMessage { channel_id, msg }) = scan.next_message(&mut registry) {
        start = start.min(msg.log_time_ns);
        end = end.max(msg.log_time_ns);
        n += 1;
        counts.entry(channel_id).or_insert_with(|| (msg.topic, 0)).1 += 1;
    }
    // Channels defined but without messages still belong to the topic list.
    let mut topics = TopicCounts::default();
    for t in &registry.known {
        let c = counts
            .values()
            .filter(|(a, _)| Arc::ptr_eq(a, t))
            .map(|(_, c)| *c)
            .sum();
        topics.add(t, c);
    }
    if n == 0 {
        start = 0;
    }
    Ok(FileFacts {
        info: FileInfo {
            path: path.to_path_buf(),
            bytes,
            message_count: n,
            start_ns: start,
            end_ns: end,
        },
        topics: topics.list,
        compressions: scan.compressions.clone(),
        damage: scan.damage.take(),
    })
}

/// `ros2 bag info`-like facts, from summaries where present, else by scanning.
pub fn bag_info(path: &Path) -> Result<BagInfo, BagError> {
    let files = bag_files(path)?;
    let mut infos = Vec::new();
    let mut topics = TopicCounts::default();
    let mut compressions = BTreeSet::new();
    let mut damage = None;
    for f in &files {
        let facts = file_facts(f)?;
        for (t, n) in &facts.topics {
            topics.add(t, *n);
        }
        compressions.extend(facts.compressions);
        if damage.is_none() {
            damage = facts.damage;
        }
        infos.push(facts.info);
    }
    let with_msgs: Vec<&FileInfo> = infos.iter().filter(|f| f.message_count > 0).collect();
    let start_ns = with_msgs.iter().map(|f| f.start_ns).min().unwrap_or(0);
    let end_ns = with_msgs.iter().map(|f| f.end_ns).max().unwrap_or(0);
    let names: Vec<String> = compressions
        .into_iter()
        .map(|c| if c.is_empty() { "none".to_string() } else { c })
        .collect();
    Ok(BagInfo {
        start_ns,
        end_ns,
        message_count: infos.iter().map(|f| f.message_count).sum(),
        bytes: infos.iter().map(|f| f.bytes).sum(),
        compression: if names.is_empty() {
            "none".into()
        } else {
            names.join(",")
        },
        topics: topics.list,
        damage,
        files: infos,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_ieee_check_value() {
        assert_eq!(crc32(&[b"1234", b"56789"]), 0xCBF4_3926);
    }

    #[test]
    fn reader_and_writer_can_move_to_another_thread() {
        fn send<T: Send>() {}
        send::<BagReader>();
        send::<crate::BagWriter>();
    }

    #[test]
    fn files_sort_by_their_number() {
        let mut v = vec![
            PathBuf::from("b_10.mcap"),
            PathBuf::from("b_9.mcap"),
            PathBuf::from("b_0.mcap"),
        ];
        v.sort_by_key(|p| file_key(p));
        assert_eq!(
            v,
            [
                PathBuf::from("b_0.mcap"),
                PathBuf::from("b_9.mcap"),
                PathBuf::from("b_10.mcap")
            ]
        );
    }
}
