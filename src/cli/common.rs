//! What several commands share: the scenario flags of `run`, `sim` and the role commands,
//! seed lists, and the exit code of an episode.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use scenario::{Mode, NavMode, Overrides, Scenario};

/// `--navigation`'s values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Navigation {
    /// A* path + ORCA.
    Free,
    /// The grid protocol (PIBT) + ORCA as safety layer.
    Grid,
}

impl Navigation {
    /// The scenario's value.
    pub fn mode(self) -> NavMode {
        match self {
            Navigation::Free => NavMode::Free,
            Navigation::Grid => NavMode::Grid,
        }
    }
}

/// Flags shared by `run` and `sim` (and the role commands); each overrides the scenario file.
#[derive(Args)]
pub struct Common {
    /// Scenario file (TOML), e.g. scenarios/quick.toml.
    pub scenario: PathBuf,
    /// Number of robots (agent processes); overrides `robots.count`.
    #[arg(long)]
    pub agents: Option<usize>,
    /// Seed of every random draw; overrides `seed`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Task-allocation policy: nearest, regret, auction, auction-line, lookahead or attention; overrides `policy.name`.
    #[arg(long)]
    pub policy: Option<String>,
    /// Navigation: `free` (A* + ORCA) or `grid` (the grid protocol, for narrow maps);
    /// overrides `navigation.mode`.
    #[arg(long, value_enum)]
    pub navigation: Option<Navigation>,
    /// Folder for summary.json, tasks.csv, positions.csv, trajectory.bin, replay.html and logs
    /// (default: a fresh folder under results/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

impl Common {
    /// The flags as scenario overrides, with the tick pacing `mode`.
    pub fn overrides(&self, mode: Option<Mode>) -> Overrides {
        Overrides {
            agents: self.agents,
            seed: self.seed,
            policy: self.policy.clone(),
            mode,
            navigation: self.navigation.map(Navigation::mode),
            weights: None,
        }
    }

    /// The checked scenario (its policy too) and the results folder.
    pub fn load(&self, mode: Option<Mode>) -> anyhow::Result<(Scenario, PathBuf)> {
        let scenario = crate::load_scenario(&self.scenario, &self.overrides(mode))?;
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| crate::outdir::default_out(&scenario.file.name, scenario.file.seed));
        Ok((scenario, out))
    }

    /// Seconds between progress lines, `None` with `--quiet`.
    pub fn progress(&self) -> Option<f64> {
        (!self.quiet).then_some(2.0)
    }
}

/// Parses `--mode`.
pub fn parse_mode(s: &str) -> Result<Mode, String> {
    match s {
        "lockstep" => Ok(Mode::Lockstep),
        "realtime" => Ok(Mode::Realtime),
        _ => Err(format!("`{s}`: expected lockstep or realtime")),
    }
}

/// Seeds given as a range `A..=B` or a comma-separated list.
#[derive(Clone, Debug)]
pub struct SeedList(pub Vec<u64>);

/// Parses a [`SeedList`].
pub fn parse_seeds(s: &str) -> Result<SeedList, String> {
    if let Some((a, b)) = s.split_once("..=") {
        let a: u64 = a.trim().parse().map_err(|e| format!("`{s}`: {e}"))?;
        let b: u64 = b.trim().parse().map_err(|e| format!("`{s}`: {e}"))?;
        if a > b {
            return Err(format!("`{s}`: empty range"));
        }
        return Ok(SeedList((a..=b).collect()));
    }
    s.split(',')
        .map(|x| x.trim().parse::<u64>().map_err(|e| format!("`{x}`: {e}")))
        .collect::<Result<Vec<_>, _>>()
        .map(SeedList)
}

/// Exit code 0 for a completed episode, else 1 with a line on stderr.
pub fn finished(outcome: &str) -> ExitCode {
    if outcome == "completed" {
        ExitCode::SUCCESS
    } else {
        // Not eprintln!: a role process whose `run` parent is gone has no stderr to panic on.
        let _ = writeln!(
            std::io::stderr(),
            "dcmrta: the episode did not complete: {outcome}"
        );
        ExitCode::from(1)
    }
}
