//! `dcmrta calibrate-wait`: the wait gate's reach for a large fleet, placed in `sim` on
//! training seeds.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::common::{SeedList, parse_seeds};

/// `dcmrta calibrate-wait`.
#[derive(Args)]
pub struct CalibrateArgs {
    /// Scenario files, all with the fleet size to calibrate.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Trained weights with a wait slot (.safetensors, config beside it).
    #[arg(long)]
    pub weights: PathBuf,
    /// Candidate reaches for the scenarios' fleet size, comma-separated; metres of busy distance.
    #[arg(long, value_delimiter = ',', required = true)]
    pub reaches: Vec<f64>,
    /// The fleet size whose reach stays as trained.
    #[arg(long, default_value_t = 10)]
    pub keep_robots: usize,
    /// Seeds: a range `A..=B` or a comma-separated list (training seeds, not evaluation ones).
    #[arg(long, default_value = "101..=110", value_parser = parse_seeds)]
    pub seeds: SeedList,
    /// Output folder (baselines, one folder and weights file per candidate, best.*).
    /// Navigation of every run: free or grid (default: each scenario's own).
    #[arg(long, value_enum)]
    pub navigation: Option<crate::cli::common::Navigation>,
    #[arg(long, default_value = "results/calibrate-wait")]
    pub out: PathBuf,
    /// Worker threads (one simulation each).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Calibrates, prints the table and the choice; exit 1 when no candidate qualifies.
pub fn command(a: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let out = a.out.clone();
    let keep = a.keep_robots;
    let report = crate::calibrate::run(&crate::calibrate::CalibrateOptions {
        scenarios: a.scenarios,
        weights: a.weights,
        reaches_m: a.reaches,
        keep_robots: a.keep_robots,
        seeds: a.seeds.0,
        navigation: a.navigation.map(crate::cli::common::Navigation::mode),
        out: a.out,
        threads: a.threads,
        quiet: a.quiet,
    })?;
    print!("{}", report.markdown());
    match report.chosen {
        Some(i) => {
            println!(
                "chosen: {:.2} m with {} robots ({:.2} m kept for {}); weights in {}",
                report.candidates[i].reach_m,
                report.robots,
                report.kept_reach_m,
                keep,
                out.join("best.safetensors").display()
            );
            Ok(ExitCode::SUCCESS)
        }
        None => {
            eprintln!(
                "calibrate-wait: no candidate reach kept makespan below both nearest's and regret's on every scenario; nothing written to {}",
                out.join("best.safetensors").display()
            );
            Ok(ExitCode::FAILURE)
        }
    }
}
