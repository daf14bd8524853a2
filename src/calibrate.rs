//! `dcmrta calibrate-wait`: places the wait gate's reach for a large fleet in the full
//! simulator, after training.
//!
//! The fast model that trains the gate (`dcmrta train`) has no ORCA queueing. With 100 robots
//! and a window of 10 it cannot see what a wait costs the fleet, and training there learns to
//! wait too long (docs/allocation.md, "Calibrating the reach"). This command keeps the trained
//! network and the reach for `keep_robots` robots, and tries each candidate reach for the
//! scenarios' fleet size (the law `D(n)` through both points, [`attention::model::WaitReach`]).
//! It runs every candidate and the `nearest` and `regret` baselines through `dcmrta eval` on
//! the given seeds, which should be training seeds: 101–110 by default, never the evaluation
//! seeds 1–10. The rule: **the largest mean TTD cut among the candidates whose makespan is
//! below both `nearest`'s and `regret`'s on every scenario**. The chosen weights go to
//! `OUT/best.safetensors` (config beside it); every candidate's weights and runs stay in `OUT`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use attention::model::WaitReach;
use serde::{Deserialize, Serialize};

use crate::eval::{self, EvalOptions, RunRow, SummaryRow};

/// Everything `dcmrta calibrate-wait` needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CalibrateOptions {
    /// Scenario files, all with the same fleet size (the one to calibrate).
    pub scenarios: Vec<PathBuf>,
    /// The trained weights (with a wait slot); config beside them.
    pub weights: PathBuf,
    /// Candidate reaches for the scenarios' fleet size; metres of busy distance.
    pub reaches_m: Vec<f64>,
    /// The fleet size whose reach stays as trained.
    pub keep_robots: usize,
    /// Episode seeds (training seeds).
    pub seeds: Vec<u64>,
    /// Output folder.
    /// Navigation of every run; `None`: each scenario's own.
    pub navigation: Option<scenario::NavMode>,
    pub out: PathBuf,
    /// Worker threads.
    pub threads: usize,
    /// No progress lines.
    pub quiet: bool,
}

/// One candidate on one scenario, against `nearest` on the same seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Scenario name.
    pub scenario: String,
    /// Change of mean TTD vs `nearest`; percent.
    pub ttd_pct: f64,
    /// Change of mean makespan vs `nearest`; percent.
    pub makespan_pct: f64,
    /// `regret`'s change of mean makespan vs `nearest`; percent.
    pub regret_makespan_pct: f64,
    /// Change of mean pickup delay vs `nearest`; percent.
    pub pickup_delay_pct: f64,
}

impl Cell {
    /// Makespan below both baselines'.
    pub fn beats_baselines(&self) -> bool {
        self.makespan_pct < 0.0 && self.makespan_pct < self.regret_makespan_pct
    }
}

/// One candidate reach and its cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Reach for the calibrated fleet size; metres.
    pub reach_m: f64,
    /// Its weights file.
    pub weights: PathBuf,
    /// One per scenario.
    pub cells: Vec<Cell>,
}

impl Candidate {
    /// Mean TTD change over the scenarios; percent.
    pub fn mean_ttd_pct(&self) -> f64 {
        self.cells.iter().map(|c| c.ttd_pct).sum::<f64>() / self.cells.len().max(1) as f64
    }

    /// Makespan below both baselines on every scenario.
    pub fn qualifies(&self) -> bool {
        !self.cells.is_empty() && self.cells.iter().all(Cell::beats_baselines)
    }
}

/// The rule of the module doc: the index of the qualifying candidate with the lowest mean TTD
/// change; `None` when no candidate qualifies.
pub fn choose(candidates: &[Candidate]) -> Option<usize> {
    candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.qualifies())
        .min_by(|a, b| a.1.mean_ttd_pct().total_cmp(&b.1.mean_ttd_pct()))
        .map(|(i, _)| i)
}

/// What the command found.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    /// The calibrated fleet size.
    pub robots: usize,
    /// The reach kept for `keep_robots`; metres.
    pub kept_reach_m: f64,
    /// Every candidate, in the order given.
    pub candidates: Vec<Candidate>,
    /// Index of the chosen one.
    pub chosen: Option<usize>,
}

