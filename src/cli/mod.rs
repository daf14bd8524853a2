//! The command line: the clap table ([`Cli`], [`Cmd`]) and one file per command, each with its
//! flags and the function that runs it ([`dispatch`]). The work itself is in the library's
//! modules (`launch`, `sim`, `train`, `eval`, …); these files turn flags into options and
//! results into lines and exit codes.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub mod calibrate;
pub mod common;
pub mod eval;
pub mod interop;
pub mod maintenance;
pub mod plot;
pub mod roles;
pub mod run;
pub mod sim;
pub mod train;

/// `dcmrta`.
#[derive(Parser)]
#[command(
    name = "dcmrta",
    version,
    about = "Decentralized multi-robot task allocation and navigation (DC-MRTA): one OS process per robot over iceoryx2 shared memory",
    long_about = None
)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Cmd,
}

/// Every command.
#[derive(Subcommand)]
pub enum Cmd {
    /// Run an episode as real processes: one world and N agents over iceoryx2.
    Run(run::RunArgs),
    /// Run an episode in this one process (same brain and referee code, no shared memory).
    ///
    /// A goal scenario (a `[goals]` table: RVO2's Circle or Blocks, fixed goals, no tasks) runs
    /// the crowd stepper instead and reports steps to all-at-goal and the minimum separation.
    Sim(sim::SimArgs),
    /// The world process of a run (started by `run` or `scripts/launch`).
    World(roles::WorldArgs),
    /// One agent (robot) process of a run.
    Agent(roles::AgentArgs),
    /// List this user's runs on this machine: id, world pid, live or stale, mode, robots,
    /// ticks so far, scenario.
    Ls,
    /// Watch a live run in the browser: serves a page on 127.0.0.1 that draws the fleet from
    /// the run's snapshots (the drawing of replay.html) until Ctrl-C.
    Watch {
        /// The run (`dcmrta ls`); default: the only live run of this user.
        run_id: Option<String>,
        /// Port on 127.0.0.1 (0: any free port; the address is printed).
        #[arg(long, default_value_t = 8765)]
        port: u16,
    },
    /// Relay a run between this host and others over Zenoh: starts `dcmrta-bridge` (its own
    /// binary, beside this one) with these arguments (`dcmrta bridge --help`; docs/multihost.md).
    #[command(disable_help_flag = true)]
    Bridge {
        /// The bridge's arguments: `host ...` on the world's host, `join ...` on an agent host.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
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
    /// Train the attention policy (REINFORCE, greedy-rollout baseline) on scenario instances.
    Train(train::TrainArgs),
    /// Evaluate policies over a grid of scenarios x robot counts x policies x seeds in `sim`.
    Eval(eval::EvalArgs),
    /// Place the wait gate's reach for a large fleet in `sim`, on training seeds, after training.
    CalibrateWait(calibrate::CalibrateArgs),
    /// Turn another tool's problem into a scenario (see docs/interop.md).
    #[command(subcommand)]
    Import(interop::ImportCmd),
    /// Write an episode in another tool's format (see docs/interop.md).
    #[command(subcommand)]
    Export(interop::ExportCmd),
    /// Draw (again) the plots of `train` and `eval` from their CSV files, as SVG and PNG.
    #[command(long_about = plot::PLOT_ABOUT, after_long_help = plot::PLOT_EXAMPLES)]
    Plot(plot::PlotArgs),
}

/// Runs `cmd`: the dispatch table.
pub fn dispatch(cmd: Cmd) -> anyhow::Result<ExitCode> {
    match cmd {
        Cmd::Run(a) => run::command(a),
        Cmd::Sim(a) => sim::command(a),
        Cmd::World(a) => roles::world(a),
        Cmd::Agent(a) => roles::agent(a),
        Cmd::Clean { run_id } => maintenance::clean(run_id),
        Cmd::Ls => maintenance::ls(),
        Cmd::Bridge { args } => maintenance::bridge(&args),
        Cmd::Watch { run_id, port } => maintenance::watch(run_id, port),
        Cmd::Replay { dir } => maintenance::replay(dir),
        Cmd::Train(a) => train::command(a),
        Cmd::Eval(a) => eval::command(a),
        Cmd::CalibrateWait(a) => calibrate::command(a),
        Cmd::Import(c) => interop::import(c),
        Cmd::Export(c) => interop::export(c),
        Cmd::Plot(a) => plot::command(a),
    }
}

/// Parses the command line, sets up logging and runs the command.
pub fn main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    crate::logging::init();
    dispatch(cli.command)
}
