//! `dcmrta run`: one world process and N agent processes over iceoryx2.

use std::process::ExitCode;

use clap::Args;
use scenario::Mode;

use super::common::{Common, finished, parse_mode};

/// `dcmrta run`.
#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    common: Common,
    /// Tick pacing: `lockstep` (deterministic, as fast as possible) or `realtime` (one tick
    /// per dt of wall-clock time; late agents keep their last command).
    #[arg(long, value_parser = parse_mode)]
    mode: Option<Mode>,
    /// Robots whose brains you start yourself (e.g. `clients/python/examples/brain.py`): no
    /// agent process is started for them, the run id and secret they need are printed, and the
    /// world waits for them as for any agent (`sim.join_timeout_s`). Comma-separated ids.
    #[arg(long, value_delimiter = ',', value_name = "ID,...")]
    external: Vec<u32>,
}

/// Runs the episode, prints its summary and warnings about what had to be cleaned up.
pub fn command(a: RunArgs) -> anyhow::Result<ExitCode> {
    let RunArgs {
        common,
        mode,
        external,
    } = a;
    // Loaded once here: checked before any process starts, and it names the default results
    // folder; every child loads it again and the world compares their digests.
    let (scenario, out) = common.load(mode)?;
    let report = crate::launch::run(
        &scenario,
        &common.scenario,
        &common.overrides(mode),
        &out,
        common.quiet,
        &external,
    )?;
    println!("{}", report.summary.human());
    println!("  results   {}", out.display());
    if report.agents_killed > 0 {
        eprintln!(
            "dcmrta: warning: {} agents did not leave on their own and were killed",
            report.agents_killed
        );
    }
    if !report.leftovers.is_empty() {
        eprintln!(
            "dcmrta: warning: {} shared-memory files of run {} were left behind (removed)",
            report.leftovers.len(),
            report.run_id
        );
    }
    Ok(finished(&report.summary.outcome))
}
