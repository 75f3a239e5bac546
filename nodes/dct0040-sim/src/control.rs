//! The run-time control socket (`--control PATH`): a Unix stream socket taking one-line
//! text commands and answering each with one line.
//!
//! | command | answer |
//! | --- | --- |
//! | `state` | one line of JSON: true plant and drive state (see `Server::state_json`) |
//! | `fault SPEC` | `ok`; SPEC as `--fault` (times count from now), `fault clear` clears all |
//! | `disconnect DUR` | `ok`; close the pty and remove the link for DUR, then come back |
//! | `estop on` / `estop off` | `ok`; the drive's hardware e-stop input |
//! | `chest Z` / `chest off` | `ok`; contact height Z (m, cpr_base) or no chest |
//! | `quit` | `ok`; the simulator exits (link removed) |
//!
//! Anything else: `error: ...`.

use crate::faults::parse_duration;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::thread;

/// A parsed control command.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlCommand {
    /// Report the state.
    State,
    /// Merge a fault spec.
    Fault(String),
    /// Disconnect for a duration (s).
    Disconnect(f64),
    /// E-stop input.
    Estop(bool),
    /// Chest contact height (None: no chest).
    Chest(Option<f64>),
    /// Exit.
    Quit,
    /// Not understood (the reason).
    Invalid(String),
}

impl ControlCommand {
    /// Parses one line.
    pub fn parse(line: &str) -> ControlCommand {
        let line = line.trim();
        let (word, rest) = match line.split_once(char::is_whitespace) {
            Some((w, r)) => (w, r.trim()),
            None => (line, ""),
        };
        match (word, rest) {
            ("state", "") => ControlCommand::State,
            ("quit", "") => ControlCommand::Quit,
            ("fault", spec) if !spec.is_empty() => ControlCommand::Fault(spec.to_string()),
            ("disconnect", d) => match parse_duration(d) {
                Ok(s) if s > 0.0 => ControlCommand::Disconnect(s),
                Ok(_) => ControlCommand::Invalid("disconnect needs a duration > 0".into()),
                Err(e) => ControlCommand::Invalid(format!("disconnect: {e}")),
            },
            ("estop", "on") => ControlCommand::Estop(true),
            ("estop", "off") => ControlCommand::Estop(false),
            ("chest", "off") => ControlCommand::Chest(None),
            ("chest", z) => match z.parse::<f64>() {
                Ok(v) if v.is_finite() => ControlCommand::Chest(Some(v)),
                _ => ControlCommand::Invalid(format!("chest: `{z}` is not a height in m or `off`")),
            },
            _ => ControlCommand::Invalid(format!(
                "unknown command `{line}` (state, fault SPEC, fault clear, disconnect DUR, \
                 estop on|off, chest Z|off, quit)"
            )),
        }
    }
}

/// A command with the channel its one-line answer goes back on.
#[derive(Debug)]
pub struct ControlRequest {
    /// The command.
    pub command: ControlCommand,
    /// Where the answer goes.
    pub reply: Sender<String>,
}

/// The listening control socket; removes its file when dropped.
#[derive(Debug)]
pub struct ControlSocket {
    path: PathBuf,
}

impl Drop for ControlSocket {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

fn serve_connection(stream: UnixStream, tx: Sender<ControlRequest>) {
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    let reader = BufReader::new(stream);
    for line in reader.lines() {
        let Ok(line) = line else { return };
        if line.trim().is_empty() {
            continue;
        }
        let (rtx, rrx) = channel();
        let req = ControlRequest {
            command: ControlCommand::parse(&line),
            reply: rtx,
        };
        if tx.send(req).is_err() {
            return;
        }
        let answer = rrx
            .recv()
            .unwrap_or_else(|_| "error: simulator stopping".into());
        if writeln!(writer, "{answer}").is_err() {
            return;
        }
    }
}

/// Binds `path` (replacing a stale socket file) and serves it from a thread. Returns the
/// socket guard and the receiver the device loop polls.
pub fn start(path: &Path) -> std::io::Result<(ControlSocket, Receiver<ControlRequest>)> {
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        use std::os::unix::fs::FileTypeExt;
        if meta.file_type().is_socket() {
            let _ = std::fs::remove_file(path);
        }
    }
    let listener = UnixListener::bind(path)?;
    let (tx, rx) = channel();
    thread::Builder::new()
        .name("control".into())
        .spawn(move || {
            for stream in listener.incoming() {
                let Ok(stream) = stream else { continue };
                let tx = tx.clone();
                let _ = thread::Builder::new()
                    .name("control-conn".into())
                    .spawn(move || serve_connection(stream, tx));
            }
        })?;
    Ok((
        ControlSocket {
            path: path.to_path_buf(),
        },
        rx,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_commands() {
        assert_eq!(ControlCommand::parse("state"), ControlCommand::State);
        assert_eq!(
            ControlCommand::parse("fault drop=0.05"),
            ControlCommand::Fault("drop=0.05".into())
        );
        assert_eq!(
            ControlCommand::parse("disconnect 500ms"),
            ControlCommand::Disconnect(0.5)
        );
        assert_eq!(
            ControlCommand::parse("estop on"),
            ControlCommand::Estop(true)
        );
        assert_eq!(
            ControlCommand::parse("chest -0.115"),
            ControlCommand::Chest(Some(-0.115))
        );
        assert_eq!(ControlCommand::parse("quit"), ControlCommand::Quit);
        for bad in [
            "",
            "fault",
            "disconnect",
            "disconnect 0s",
            "chest x",
            "jump",
        ] {
            assert!(
                matches!(ControlCommand::parse(bad), ControlCommand::Invalid(_)),
                "{bad}"
            );
        }
    }
}
