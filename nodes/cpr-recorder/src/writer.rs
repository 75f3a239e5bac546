//! The bag writer thread: fed by a bounded queue, so DDS reception never waits on the disk.
//! Flushes the open chunk about every second (a kill -9 loses at most that), stops writing
//! at the first I/O error (full disk) and says so through [`WriterState`].

use rosbag2_mcap::{BagSummary, BagWriter, TopicId, TopicInfo};
use std::collections::HashMap;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A new topic under a recorder-local index; sent on its own unbounded channel before
/// the topic's first message, so registering never waits on a full message queue.
pub struct NewTopic(pub u16, pub TopicInfo);

/// What the receiving side sends to the writer thread.
pub enum Command {
    /// One message of topic `index`.
    Message {
        index: u16,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    },
    /// Finish the bag and end the thread.
    Finish,
}

/// Shared view of the writer's progress.
#[derive(Debug, Clone, Default)]
pub struct WriterState {
    pub written: u64,
    pub bytes: u64,
    /// Messages not written because writing had failed.
    pub discarded: u64,
    /// The first write error; nothing is written after it.
    pub error: Option<String>,
}

/// Runs the writer until [`Command::Finish`] or until every sender is gone.
pub fn run(
    mut bag: BagWriter,
    topics: Receiver<NewTopic>,
    commands: Receiver<Command>,
    state: Arc<Mutex<WriterState>>,
    flush_period: Duration,
) -> Result<BagSummary, String> {
    let mut ids: HashMap<u16, TopicId> = HashMap::new();
    let mut last_flush = Instant::now();
    let mut failed: Option<String> = None;
    let fail = |failed: &mut Option<String>, e: String| {
        if failed.is_none() {
            *failed = Some(e.clone());
            if let Ok(mut s) = state.lock() {
                s.error = Some(e);
            }
        }
    };
    loop {
        let command = match commands.recv_timeout(Duration::from_millis(100)) {
            Ok(c) => Some(c),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => Some(Command::Finish),
        };
        // Topics first: each was sent before its first message.
        while let Ok(NewTopic(index, info)) = topics.try_recv() {
            if failed.is_none() {
                match bag.add_topic(&info) {
                    Ok(id) => {
                        ids.insert(index, id);
                    }
                    Err(e) => fail(&mut failed, e.to_string()),
                }
            }
        }
        match command {
            Some(Command::Message {
                index,
                sequence,
                log_time_ns,
                publish_time_ns,
                data,
            }) => {
                let result = match (failed.is_none(), ids.get(&index)) {
                    (true, Some(id)) => bag
                        .write(*id, sequence, log_time_ns, publish_time_ns, &data)
                        .map_err(|e| e.to_string()),
                    _ => Err(String::new()),
                };
                match result {
                    Ok(()) => {
                        if let Ok(mut s) = state.lock() {
                            s.written += 1;
                        }
                    }
                    Err(e) => {
                        if !e.is_empty() {
                            fail(&mut failed, e);
                        }
                        if let Ok(mut s) = state.lock() {
                            s.discarded += 1;
                        }
                    }
                }
            }
            Some(Command::Finish) => break,
            None => {}
        }
        if failed.is_none() && last_flush.elapsed() >= flush_period {
            last_flush = Instant::now();
            if let Err(e) = bag.flush() {
                fail(&mut failed, e.to_string());
            }
            if let Ok(mut s) = state.lock() {
                s.bytes = bag.bytes_written();
            }
        }
    }
    if let Some(e) = failed {
        return Err(e);
    }
    let summary = bag.finish().map_err(|e| e.to_string())?;
    Ok(summary)
}
