//! Plots of training and evaluation, as SVG and PNG, drawn with `plotters`.
//!
//! Every plot is rendered from one CSV file that sits next to it with the same name
//! (`curve.csv` → `curve.svg`, `curve.png`), so the raw numbers always come with the picture and
//! `dcmrta plot` can draw it again from the CSV alone. The parts:
//!
//! - [`table`] reads the CSVs this program writes (one header line, no quoting);
//! - [`figure`] is the [`Figure`] trait (a plot that can draw itself on any plotters backend) and
//!   [`render`], which writes it as SVG and/or PNG;
//! - [`font`] embeds DejaVu Sans (`assets/fonts/`) and registers it with plotters' `ab_glyph`
//!   text backend, so no system font is ever looked up (plotters' default `ttf` feature would
//!   link fontconfig and freetype through font-kit);
//! - one file per plot: [`curve`] (the learning curve of `train`), [`bars`] (makespan, TTD and
//!   collisions per policy from `eval`'s summary, with 95 % intervals) and [`throughput`] (tasks
//!   delivered over time, one line per `eval` run).
//!
//! [`Kind::detect`] tells the plots apart by the CSV header, which is how `dcmrta plot` knows
//! what to draw.

pub mod bars;
pub mod curve;
pub mod figure;
pub mod font;
pub mod table;
pub mod throughput;

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

pub use figure::{Figure, Format, render};
pub use table::Table;

/// The plots this program draws, each from its own CSV.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `curve.csv` of `dcmrta train`: the learning curve.
    Curve,
    /// `summary.csv` of `dcmrta eval`: bar charts per policy.
    Summary,
    /// `throughput-*.csv` of `dcmrta eval`: tasks delivered over time per run.
    Throughput,
}

impl Kind {
    /// Which plot a table is for, from the columns of its header.
    pub fn detect(table: &Table) -> Result<Self> {
        if table.has("step") && table.has("ttd_greedy_s") {
            Ok(Self::Curve)
        } else if table.has("makespan_mean_s") && table.has("policy") {
            Ok(Self::Summary)
        } else if table.has("time_s") && table.has("delivered") && table.has("seed") {
            Ok(Self::Throughput)
        } else if table.has("makespan_s") && table.has("seed") {
            bail!(
                "{}: one row per run has no plot of its own; plot the summary.csv or the \
                 throughput-*.csv beside it",
                table.path().display()
            )
        } else {
            bail!(
                "{}: not a CSV that dcmrta plots (curve.csv of train; summary.csv or \
                 throughput-*.csv of eval); its header is `{}`",
                table.path().display(),
                table.header().join(",")
            )
        }
    }

    /// The figure this kind of plot makes of `table`.
    pub fn figure(self, table: &Table) -> Result<Box<dyn AnyFigure>> {
        Ok(match self {
            Self::Curve => Box::new(curve::LearningCurve::from_table(table)?),
            Self::Summary => Box::new(bars::PolicyBars::from_table(table)?),
            Self::Throughput => Box::new(throughput::Throughput::from_table(table)?),
        })
    }
}

/// A [`Figure`] behind a pointer: renders itself, since [`Figure::draw`] is generic over the
/// backend and cannot be called through `dyn`.
pub trait AnyFigure {
    /// [`render`] of this figure.
    fn render_to(&self, stem: &Path, formats: &[Format]) -> Result<Vec<PathBuf>>;
}

impl<F: Figure> AnyFigure for F {
    fn render_to(&self, stem: &Path, formats: &[Format]) -> Result<Vec<PathBuf>> {
        render(self, stem, formats)
    }
}

/// Draws the plot of `csv` (its kind told by the header) as `formats`, into `out_dir` or next
/// to the CSV, named after it; returns the files written.
pub fn plot_file(csv: &Path, out_dir: Option<&Path>, formats: &[Format]) -> Result<Vec<PathBuf>> {
    let table = Table::read(csv)?;
    let figure = Kind::detect(&table)?.figure(&table)?;
    figure.render_to(&stem_for(csv, out_dir), formats)
}

/// Where the pictures of `csv` go: `out_dir` (or the CSV's folder) / the CSV's name without
/// its extension.
pub fn stem_for(csv: &Path, out_dir: Option<&Path>) -> PathBuf {
    let name = csv
        .file_stem()
        .map(PathBuf::from)
        .unwrap_or_else(|| "plot".into());
    match out_dir {
        Some(dir) => dir.join(name),
        None => csv.with_file_name(name),
    }
}

/// [`plot_file`] for the commands that write a CSV and its plot in one go: a failure is one
/// warning, never an error of the training or evaluation whose numbers are already saved.
pub fn plot_or_warn(csv: &Path) -> Vec<PathBuf> {
    plot_file(csv, None, &Format::ALL).unwrap_or_else(|e| {
        tracing::warn!("no plot of {}: {e:#}", csv.display());
        Vec::new()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_are_told_apart_by_the_header() {
        let kind = |header: &str| Kind::detect(&Table::parse("x.csv", header).unwrap());
        assert_eq!(kind("step,wall_s,ttd_greedy_s").unwrap(), Kind::Curve);
        assert_eq!(
            kind("scenario,agents,policy,makespan_mean_s").unwrap(),
            Kind::Summary
        );
        assert_eq!(
            kind("scenario,agents,policy,seed,time_s,delivered").unwrap(),
            Kind::Throughput
        );
        let runs = kind("scenario,policy,seed,makespan_s")
            .unwrap_err()
            .to_string();
        assert!(runs.contains("summary.csv"), "{runs}");
        let other = kind("a,b").unwrap_err().to_string();
        assert!(other.contains("x.csv") && other.contains("a,b"), "{other}");
    }

    #[test]
    fn pictures_go_next_to_the_csv_or_into_the_folder_given() {
        let csv = Path::new("results/eval/summary.csv");
        assert_eq!(stem_for(csv, None), Path::new("results/eval/summary"));
        assert_eq!(
            stem_for(csv, Some(Path::new("pics"))),
            Path::new("pics/summary")
        );
    }
}
