//! Reading a bag for the commands: one streaming pass with a progress bar that appears
//! once a pass has taken more than a second (and only on a terminal).

use crate::analysis::Analyzer;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rosbag2_mcap::{BagMessage, BagReader, Damage};
use serde::Serialize;
use std::path::Path;
use std::time::{Duration, Instant};

/// Why a command could not run.
#[derive(Debug)]
pub enum Failure {
    /// Missing path, not a bag, bad arguments: exit 2.
    BadInput(String),
    /// Writing the output failed: exit 1.
    Output(String),
}

/// Where reading stopped early (JSON form of [`Damage`]).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DamageReport {
    pub file: String,
    pub offset: u64,
    pub reason: String,
}

impl From<&Damage> for DamageReport {
    fn from(d: &Damage) -> Self {
        DamageReport {
            file: d.file.display().to_string(),
            offset: d.offset,
            reason: d.reason.clone(),
        }
    }
}

impl std::fmt::Display for DamageReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: stopped at byte {}: {}",
            self.file, self.offset, self.reason
        )
    }
}

/// What a pass read.
#[derive(Debug, Clone)]
pub struct Pass {
    pub messages: u64,
    pub bytes: u64,
    pub damage: Option<DamageReport>,
}

/// Opens a bag (directory or .mcap file); errors are bad input.
pub fn open(path: &Path) -> Result<BagReader, Failure> {
    if !path.exists() {
        return Err(Failure::BadInput(format!(
            "{}: no such file or directory",
            path.display()
        )));
    }
    BagReader::open(path).map_err(|e| Failure::BadInput(e.to_string()))
}

/// Streams every message of the bag at `path` into `f`. A bag whose very first record
/// is unreadable is not a bag (bad input); damage after that ends the pass early.
pub fn for_each(
    path: &Path,
    what: &str,
    mut f: impl FnMut(&BagMessage) -> Result<(), Failure>,
) -> Result<Pass, Failure> {
    let mut reader = open(path)?;
    let total = reader.total_bytes();
    let bar = ProgressBar::hidden();
    bar.set_length(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{msg} [{bar:40}] {bytes}/{total_bytes} {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    let began = Instant::now();
    let mut shown = false;
    let mut messages = 0u64;
    #[allow(clippy::while_let_on_iterator)] // the reader is queried inside the loop
    while let Some(m) = reader.next() {
        f(&m)?;
        messages += 1;
        if messages.is_multiple_of(8192) {
            if !shown && began.elapsed() > Duration::from_secs(1) {
                bar.set_draw_target(ProgressDrawTarget::stderr());
                shown = true;
            }
            if shown {
                bar.set_position(reader.bytes_read());
            }
        }
    }
    bar.finish_and_clear();
    let damage = reader.damage().map(DamageReport::from);
    if messages == 0 {
        if let Some(d) = &damage {
            return Err(Failure::BadInput(format!("not a readable bag: {d}")));
        }
    }
    Ok(Pass {
        messages,
        bytes: reader.bytes_read(),
        damage,
    })
}

/// Feeds a whole bag into an [`Analyzer`].
pub fn analyse(path: &Path) -> Result<(Analyzer, Pass), Failure> {
    analyse_with(path, Analyzer::new())
}

/// [`analyse`] with the given analyzer (e.g. [`Analyzer::for_plots`]).
pub fn analyse_with(path: &Path, mut a: Analyzer) -> Result<(Analyzer, Pass), Failure> {
    let pass = for_each(path, "reading", |m| {
        a.feed(&m.topic.name, &m.topic.type_name, m.log_time_ns, &m.data);
        Ok(())
    })?;
    a.finish();
    Ok((a, pass))
}
