//! Structured logs: `tracing` events from every process, at the level `RUST_LOG` asks for
//! (default `info`; e.g. `RUST_LOG=debug` or `RUST_LOG=world=debug`), written to stderr. For a
//! command a user runs that is the terminal (above any progress bar); for the processes
//! `dcmrta run` starts it is a file: `OUT/logs/agent-K.log` per agent and `OUT/logs/world.log`.
//!
//! The format is tracing-subscriber's default, one event per line: time (UTC), level, span,
//! target, message, fields. [`is_routine`] reads the level back, so `run` can show the world's
//! warnings and errors on the terminal while the routine events go to its log only.

use std::io::{self, IsTerminal as _, Write};

use tracing_subscriber::EnvFilter;
use tracing_subscriber::filter::LevelFilter;
use tracing_subscriber::fmt::MakeWriter;

/// Installs the log subscriber of this process (once; later calls do nothing).
pub fn init() {
    let filter = EnvFilter::builder()
        .with_default_directive(LevelFilter::INFO.into())
        .from_env_lossy();
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(io::stderr().is_terminal())
        .with_writer(Stderr)
        .try_init();
}

/// Whether `line`, from the stderr of a process of ours, is a log event at level INFO or below.
/// Anything else — warnings, errors, a panic, the final error line — is worth showing.
pub fn is_routine(line: &str) -> bool {
    let mut words = line.split_whitespace();
    let _time = words.next();
    matches!(words.next(), Some("INFO" | "DEBUG" | "TRACE"))
}

/// stderr, written above the progress bars when some are shown.
#[derive(Clone, Copy, Debug)]
struct Stderr;

impl Write for Stderr {
    /// A log line that cannot be written (stderr closed: the `run` that read it is gone) is
    /// dropped: tracing-subscriber would report the error with `eprintln!`, which panics on a
    /// closed stderr, and the process must still finish its episode and clean up.
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let _ = crate::progress::above_bars(|| io::stderr().lock().write_all(buf));
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        let _ = io::stderr().flush();
        Ok(())
    }
}

impl<'a> MakeWriter<'a> for Stderr {
    type Writer = Stderr;

    fn make_writer(&'a self) -> Self::Writer {
        *self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routine_events_are_told_from_warnings_and_other_output() {
        assert!(is_routine(
            "2026-01-01T00:00:00.000001Z  INFO world::process: world starting robots=4"
        ));
        assert!(is_routine("2026-01-01T00:00:00.000001Z DEBUG agent: x"));
        assert!(!is_routine(
            "2026-01-01T00:00:00.000001Z  WARN world::process: agents did not leave"
        ));
        assert!(!is_routine("dcmrta: error: only 3 of 4 agents joined"));
        assert!(!is_routine("thread 'main' panicked at src/x.rs:1:1:"));
        assert!(!is_routine(""));
    }
}