impl Report {
    /// The candidates as a Markdown table, the chosen one marked.
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| reach m | scenario | Δ TTD vs nearest | Δ makespan vs nearest | regret Δ makespan | Δ pickup delay | makespan below both |\n|---:|---|---:|---:|---:|---:|---|\n",
        );
        for (i, c) in self.candidates.iter().enumerate() {
            let mark = if self.chosen == Some(i) {
                " (chosen)"
            } else {
                ""
            };
            for cell in &c.cells {
                let _ = writeln!(
                    s,
                    "| {:.2}{mark} | {} | {:+.1} % | {:+.1} % | {:+.1} % | {:+.1} % | {} |",
                    c.reach_m,
                    cell.scenario,
                    cell.ttd_pct,
                    cell.makespan_pct,
                    cell.regret_makespan_pct,
                    cell.pickup_delay_pct,
                    if cell.beats_baselines() { "yes" } else { "no" }
                );
            }
        }
        s
    }
}

/// The policy name of candidate `reach_m` in the runs.
fn label(reach_m: f64) -> String {
    format!("attention-reach-{reach_m}m")
}

/// Runs the calibration; writes `OUT/best.*` when a candidate qualifies.
pub fn run(opts: &CalibrateOptions) -> Result<Report> {
    if opts.reaches_m.is_empty() || opts.seeds.is_empty() || opts.scenarios.is_empty() {
        bail!("calibrate-wait: needs at least one scenario, seed and --reaches value");
    }
    if let Some(r) = opts
        .reaches_m
        .iter()
        .find(|r| !(r.is_finite() && **r > 0.0))
    {
        bail!("--reaches: {r} m is not a positive distance");
    }
    let (cfg, trained) = WaitReach::read(&opts.weights).context("--weights")?;
    let scale = cfg.distance_scale_m as f64;
    let kept = trained.metres(opts.keep_robots, scale);
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    // A best.* of an earlier run in this folder must not outlive a run that chooses nothing.
    let best = opts.out.join("best.safetensors");
    for stale in [best.clone(), attention::model::config_path(&best)] {
        if stale.exists() {
            std::fs::remove_file(&stale)
                .with_context(|| format!("cannot remove {}", stale.display()))?;
        }
    }
    let eval_opts = |policies: &[&str], weights: Option<PathBuf>, out: PathBuf| EvalOptions {
        scenarios: opts.scenarios.clone(),
        agents: Vec::new(),
        policies: policies.iter().map(|p| p.to_string()).collect(),
        seeds: opts.seeds.clone(),
        tasks: None,
        weights,
        navigation: opts.navigation,
        out,
        threads: opts.threads,
        quiet: opts.quiet,
    };
    let (mut rows, _) = eval::run(&eval_opts(
        &["nearest", "regret"],
        None,
        opts.out.join("baselines"),
    ))?;
    let robots = fleet_size(&rows)?;
    if robots == opts.keep_robots {
        bail!("the scenarios have {robots} robots, the fleet size --keep-robots keeps");
    }
    let mut files = Vec::new();
    for &reach in &opts.reaches_m {
        let law = WaitReach::through((opts.keep_robots, kept), (robots, reach), scale)
            .context("--reaches")?;
        let weights = opts.out.join(format!("reach-{reach}m.safetensors"));
        law.write(&opts.weights, &weights)?;
        let (mut r, _) = eval::run(&eval_opts(
            &["attention"],
            Some(weights.clone()),
            opts.out.join(format!("reach-{reach}m")),
        ))?;
        for row in &mut r {
            row.policy = label(reach);
        }
        rows.extend(r);
        files.push(weights);
    }
    let summary = eval::summarize(&rows);
    let candidates: Vec<Candidate> = opts
        .reaches_m
        .iter()
        .zip(files)
        .map(|(&reach_m, weights)| Candidate {
            reach_m,
            weights,
            cells: cells(&summary, &label(reach_m)),
        })
        .collect();
    let chosen = choose(&candidates);
    let report = Report {
        robots,
        kept_reach_m: kept,
        candidates,
        chosen,
    };
    std::fs::write(opts.out.join("calibration.md"), report.markdown())?;
    std::fs::write(
        opts.out.join("calibration.json"),
        serde_json::to_string_pretty(&(opts, &report))? + "\n",
    )?;
    if let Some(i) = chosen {
        copy_model(&report.candidates[i].weights, &best)?;
    }
    Ok(report)
}

