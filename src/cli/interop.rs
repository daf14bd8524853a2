//! `dcmrta import` and `dcmrta export`: other tools' formats in and out.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;

/// `dcmrta import`.
#[derive(Subcommand)]
pub enum ImportCmd {
    /// Import a League of Robot Runners problem as a scenario.
    ///
    /// The problem (JSON naming map, agent and task files) becomes OUT.toml with OUT.scen (the
    /// robots' starts) and OUT.tasks.csv (the task list) beside it; the map is referenced (or
    /// copied with --copy-map). A task of errands e0,...,ek is pickup at e0, delivery at ek;
    /// see --single for one-location (2023-format) tasks. The window of open tasks is
    /// ceil(numTasksReveal x teamSize), at most 64. The result is loaded back as a check.
    Lorr {
        /// The problem JSON (its file paths are relative to it).
        problem: PathBuf,
        /// The scenario to write, e.g. scenarios/lorr-warehouse.toml.
        #[arg(long)]
        out: PathBuf,
        /// Keep only the first N tasks (default: all, at most 100000).
        #[arg(long)]
        tasks: Option<usize>,
        /// A single-location (2023-format) task becomes a `visit` (pickup and delivery at its
        /// cell) or consecutive ones are paired (`pair`: pickup at task 2j, delivery at 2j+1).
        #[arg(long, default_value = "visit", value_parser = parse_single)]
        single: scenario::import::lorr::SingleLocation,
        /// Copy the map beside the scenario as OUT.map instead of referencing it.
        #[arg(long)]
        copy_map: bool,
        /// Keep only the first N agents (default: all teamSize; at most 16384, the runtime's
        /// robots).
        #[arg(long)]
        robots: Option<usize>,
        /// Start the robots on distinct free cells of the map's largest region drawn with this
        /// seed instead of the problem's agent file (which is then not read). Not the problem's
        /// starts: for problems shipped without their agent file, e.g. the 2024 kit's
        /// warehouse_large_5000.
        #[arg(long, value_name = "SEED")]
        random_starts: Option<u64>,
    },
}

/// `dcmrta export`.
#[derive(Subcommand)]
pub enum ExportCmd {
    /// Export DIR/trajectory.bin as a plan for Kei18/mapf-visualizer.
    ///
    /// Writes DIR/mapf-visualizer.txt, one line `t:(x,y),(x,y),...,` per logged tick with x the
    /// column and y the row of the cell holding each robot's centre (a centre inside an obstacle
    /// becomes the nearest free cell), and DIR/mapf-visualizer.map, the map as the log has it;
    /// prints the command that opens them.
    MapfVisualizer {
        /// A results folder: the `--out` of `run` or `sim`.
        dir: PathBuf,
    },
}

fn parse_single(s: &str) -> Result<scenario::import::lorr::SingleLocation, String> {
    match s {
        "visit" => Ok(scenario::import::lorr::SingleLocation::Visit),
        "pair" => Ok(scenario::import::lorr::SingleLocation::Pair),
        _ => Err(format!("`{s}`: expected visit or pair")),
    }
}

/// Imports the problem and prints what was written.
pub fn import(cmd: ImportCmd) -> anyhow::Result<ExitCode> {
    let ImportCmd::Lorr {
        problem,
        out,
        tasks,
        single,
        copy_map,
        robots,
        random_starts,
    } = cmd;
    let report = crate::import::lorr(&crate::import::LorrImport {
        problem,
        out,
        tasks,
        single,
        copy_map,
        robots,
        random_starts,
    })?;
    println!("{}", report.human());
    Ok(ExitCode::SUCCESS)
}

/// Exports the episode and prints how to open it.
pub fn export(cmd: ExportCmd) -> anyhow::Result<ExitCode> {
    let ExportCmd::MapfVisualizer { dir } = cmd;
    let report = crate::export::mapf_visualizer(&dir)?;
    println!("{}", report.human());
    Ok(ExitCode::SUCCESS)
}
