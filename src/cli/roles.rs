//! The two process roles that `run` and `scripts/launch` start: `dcmrta world` and
//! `dcmrta agent`.

use std::io::Write as _;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context as _;
use clap::Args;
use scenario::Mode;

use super::common::{Common, finished, parse_mode};

/// `dcmrta world`.
#[derive(Args)]
pub struct WorldArgs {
    #[command(flatten)]
    common: Common,
    /// Tick pacing, as for `run`.
    #[arg(long, value_parser = parse_mode)]
    mode: Option<Mode>,
    /// The run id shared by the world and its agents (a-z, 0-9, '-'; at most 24).
    #[arg(long)]
    run_id: String,
    /// Machine-readable progress lines on stderr, for `run`'s progress bar.
    #[arg(long, hide = true)]
    progress_lines: bool,
}

/// `dcmrta agent`.
#[derive(Args)]
pub struct AgentArgs {
    #[command(flatten)]
    common: Common,
    /// Tick pacing, as for `run` (must match the world's).
    #[arg(long, value_parser = parse_mode)]
    mode: Option<Mode>,
    /// The run id of the world to join.
    #[arg(long)]
    run_id: String,
    /// This robot's id, 0..robots.count.
    #[arg(long)]
    id: u32,
    /// Leave when the world has been silent this long; seconds.
    #[arg(long, default_value_t = 3.0)]
    world_timeout_s: f64,
}

/// A role process outlives its terminal or its `run` parent long enough to finish cleanly
/// (summary written, shared memory removed): a write to a closed stderr or stdout then fails
/// quietly instead of killing the process with SIGPIPE.
fn survive_closed_pipes() {
    // SAFETY: SIG_IGN is a valid disposition; no other code of the process handles SIGPIPE.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_IGN) };
}

/// Plays the episode as the world process.
pub fn world(a: WorldArgs) -> anyhow::Result<ExitCode> {
    survive_closed_pipes();
    let (scenario, out) = a.common.load(a.mode)?;
    world::results::check_writable(&out).context("--out")?;
    let report = match world::process::run_world(
        &scenario,
        &world::process::WorldOptions {
            run_id: a.run_id,
            out: out.clone(),
            progress_every_s: a.common.progress(),
            progress_lines: a.progress_lines,
        },
    ) {
        Ok(r) => r,
        // Stopped before the first tick: an episode that ended otherwise (exit code 1), as an
        // interrupted one does, not an error.
        Err(e @ world::Error::InterruptedJoining) => {
            eprintln!("dcmrta: {e}");
            return Ok(ExitCode::from(1));
        }
        Err(e) => return Err(e.into()),
    };
    crate::replay::build_or_warn(&out);
    // The summary is on disk already; a closed stdout only loses this copy.
    let _ = writeln!(std::io::stdout(), "{}", report.summary.human());
    Ok(finished(&report.summary.outcome))
}

/// Drives robot `id` as an agent process; exit code 3 when the world fell silent.
pub fn agent(a: AgentArgs) -> anyhow::Result<ExitCode> {
    survive_closed_pipes();
    let (scenario, _) = a.common.load(a.mode)?;
    let f = &scenario.file;
    let policy = attention::build(&f.policy.name, f.policy.weights_path())?;
    let id = a.id;
    let exit = agent::process::run_agent(
        &scenario,
        policy,
        &agent::process::AgentOptions {
            run_id: a.run_id,
            id,
            world_timeout: Duration::from_secs_f64(a.world_timeout_s.max(0.1)),
            transport_only: std::env::var(agent::process::TRANSPORT_ONLY_ENV)
                .is_ok_and(|v| v == "1"),
        },
    )
    .with_context(|| format!("agent {id}"))?;
    match exit {
        agent::process::AgentExit::WorldGone => Ok(ExitCode::from(3)),
        _ => Ok(ExitCode::SUCCESS),
    }
}
