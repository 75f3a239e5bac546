//! Graceful shutdown on SIGINT / SIGTERM, and the exit-code convention for bad input.

use std::fmt::Display;

/// Resolves when the process receives SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    use tokio::signal::unix::{signal, SignalKind};
    match (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    ) {
        (Ok(mut interrupt), Ok(mut terminate)) => {
            tokio::select! {
                _ = interrupt.recv() => {}
                _ = terminate.recv() => {}
            }
        }
        _ => {
            // No signal handling available: fall back to Ctrl-C only.
            let _ = tokio::signal::ctrl_c().await;
        }
    }
}

/// Exit code for bad input (arguments, files, parameters), ARCHITECTURE.md §7.
pub const EXIT_BAD_INPUT: i32 = 2;

/// Prints `program: error` as one line on stderr and exits with code 2.
pub fn exit_bad_input(program: &str, error: impl Display) -> ! {
    eprintln!("{program}: {error}");
    std::process::exit(EXIT_BAD_INPUT)
}
