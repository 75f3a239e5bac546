//! The streaming bag writer.

use std::collections::{BTreeMap, HashMap};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use mcap::records::{MessageHeader, Metadata};

use crate::read::read_summary;
use crate::recover::{recover, RecoverReport};
use crate::yaml::{metadata_body, span, write_metadata_yaml, FileMeta};
use crate::{bag_name, BagError, BagSummary, FileInfo, TopicId, TopicInfo, WriterOptions};

/// Bytes of a message record besides its payload (opcode, length, header).
pub(crate) const MESSAGE_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;

/// A buffered file that counts its position (so `stream_position` costs no syscall).
pub(crate) struct CountingFile {
    inner: BufWriter<File>,
    pos: u64,
    shared: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.shared.store(self.pos, Ordering::Relaxed);
        Ok(n)
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.inner.write_all(buf)?;
        self.pos += buf.len() as u64;
        self.shared.store(self.pos, Ordering::Relaxed);
        Ok(())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        if let SeekFrom::Current(0) = pos {
            return Ok(self.pos);
        }
        self.pos = self.inner.seek(pos)?;
        self.shared.store(self.pos, Ordering::Relaxed);
        Ok(self.pos)
    }
}

/// One `.mcap` file being written: schemas per type, channels per topic.
pub(crate) struct FileWriter {
    pub path: PathBuf,
    pub rel: String,
    mcap: Option<mcap::Writer<CountingFile>>,
    pos: Arc<AtomicU64>,
    /// Channel id per TopicId (index).
    channels: Vec<u16>,
    schemas: HashMap<String, u16>,
    chunk_bytes: u64,
    pub start_ns: u64,
    pub end_ns: u64,
    pub count: u64,
    /// Messages per TopicId.
    pub counts: Vec<u64>,
}

