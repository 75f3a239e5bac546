//! Recovery of bags whose writer died.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::read::{bag_files, read_summary, FileScan, Registry, TopicCounts};
use crate::write::FileWriter;
use crate::yaml::{metadata_body, write_metadata_yaml, FileMeta};
use crate::{BagError, Damage, TopicId, WriterOptions};

/// What [`recover`] did to one file.
#[derive(Clone, Debug)]
pub struct RecoveredFile {
    pub path: PathBuf,
    /// The file had no valid summary and was rewritten from its complete chunks.
    pub rewritten: bool,
    /// Messages in the file after recovery.
    pub messages_kept: u64,
    pub bytes_before: u64,
    pub bytes_after: u64,
    /// Where the readable data ended and why (None for a complete file).
    pub damage: Option<Damage>,
    /// Set if the file is not MCAP at all; it was left untouched and is not listed.
    pub skipped: Option<String>,
}

/// What [`recover`] did to a bag directory.
#[derive(Clone, Debug)]
pub struct RecoverReport {
    pub dir: PathBuf,
    pub files: Vec<RecoveredFile>,
    /// Messages in the bag after recovery.
    pub message_count: u64,
    /// The metadata.yaml written.
    pub metadata_yaml: PathBuf,
}

impl RecoverReport {
    /// Number of files rewritten.
    pub fn rewritten(&self) -> usize {
        self.files.iter().filter(|f| f.rewritten).count()
    }
}

/// Rewrites a bag whose writer died (kill -9): every complete chunk kept, summary and
/// metadata.yaml written. Returns what was kept and what was lost.
pub fn recover(dir: &Path) -> Result<RecoverReport, BagError> {
    if !dir.is_dir() {
        return Err(BagError::new(dir, "not a bag directory"));
    }
    let files = bag_files(dir)?;
    let mut metas: Vec<FileMeta> = Vec::new();
    let mut topics = TopicCounts::default();
    let mut report = Vec::new();
    for path in files {
        let rel = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("bag.mcap")
            .to_string();
        let bytes_before = std::fs::metadata(&path)
            .map_err(|e| BagError::io(&path, "cannot open bag file", &e))?
            .len();
        if let Ok(Some(s)) = read_summary(&path) {
            let st = &s.stats;
            for (id, t) in &s.channels {
                topics.add(t, st.channel_message_counts.get(id).copied().unwrap_or(0));
            }
            let (start_ns, end_ns) = if st.message_count > 0 {
                (st.message_start_time, st.message_end_time)
            } else {
                (0, 0)
            };
            metas.push(FileMeta {
                rel,
                start_ns,
                end_ns,
                count: st.message_count,
            });
            report.push(RecoveredFile {
                path,
                rewritten: false,
                messages_kept: st.message_count,
                bytes_before,
                bytes_after: bytes_before,
                damage: None,
                skipped: None,
            });
            continue;
        }
        let mut scan = FileScan::open(&path)?;
        let mut registry = Registry::default();
        let tmp = path.with_file_name(format!(".{rel}.recover.tmp"));
        let _ = std::fs::remove_file(&tmp);
        let options = WriterOptions::default();
        let mut out: Option<FileWriter> = None;
        let mut ids: HashMap<String, TopicId> = HashMap::new();
        let mut failure = None;
        while let Some(m) = scan.next_message(&mut registry).map(|r| r.msg) {
            if out.is_none() {
                match FileWriter::create(&tmp, &rel, &options) {
                    Ok(w) => out = Some(w),
                    Err(e) => {
                        failure = Some(e);
                        break;
                    }
                }
            }
            let w = out.as_mut().expect("created above");
            let id = match ids.get(&m.topic.name) {
                Some(&id) => id,
                None => {
                    let id = TopicId(ids.len() as u16);
                    if let Err(e) = w.add_topic(&m.topic) {
                        failure = Some(e);
                        break;
                    }
                    ids.insert(m.topic.name.clone(), id);
                    id
                }
            };
            let r = w.write(
                id,
                m.sequence,
                m.log_time_ns,
                m.publish_time_ns,
                &m.data,
                options.chunk_size,
            );
            if let Err(e) = r {
                failure = Some(e);
                break;
            }
        }
        if let Some(e) = failure {
            drop(out);
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        let damage = scan.damage.take();
        if scan.messages == 0 && scan.pos < 8 && bytes_before >= 8 {
            // Not MCAP (bad magic): leave it alone.
            report.push(RecoveredFile {
                path,
                rewritten: false,
                messages_kept: 0,
                bytes_before,
                bytes_after: bytes_before,
                skipped: Some(damage.as_ref().map_or(String::new(), |d| d.reason.clone())),
                damage,
            });
            continue;
        }
        let mut w = match out {
            Some(w) => w,
            None => FileWriter::create(&tmp, &rel, &options)?,
        };
        // Topics defined without messages are kept too.
        for t in &registry.known {
            if !ids.contains_key(&t.name) {
                ids.insert(t.name.clone(), TopicId(ids.len() as u16));
                w.add_topic(t)?;
            }
        }
        let mut ordered: Vec<(&String, &TopicId)> = ids.iter().collect();
        ordered.sort_by_key(|(_, id)| id.0);
        for (name, id) in ordered {
            if let Some(t) = registry.known.iter().find(|t| &t.name == name) {
                topics.add(t, w.counts[id.0 as usize]);
            }
        }
        let mut all = metas.clone();
        all.push(w.meta());
        let body = metadata_body(&all, &topics.list, 0);
        let kept = w.count;
        let meta = w.meta();
        let bytes_after = w.finish(body)?;
        std::fs::rename(&tmp, &path).map_err(|e| BagError::io(&path, "cannot replace file", &e))?;
        metas.push(meta);
        report.push(RecoveredFile {
            path,
            rewritten: true,
            messages_kept: kept,
            bytes_before,
            bytes_after,
            damage,
            skipped: None,
        });
    }
    write_metadata_yaml(dir, &metas, &topics.list)?;
    Ok(RecoverReport {
        dir: dir.to_path_buf(),
        message_count: metas.iter().map(|m| m.count).sum(),
        files: report,
        metadata_yaml: dir.join("metadata.yaml"),
    })
}