/// The one fleet size of `rows`.
fn fleet_size(rows: &[RunRow]) -> Result<usize> {
    let mut sizes: Vec<usize> = rows.iter().map(|r| r.agents).collect();
    sizes.sort_unstable();
    sizes.dedup();
    match sizes.as_slice() {
        [n] => Ok(*n),
        _ => bail!("the scenarios must all have the same robot count, found {sizes:?}"),
    }
}

/// The cells of candidate `policy`, one per scenario that has it, `nearest` and `regret`.
fn cells(summary: &[SummaryRow], policy: &str) -> Vec<Cell> {
    summary
        .iter()
        .filter(|s| s.policy == policy)
        .filter_map(|s| {
            let regret = summary.iter().find(|r| {
                r.scenario == s.scenario && r.agents == s.agents && r.policy == "regret"
            })?;
            Some(Cell {
                scenario: s.scenario.clone(),
                ttd_pct: s.ttd_vs_nearest_pct,
                makespan_pct: s.makespan_vs_nearest_pct,
                regret_makespan_pct: regret.makespan_vs_nearest_pct,
                pickup_delay_pct: s.pickup_delay_vs_nearest_pct,
            })
        })
        .collect()
}

/// Copies a weights file and its config.
fn copy_model(from: &Path, to: &Path) -> Result<()> {
    use attention::model::config_path;
    std::fs::copy(from, to).with_context(|| format!("cannot write {}", to.display()))?;
    std::fs::copy(config_path(from), config_path(to))
        .with_context(|| format!("cannot write {}", config_path(to).display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(ttd: f64, mk: f64, regret_mk: f64) -> Cell {
        Cell {
            scenario: "s".into(),
            ttd_pct: ttd,
            makespan_pct: mk,
            regret_makespan_pct: regret_mk,
            pickup_delay_pct: 0.0,
        }
    }

    fn cand(reach_m: f64, cells: Vec<Cell>) -> Candidate {
        Candidate {
            reach_m,
            weights: PathBuf::new(),
            cells,
        }
    }

    #[test]
    fn the_largest_ttd_cut_among_those_that_beat_both_baselines_on_every_scenario() {
        let c = vec![
            // Short reach: beats both everywhere, a modest TTD cut.
            cand(0.5, vec![cell(-16.0, -4.0, -2.0), cell(-19.0, -6.0, -2.0)]),
            // Middle: beats both everywhere, a larger cut: chosen.
            cand(1.0, vec![cell(-24.0, -5.0, -2.0), cell(-28.0, -4.0, -2.0)]),
            // Long: the largest cut, but above regret's makespan on one scenario.
            cand(2.0, vec![cell(-32.0, -3.0, -2.0), cell(-34.0, -1.0, -2.0)]),
        ];
        assert_eq!(choose(&c), Some(1));
        assert!(!c[2].qualifies());
        // Below regret but above nearest does not count either.
        assert!(!cell(-30.0, 0.5, 1.0).beats_baselines());
        assert!(cell(-30.0, -0.5, 1.0).beats_baselines());
    }

    #[test]
    fn none_when_no_candidate_beats_both_everywhere() {
        let c = vec![cand(2.0, vec![cell(-30.0, 1.0, -2.0)]), cand(1.0, vec![])];
        assert_eq!(choose(&c), None);
    }

    #[test]
    fn mixed_fleet_sizes_are_refused() {
        let row = |agents| RunRow {
            agents,
            ..RunRow::parse(&format!(
                "s,m.map,{agents},nearest,1,completed,1,1,1,1,1,0,0,1,1,1,x,1"
            ))
            .unwrap()
        };
        assert_eq!(fleet_size(&[row(100), row(100)]).unwrap(), 100);
        let err = fleet_size(&[row(10), row(100)]).unwrap_err().to_string();
        assert!(err.contains("same robot count"), "{err}");
    }
}
