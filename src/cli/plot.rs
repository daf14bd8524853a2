//! `dcmrta plot`: the plots of `train` and `eval` drawn again from their CSVs.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

/// The long help of `dcmrta plot`.
pub const PLOT_ABOUT: &str =
    "Draw (again) the plots of `train` and `eval` from their CSV files, as SVG and PNG.

Which plot a CSV gets is told by its header:
  curve.csv          (train)  the learning curve: greedy-rollout TTD per step and validation TTD
                              vs nearest
  summary.csv        (eval)   bar charts of mean makespan, TTD and collisions per policy with
                              95 % intervals, one row per scenario and robot count
  throughput-*.csv   (eval)   tasks delivered over simulated time, one line per run

Each picture is named after its CSV (curve.csv -> curve.svg, curve.png) and written next to it
unless --out names a folder. Text uses the font embedded in the binary (DejaVu Sans), so the
pictures look the same on every machine. `train` and `eval` draw these plots themselves at the
end; this command is for drawing them again, e.g. from edited or merged CSVs.";

/// The examples of `dcmrta plot`.
pub const PLOT_EXAMPLES: &str = "Examples:
  dcmrta plot models/attention-curve.csv --out assets/readme --format png
  dcmrta plot results/eval/summary.csv results/eval/throughput-*.csv
  dcmrta plot results/train/curve.csv --format png";

/// `dcmrta plot`.
#[derive(Args)]
pub struct PlotArgs {
    /// CSV files written by `train` (curve.csv) or `eval` (summary.csv, throughput-*.csv).
    #[arg(required = true, value_name = "CSV")]
    pub csv: Vec<PathBuf>,
    /// Folder for the pictures (created if missing); default: next to each CSV.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Picture formats, comma-separated: svg, png.
    #[arg(long, value_delimiter = ',', default_value = "svg,png", value_parser = crate::plot::Format::parse)]
    pub format: Vec<crate::plot::Format>,
}

/// Draws every CSV and prints the pictures' paths.
pub fn command(a: PlotArgs) -> anyhow::Result<ExitCode> {
    for csv in &a.csv {
        for path in crate::plot::plot_file(csv, a.out.as_deref(), &a.format)? {
            println!("{}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
