//! The trajectory node's own command line: `--mode M` before `--ros-args`.

use cpr_cores::trajectory::{Mode, MODE_NAMES};
use cpr_ros::exit_bad_input;

pub const PROGRAM: &str = "cpr-trajectory";

/// Turns `--mode M` (before --ros-args) into parameters; other user arguments are errors.
pub fn rewrite_arguments(argv: Vec<String>) -> Vec<String> {
    let mut out = vec![argv.first().cloned().unwrap_or_else(|| PROGRAM.into())];
    let (mut injected, mut i) = (Vec::new(), 1);
    while i < argv.len() && argv[i] != "--ros-args" {
        let mode = match argv[i].strip_prefix("--mode=") {
            Some(m) => m.to_string(),
            None if argv[i] == "--mode" => {
                i += 1;
                argv.get(i)
                    .cloned()
                    .unwrap_or_else(|| exit_bad_input(PROGRAM, "--mode needs a value"))
            }
            None => exit_bad_input(
                PROGRAM,
                format!(
                    "unknown argument '{}' (usage: {PROGRAM} [--mode MODE] [--ros-args ...])",
                    argv[i]
                ),
            ),
        };
        if Mode::parse(&mode).is_none() {
            exit_bad_input(
                PROGRAM,
                format!("--mode '{mode}': expected one of {}", MODE_NAMES.join(", ")),
            );
        }
        injected.extend(["-p".into(), format!("mode:='{mode}'")]);
        if mode == "paper-trajectory" {
            injected.extend(["-p".into(), "auto_start:=true".into()]);
        }
        i += 1;
    }
    if !injected.is_empty() {
        out.push("--ros-args".into());
        out.extend(injected);
        out.push("--".into());
    }
    out.extend(argv[i.min(argv.len())..].iter().cloned());
    out
}
