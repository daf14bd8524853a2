//! `dcmrta`: the command line of the DC-MRTA runtime (the table and one file per command are in
//! `dcmrta::cli`); errors are printed whole, with their causes.
//!
//! Exit codes: 0 the episode completed; 1 it ended otherwise (timed out, no robots left,
//! interrupted); 2 bad input or a runtime error (one line on stderr says why).

use std::process::ExitCode;

fn main() -> ExitCode {
    // A closed pipe (`dcmrta ... | head`) ends the program quietly, as for any Unix tool,
    // instead of a panic on the next print.
    // SAFETY: called first, before any thread exists; SIG_DFL is a valid disposition.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    dcmrta::malloc::tune();
    dcmrta::policies::single_threaded_candle();
    match dcmrta::cli::main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("dcmrta: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