impl FileWriter {
    /// Creates `path` (which must not exist).
    pub fn create(path: &Path, rel: &str, options: &WriterOptions) -> Result<FileWriter, BagError> {
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| BagError::io(path, "cannot create bag file", &e))?;
        let pos = Arc::new(AtomicU64::new(0));
        let sink = CountingFile {
            inner: BufWriter::with_capacity(256 * 1024, file),
            pos: 0,
            shared: pos.clone(),
        };
        let level = options.zstd_level.clamp(1, 22) as u32;
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!(
                "rosbag2-mcap/",
                env!("CARGO_PKG_VERSION"),
                " (mcap-rust)"
            ))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(level)
            .compression_threads(0)
            // Chunks are closed here (see `write`), so that each closed chunk is flushed.
            .chunk_size(None)
            // Buffer the open chunk in memory: nothing of it reaches the file before it is whole.
            .disable_seeking(true)
            .create(sink)
            .map_err(|e| BagError::mcap(path, "cannot write bag file", &e))?;
        Ok(FileWriter {
            path: path.to_path_buf(),
            rel: rel.to_string(),
            mcap: Some(mcap),
            pos,
            channels: Vec::new(),
            schemas: HashMap::new(),
            chunk_bytes: 0,
            start_ns: 0,
            end_ns: 0,
            count: 0,
            counts: Vec::new(),
        })
    }

    fn w(&mut self) -> Result<&mut mcap::Writer<CountingFile>, BagError> {
        let path = &self.path;
        self.mcap
            .as_mut()
            .ok_or_else(|| BagError::new(path, "file already finished"))
    }

    /// Adds the next topic (its TopicId is the number of topics added before).
    pub fn add_topic(&mut self, topic: &TopicInfo) -> Result<(), BagError> {
        let schema = match self.schemas.get(&topic.type_name) {
            Some(&id) => id,
            None => {
                let id =
                    self.w()?
                        .add_schema(&topic.type_name, "ros2msg", topic.definition.as_bytes());
                let id = id.map_err(|e| BagError::mcap(&self.path, "cannot write schema", &e))?;
                self.schemas.insert(topic.type_name.clone(), id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert(
            "offered_qos_profiles".to_string(),
            topic.offered_qos_profiles.clone(),
        );
        meta.insert(
            "topic_type_hash".to_string(),
            topic.type_description_hash.clone(),
        );
        let id = self.w()?.add_channel(schema, &topic.name, "cdr", &meta);
        let id = id.map_err(|e| BagError::mcap(&self.path, "cannot write channel", &e))?;
        self.channels.push(id);
        self.counts.push(0);
        self.chunk_bytes += 64 + topic.definition.len() as u64;
        Ok(())
    }

    pub fn write(
        &mut self,
        topic: TopicId,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
        chunk_size: u64,
    ) -> Result<(), BagError> {
        let channel_id = self.channels[topic.0 as usize];
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let r = self.w()?.write_to_known_channel(&header, data);
        r.map_err(|e| BagError::mcap(&self.path, "cannot write message", &e))?;
        if self.count == 0 {
            self.start_ns = log_time_ns;
            self.end_ns = log_time_ns;
        } else {
            self.start_ns = self.start_ns.min(log_time_ns);
            self.end_ns = self.end_ns.max(log_time_ns);
        }
        self.count += 1;
        self.counts[topic.0 as usize] += 1;
        self.chunk_bytes += MESSAGE_OVERHEAD + data.len() as u64;
        if self.chunk_bytes >= chunk_size {
            self.flush()?;
        }
        Ok(())
    }

    /// Ends the open chunk and passes it to the kernel.
    pub fn flush(&mut self) -> Result<(), BagError> {
        let r = self.w()?.flush();
        r.map_err(|e| BagError::mcap(&self.path, "cannot write bag file", &e))?;
        self.chunk_bytes = 0;
        Ok(())
    }

    /// Bytes in the file so far (closed chunks and records; the open chunk is in memory).
    pub fn position(&self) -> u64 {
        self.pos.load(Ordering::Relaxed)
    }

    pub fn meta(&self) -> FileMeta {
        FileMeta {
            rel: self.rel.clone(),
            start_ns: self.start_ns,
            end_ns: self.end_ns,
            count: self.count,
        }
    }

    /// Writes the `rosbag2` metadata record, the summary and the footer, and syncs the file.
    pub fn finish(&mut self, serialized_metadata: String) -> Result<u64, BagError> {
        let mut meta = BTreeMap::new();
        meta.insert("serialized_metadata".to_string(), serialized_metadata);
        let record = Metadata {
            name: "rosbag2".to_string(),
            metadata: meta,
        };
        let r = self.w()?.write_metadata(&record);
        r.map_err(|e| BagError::mcap(&self.path, "cannot write metadata record", &e))?;
        let r = self.w()?.finish();
        r.map_err(|e| BagError::mcap(&self.path, "cannot finish bag file", &e))?;
        let sink = self.mcap.take().expect("checked by w()").into_inner();
        let file = sink
            .inner
            .into_inner()
            .map_err(|e| BagError::io(&self.path, "cannot finish bag file", e.error()))?;
        file.sync_all()
            .map_err(|e| BagError::io(&self.path, "cannot sync bag file", &e))?;
        Ok(sink.pos)
    }
}

/// A finished file of the bag being written.
struct DoneFile {
    meta: FileMeta,
    path: PathBuf,
    bytes: u64,
    counts: Vec<u64>,
}

/// Writes a rosbag2 bag directory (see the crate docs for the format).
pub struct BagWriter {
    dir: PathBuf,
    name: String,
    options: WriterOptions,
    topics: Vec<TopicInfo>,
    by_name: HashMap<String, TopicId>,
    file: Option<FileWriter>,
    done: Vec<DoneFile>,
    message_count: u64,
    failed: Option<String>,
    finished: bool,
}

impl BagWriter {
    /// Creates the bag directory `dir` (must not exist or be empty) and its first file
    /// `<dirname>_0.mcap`. Errors name the path and the OS reason.
    pub fn create(dir: &Path, options: WriterOptions) -> Result<BagWriter, BagError> {
        if dir.is_dir() {
            let mut entries = std::fs::read_dir(dir)
                .map_err(|e| BagError::io(dir, "cannot open bag directory", &e))?;
            if entries.next().is_some() {
                return Err(BagError::new(
                    dir,
                    "bag directory already exists and is not empty",
                ));
            }
        } else if dir.exists() {
            return Err(BagError::new(dir, "exists and is not a directory"));
        } else {
            std::fs::create_dir_all(dir)
                .map_err(|e| BagError::io(dir, "cannot create bag directory", &e))?;
        }
        if options.chunk_size == 0 {
            return Err(BagError::new(dir, "chunk_size must be > 0"));
        }
        let name = bag_name(dir);
        let mut writer = BagWriter {
            dir: dir.to_path_buf(),
            name,
            options,
            topics: Vec::new(),
            by_name: HashMap::new(),
            file: None,
            done: Vec::new(),
            message_count: 0,
            failed: None,
            finished: false,
        };
        writer.file = Some(writer.open_file(0)?);
        Ok(writer)
    }

    /// Continues the bag in `dir`: a missing or empty directory is created as by
    /// [`BagWriter::create`]; a bag that a writer left behind (also one killed with -9) is
    /// first recovered ([`crate::recover`]: every complete chunk kept, summaries written),
    /// then written on in a new file `<dirname>_<n>.mcap` after its files, as a new split:
    /// metadata.yaml lists the old files and the new ones, with the topics of all of them.
    /// Returns the writer and what recovery did (`None` for a new bag).
    pub fn append(
        dir: &Path,
        options: WriterOptions,
    ) -> Result<(BagWriter, Option<RecoverReport>), BagError> {
        let empty = match std::fs::read_dir(dir) {
            Ok(mut entries) => entries.next().is_none(),
            Err(_) => !dir.exists(),
        };
        if empty {
            return Ok((BagWriter::create(dir, options)?, None));
        }
        let report = recover(dir)?;
        let mut writer = BagWriter {
            dir: dir.to_path_buf(),
            name: bag_name(dir),
            options,
            topics: Vec::new(),
            by_name: HashMap::new(),
            file: None,
            done: Vec::new(),
            message_count: 0,
            failed: None,
            finished: false,
        };
        for file in report.files.iter().filter(|f| f.skipped.is_none()) {
            let summary = read_summary(&file.path)
                .map_err(|e| BagError::new(&file.path, format!("after recovery: {e}")))?
                .ok_or_else(|| BagError::new(&file.path, "after recovery: no summary"))?;
            let mut counts = Vec::new();
            for (channel, topic) in &summary.channels {
                let id = writer.register(topic)?;
                if counts.len() <= id.0 as usize {
                    counts.resize(id.0 as usize + 1, 0);
                }
                counts[id.0 as usize] += summary
                    .stats
                    .channel_message_counts
                    .get(channel)
                    .copied()
                    .unwrap_or(0);
            }
            let stats = &summary.stats;
            let (start_ns, end_ns) = if stats.message_count > 0 {
                (stats.message_start_time, stats.message_end_time)
            } else {
                (0, 0)
            };
            let rel = file
                .path
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or_default()
                .to_string();
            writer.message_count += stats.message_count;
            writer.done.push(DoneFile {
                meta: FileMeta {
                    rel,
                    start_ns,
                    end_ns,
                    count: stats.message_count,
                },
                path: file.path.clone(),
                bytes: file.bytes_after,
                counts,
            });
        }
        writer.file = Some(writer.open_file(writer.next_index())?);
        writer.write_yaml()?;
        Ok((writer, Some(report)))
    }

    /// A topic known from an earlier file of the bag (no file open yet).
    fn register(&mut self, topic: &TopicInfo) -> Result<TopicId, BagError> {
        if let Some(&id) = self.by_name.get(&topic.name) {
            return Ok(id);
        }
        let id = TopicId(
            u16::try_from(self.topics.len())
                .map_err(|_| BagError::new(&self.dir, "more than 65535 topics in one bag"))?,
        );
        self.topics.push(topic.clone());
        self.by_name.insert(topic.name.clone(), id);
        Ok(id)
    }

    /// The number of the next file: after the finished ones, skipping names that exist.
    fn next_index(&self) -> usize {
        let mut index = self.done.len();
        while self
            .dir
            .join(format!("{}_{index}.mcap", self.name))
            .exists()
        {
            index += 1;
        }
        index
    }

    fn open_file(&self, index: usize) -> Result<FileWriter, BagError> {
        let rel = format!("{}_{index}.mcap", self.name);
        let mut f = FileWriter::create(&self.dir.join(&rel), &rel, &self.options)?;
        for t in &self.topics {
            f.add_topic(t)?;
        }
        Ok(f)
    }

    fn check(&self) -> Result<(), BagError> {
        match &self.failed {
            Some(msg) => Err(BagError::new(
                &self.dir,
                format!("bag writer stopped after an earlier error: {msg}"),
            )),
            None => Ok(()),
        }
    }

    fn fail(&mut self, err: BagError) -> BagError {
        if self.failed.is_none() {
            self.failed = Some(err.to_string());
        }
        err
    }

    /// Registers a topic (schema per type, channel per topic); idempotent per name.
    pub fn add_topic(&mut self, topic: &TopicInfo) -> Result<TopicId, BagError> {
        self.check()?;
        if let Some(&id) = self.by_name.get(&topic.name) {
            let known = &self.topics[id.0 as usize];
            if known.type_name != topic.type_name {
                return Err(BagError::new(
                    &self.dir,
                    format!(
                        "topic {} is already recorded with type {}, not {}",
                        topic.name, known.type_name, topic.type_name
                    ),
                ));
            }
            return Ok(id);
        }
        if self.topics.len() >= u16::MAX as usize {
            return Err(BagError::new(&self.dir, "too many topics (65535)"));
        }
        // One schema per type: a later topic of a known type reuses the first definition.
        let mut topic = topic.clone();
        if let Some(t) = self.topics.iter().find(|t| t.type_name == topic.type_name) {
            topic.definition = t.definition.clone();
        }
        let id = TopicId(self.topics.len() as u16);
        if let Err(e) = self.file.as_mut().expect("open").add_topic(&topic) {
            return Err(self.fail(e));
        }
        self.by_name.insert(topic.name.clone(), id);
        self.topics.push(topic);
        Ok(id)
    }

    /// Writes one CDR payload (with its 4-byte encapsulation header, as on the wire).
    pub fn write(
        &mut self,
        topic: TopicId,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), BagError> {
        self.check()?;
        if topic.0 as usize >= self.topics.len() {
            return Err(BagError::new(
                &self.dir,
                format!("unknown topic id {} (add_topic first)", topic.0),
            ));
        }
        let f = self.file.as_mut().expect("open");
        let split = f.count > 0
            && (self
                .options
                .split_max_duration_ns
                .is_some_and(|d| log_time_ns.saturating_sub(f.start_ns) >= d)
                || self
                    .options
                    .split_max_bytes
                    .is_some_and(|b| f.position() >= b));
        if split {
            if let Err(e) = self.split() {
                return Err(self.fail(e));
            }
        }
        let chunk = self.options.chunk_size;
        let f = self.file.as_mut().expect("open");
        if let Err(e) = f.write(topic, sequence, log_time_ns, publish_time_ns, cdr, chunk) {
            return Err(self.fail(e));
        }
        self.message_count += 1;
        Ok(())
    }

    /// Ends the open chunk and flushes it to the file (crash safety: called ~1/s).
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.check()?;
        if let Err(e) = self.file.as_mut().expect("open").flush() {
            return Err(self.fail(e));
        }
        Ok(())
    }

    /// Per-topic counts over finished files plus `current`.
    fn topic_counts(&self, current: Option<&FileWriter>) -> Vec<(TopicInfo, u64)> {
        self.topics
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let done: u64 = self
                    .done
                    .iter()
                    .map(|d| d.counts.get(i).copied().unwrap_or(0))
                    .sum();
                let cur = current.map_or(0, |f| f.counts.get(i).copied().unwrap_or(0));
                (t.clone(), done + cur)
            })
            .collect()
    }

    fn close_file(&mut self, mut f: FileWriter) -> Result<(), BagError> {
        let mut metas: Vec<FileMeta> = self.done.iter().map(|d| d.meta.clone()).collect();
        metas.push(f.meta());
        let body = metadata_body(&metas, &self.topic_counts(Some(&f)), 0);
        let bytes = f.finish(body)?;
        self.done.push(DoneFile {
            meta: f.meta(),
            path: f.path.clone(),
            bytes,
            counts: f.counts.clone(),
        });
        Ok(())
    }

    fn write_yaml(&self) -> Result<(), BagError> {
        let metas: Vec<FileMeta> = self.done.iter().map(|d| d.meta.clone()).collect();
        write_metadata_yaml(&self.dir, &metas, &self.topic_counts(None))
    }

    fn split(&mut self) -> Result<(), BagError> {
        let f = self.file.take().expect("open");
        self.close_file(f)?;
        self.write_yaml()?;
        self.file = Some(self.open_file(self.next_index())?);
        Ok(())
    }

    fn finish_inner(&mut self) -> Result<BagSummary, BagError> {
        self.check()?;
        self.finished = true;
        if let Some(f) = self.file.take() {
            self.close_file(f)?;
        }
        self.write_yaml()?;
        let metas: Vec<FileMeta> = self.done.iter().map(|d| d.meta.clone()).collect();
        let (start_ns, end_ns) = span(&metas);
        Ok(BagSummary {
            dir: self.dir.clone(),
            files: self
                .done
                .iter()
                .map(|d| FileInfo {
                    path: d.path.clone(),
                    bytes: d.bytes,
                    message_count: d.meta.count,
                    start_ns: d.meta.start_ns,
                    end_ns: d.meta.end_ns,
                })
                .collect(),
            message_count: self.message_count,
            start_ns,
            end_ns,
            bytes: self.done.iter().map(|d| d.bytes).sum(),
            topics: self.topic_counts(None),
        })
    }

    /// Writes summary sections and metadata.yaml; the bag is complete after this.
    pub fn finish(mut self) -> Result<BagSummary, BagError> {
        self.finish_inner()
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.message_count
    }

    /// Bytes in the bag's files so far (the open chunk not counted until it is closed).
    pub fn bytes_written(&self) -> u64 {
        self.done.iter().map(|d| d.bytes).sum::<u64>()
            + self.file.as_ref().map_or(0, |f| f.position())
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Paths of the files written so far (the open one last).
    pub fn files(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = self.done.iter().map(|d| d.path.clone()).collect();
        if let Some(f) = &self.file {
            v.push(f.path.clone());
        }
        v
    }
}

impl Drop for BagWriter {
    /// A writer dropped without `finish` still completes the bag (best effort).
    fn drop(&mut self) {
        if !self.finished && self.failed.is_none() {
            let _ = self.finish_inner();
        }
    }
}
