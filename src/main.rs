//! `dcmrta`: parses flags, calls the library, maps errors to an exit code.
//!
//! Exit codes: 0 the episode completed; 1 it ended otherwise (timed out, no robots left,
//! interrupted); 2 bad input or a runtime error (one line on stderr says why).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use world::scenario::{Mode, Overrides, Scenario};

#[derive(Parser)]
#[command(
    name = "dcmrta",
    version,
    about = "Decentralized multi-robot task allocation and navigation (DC-MRTA): one OS process per robot over iceoryx2 shared memory",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run an episode as real processes: one world and N agents over iceoryx2.
    Run {
        #[command(flatten)]
        common: Common,
        /// Tick pacing: `lockstep` (deterministic, as fast as possible) or `realtime` (one tick
        /// per dt of wall-clock time; late agents keep their last command).
        #[arg(long, value_parser = parse_mode)]
        mode: Option<Mode>,
    },
    /// Run an episode in this one process (same brain and referee code, no shared memory).
    Sim {
        #[command(flatten)]
        common: Common,
    },
    /// The world process of a run (started by `run` or `scripts/launch`).
    World {
        #[command(flatten)]
        common: Common,
        /// Tick pacing, as for `run`.
        #[arg(long, value_parser = parse_mode)]
        mode: Option<Mode>,
        /// The run id shared by the world and its agents (a-z, 0-9, '-'; at most 24).
        #[arg(long)]
        run_id: String,
    },
    /// One agent (robot) process of a run.
    Agent {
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
    },
    /// Remove shared memory left by crashed runs (all runs without live processes, or one).
    Clean {
        /// Only this run.
        #[arg(long)]
        run_id: Option<String>,
    },
    /// Rebuild DIR/replay.html (a self-contained page to open in a browser) from
    /// DIR/trajectory.bin, the log that `run` and `sim` write.
    Replay {
        /// A results folder: the `--out` of `run` or `sim`.
        dir: PathBuf,
    },
}

/// Flags shared by `run` and `sim` (and the role commands); each overrides the scenario file.
#[derive(Args)]
struct Common {
    /// Scenario file (TOML), e.g. scenarios/quick.toml.
    scenario: PathBuf,
    /// Number of robots (agent processes); overrides `robots.count`.
    #[arg(long)]
    agents: Option<usize>,
    /// Seed of every random draw; overrides `seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// Task-allocation policy: nearest or regret; overrides `policy.name`.
    #[arg(long)]
    policy: Option<String>,
    /// Folder for summary.json, tasks.csv, positions.csv, trajectory.bin, replay.html and logs
    /// (default: a fresh folder under results/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

fn parse_mode(s: &str) -> Result<Mode, String> {
    match s {
        "lockstep" => Ok(Mode::Lockstep),
        "realtime" => Ok(Mode::Realtime),
        _ => Err(format!("`{s}`: expected lockstep or realtime")),
    }
}

impl Common {
    fn overrides(&self, mode: Option<Mode>) -> Overrides {
        Overrides {
            agents: self.agents,
            seed: self.seed,
            policy: self.policy.clone(),
            mode,
        }
    }

    fn load(&self, mode: Option<Mode>) -> anyhow::Result<(Scenario, PathBuf)> {
        let scenario = Scenario::load(&self.scenario, &self.overrides(mode))?;
        let out = self.out.clone().unwrap_or_else(|| {
            dcmrta::outdir::default_out(&scenario.file.name, scenario.file.seed)
        });
        Ok((scenario, out))
    }

    fn progress(&self) -> Option<f64> {
        (!self.quiet).then_some(2.0)
    }
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("dcmrta: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn finished(outcome: &str) -> ExitCode {
    if outcome == "completed" {
        ExitCode::SUCCESS
    } else {
        eprintln!("dcmrta: the episode did not complete: {outcome}");
        ExitCode::from(1)
    }
}

fn real_main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Cmd::Run { common, mode } => {
            let (scenario, out) = common.load(mode)?;
            let report = dcmrta::launch::run(
                &common.scenario,
                &common.overrides(mode),
                &out,
                common.quiet,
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
            let _ = scenario;
            Ok(finished(&report.summary.outcome))
        }
        Cmd::Sim { common } => {
            let (scenario, out) = common.load(None)?;
            let (world, summary) =
                dcmrta::sim::simulate_logged(&scenario, common.progress(), Some(&out))?;
            world::results::write_all(&out, &world, &summary)?;
            dcmrta::replay::build_or_warn(&out);
            println!("{}", summary.human());
            println!("  results   {}", out.display());
            Ok(finished(&summary.outcome))
        }
        Cmd::World {
            common,
            mode,
            run_id,
        } => {
            let (scenario, out) = common.load(mode)?;
            let report = world::process::run_world(
                &scenario,
                &world::process::WorldOptions {
                    run_id,
                    out: out.clone(),
                    progress_every_s: common.progress(),
                },
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            dcmrta::replay::build_or_warn(&out);
            if report.notify_mismatches > 0 {
                eprintln!(
                    "[world] warning: {} ticks reached fewer agents than were alive (fd limit?)",
                    report.notify_mismatches
                );
            }
            println!("{}", report.summary.human());
            Ok(finished(&report.summary.outcome))
        }
        Cmd::Agent {
            common,
            mode,
            run_id,
            id,
            world_timeout_s,
        } => {
            let (scenario, _) = common.load(mode)?;
            let exit = agent::process::run_agent(
                &scenario,
                &agent::process::AgentOptions {
                    run_id,
                    id,
                    world_timeout: Duration::from_secs_f64(world_timeout_s.max(0.1)),
                },
            )
            .map_err(|e| anyhow::anyhow!("agent {id}: {e}"))?;
            match exit {
                agent::process::AgentExit::WorldGone => {
                    eprintln!("agent {id}: the world fell silent; leaving");
                    Ok(ExitCode::from(3))
                }
                _ => Ok(ExitCode::SUCCESS),
            }
        }
        Cmd::Replay { dir } => {
            let r = dcmrta::replay::build(&dir)?;
            println!(
                "{}: {} of {} logged frames, {} KiB{}",
                r.path.display(),
                r.frames,
                r.log_frames,
                r.bytes.div_ceil(1024),
                if r.truncated { " (log truncated)" } else { "" }
            );
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Clean { run_id } => {
            let ids = match run_id {
                Some(id) => vec![id],
                None => ipc_transport::RunSpace::list_runs(),
            };
            let mut removed = 0;
            for id in ids {
                let space =
                    ipc_transport::RunSpace::new(&id).map_err(|e| anyhow::anyhow!("{e}"))?;
                space.remove_stale().map_err(|e| anyhow::anyhow!("{e}"))?;
                let alive = space.alive_nodes().map_err(|e| anyhow::anyhow!("{e}"))?;
                if alive > 0 {
                    println!("run {id}: {alive} live processes, skipped");
                    continue;
                }
                let n = space.leftovers().len();
                space.remove_all().map_err(|e| anyhow::anyhow!("{e}"))?;
                println!("run {id}: removed {n} files");
                removed += 1;
            }
            println!("cleaned {removed} runs");
            Ok(ExitCode::SUCCESS)
        }
    }
}
