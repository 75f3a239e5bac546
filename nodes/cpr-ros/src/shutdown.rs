//! Graceful shutdown on SIGINT / SIGTERM, and the exit-code convention for bad input.

use std::fmt::Display;
use std::future::Future;

/// Installs the SIGINT and SIGTERM handlers now, and returns a future that resolves when
/// either arrives.
///
/// The handlers are in place when this returns, not when the future is first polled: a
/// signal that arrives while the node is still starting is held for the loop, instead of
/// killing the process by the default action. Call it before anything whose orderly end
/// matters has started (the bridge: before the serial thread enables the drive). Must be
/// called inside a tokio runtime.
pub fn shutdown_signal() -> impl Future<Output = ()> + Send + 'static {
    use tokio::signal::unix::{signal, SignalKind};
    let handlers = (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    );
    async move {
        match handlers {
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
}

/// Exit code for bad input (arguments, files, parameters), ARCHITECTURE.md §7.
pub const EXIT_BAD_INPUT: i32 = cpr_params::cli::EXIT_BAD_INPUT as i32;

/// Prints `program: error` as one line on stderr and exits with code 2.
pub fn exit_bad_input(program: &str, error: impl Display) -> ! {
    eprintln!("{program}: {error}");
    std::process::exit(EXIT_BAD_INPUT)
}
