//! `dcmrta eval`: a grid of layouts × robot counts × policies × seeds in `sim`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::common::{SeedList, parse_seeds};

/// `dcmrta eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// Scenario files (one per layout).
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Robot counts, comma-separated (default: each scenario's own).
    #[arg(long, value_delimiter = ',')]
    pub agents: Vec<usize>,
    /// Policies, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "nearest,regret,auction,lookahead,attention"
    )]
    pub policies: Vec<String>,
    /// Seeds: a range `A..=B` or a comma-separated list.
    #[arg(long, default_value = "1..=10", value_parser = parse_seeds)]
    pub seeds: SeedList,
    /// Tasks per episode (default: each scenario's own).
    #[arg(long)]
    pub tasks: Option<usize>,
    /// Attention weights (.safetensors, config beside it), relative to the working directory.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Navigation of every run: free or grid (default: each scenario's own).
    #[arg(long, value_enum)]
    pub navigation: Option<crate::cli::common::Navigation>,
    /// Output folder (runs.csv, summary.csv, summary.md).
    #[arg(long, default_value = "results/eval")]
    pub out: PathBuf,
    /// Worker threads (one simulation each).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the grid and prints its summary table.
pub fn command(a: EvalArgs) -> anyhow::Result<ExitCode> {
    let out = a.out.clone();
    let (_, summary) = crate::eval::run(&crate::eval::EvalOptions {
        scenarios: a.scenarios,
        agents: a.agents,
        policies: a.policies,
        seeds: a.seeds.0,
        tasks: a.tasks,
        weights: a.weights,
        navigation: a.navigation.map(crate::cli::common::Navigation::mode),
        out: a.out,
        threads: a.threads,
        quiet: a.quiet,
    })?;
    print!("{}", crate::eval::summary_markdown(&summary));
    println!("results in {}", out.display());
    Ok(ExitCode::SUCCESS)
}
