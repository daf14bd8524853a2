//! `dcmrta eval`: a grid of in-process simulations — scenarios (layouts) × robot counts ×
//! policies × seeds — with one CSV row per run (`runs.csv`) and a summary per (scenario, robot
//! count, policy): mean and 95 % confidence interval of makespan, TTD, pickup delay and
//! collisions, and the change of the means versus `nearest` on the same scenario, robot count
//! and seeds (`summary.csv`, `summary.md`).
//!
//! Every run is `dcmrta::sim::simulate`, i.e. the same referee and brains as `dcmrta sim` and
//! `dcmrta run`. Runs are spread over `threads` worker threads; each run is single-threaded.
//!
//! Plots (`crate::plot`), each beside the CSV it is drawn from: `summary.svg`/`.png` (bars per
//! policy with 95 % intervals) and, per scenario and robot count, the tasks delivered over time
//! of every run, `throughput-<scenario>-<N>robots.csv` with its `.svg`/`.png`.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use scenario::{Overrides, Scenario};
use serde::{Deserialize, Serialize};

mod table;

use table::{RUN_HEADER, summary_csv};
pub use table::{RunRow, SummaryRow, mean_ci95, summarize, summary_markdown};

use crate::plot::throughput::Series;
use crate::progress::{Display, Reporter, Status};

/// Everything `dcmrta eval` needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvalOptions {
    /// Scenario files (one per layout).
    pub scenarios: Vec<PathBuf>,
    /// Robot counts; empty: each scenario's own `robots.count`.
    pub agents: Vec<usize>,
    /// Policy names.
    pub policies: Vec<String>,
    /// Episode seeds.
    pub seeds: Vec<u64>,
    /// Tasks per episode; `None`: each scenario's own `tasks.count`.
    pub tasks: Option<usize>,
    /// Attention weights; `None`: the scenario's `policy.weights` (or the shipped ones).
    pub weights: Option<PathBuf>,
    /// Navigation of every run; `None`: each scenario's own `navigation.mode`.
    #[serde(default)]
    pub navigation: Option<scenario::NavMode>,
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads; > 0.
    pub threads: usize,
    /// No progress lines.
    pub quiet: bool,
}

struct Job {
    scenario: PathBuf,
    agents: Option<usize>,
    policy: String,
    seed: u64,
}

fn run_one(job: &Job, opts: &EvalOptions) -> Result<(RunRow, Series)> {
    let overrides = Overrides {
        agents: job.agents,
        seed: Some(job.seed),
        policy: Some(job.policy.clone()),
        weights: opts.weights.clone(),
        navigation: opts.navigation,
        ..Overrides::default()
    };
    // Its errors name the scenario, or the map or task file at fault.
    let loaded = crate::load_scenario(&job.scenario, &overrides)?;
    let mut file = loaded.file.clone();
    if let Some(t) = opts.tasks {
        file.tasks.count = t;
    }
    let mut scenario = Scenario::from_parts(file, loaded.map.clone())?;
    scenario.source = loaded.source;
    let (world, s) = crate::sim::simulate(&scenario, None)?;
    let deliveries = world
        .book()
        .records()
        .iter()
        .filter_map(|r| r.delivery_s)
        .collect();
    let series = Series::new(&s.scenario, s.agents, &s.policy, s.seed, deliveries);
    let row = RunRow {
        scenario: s.scenario.clone(),
        map: Path::new(&s.map)
            .file_name()
            .map_or(s.map.clone(), |f| f.to_string_lossy().into_owned()),
        agents: s.agents,
        policy: s.policy.clone(),
        seed: s.seed,
        outcome: s.outcome.clone(),
        delivered: s.tasks_delivered,
        tasks: s.tasks_total,
        makespan_s: s.makespan_s.unwrap_or(s.sim_time_s),
        ttd_s: s.ttd_s,
        pickup_delay_s: s.pickup_delay_s,
        throughput_per_min: s.throughput_per_min,
        collisions_agent_agent: s.collisions_agent_agent,
        collisions_agent_obstacle: s.collisions_agent_obstacle,
        min_separation_m: s.min_separation_m.unwrap_or(f32::NAN),
        decision_us_mean: s.decision_us_mean,
        wall_s: s.wall_s,
        git_rev: s.git_rev.clone(),
        max_stall_s: s.max_stall_s,
        stalled_robot_s: s.stalled_robot_s,
    };
    Ok((row, series))
}

/// The file stem of the throughput plot of one scenario and robot count.
fn throughput_stem(scenario: &str, agents: usize) -> String {
    let safe: String = scenario
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("throughput-{safe}-{agents}robots")
}

/// Writes one throughput CSV per scenario and robot count into `out` and draws each, then
/// draws `summary.csv`.
fn write_plots(out: &Path, series: &[Series]) -> Result<()> {
    let mut groups: BTreeMap<(String, usize), Vec<Series>> = BTreeMap::new();
    for s in series {
        groups
            .entry((s.scenario.clone(), s.agents))
            .or_default()
            .push(s.clone());
    }
    for ((scenario, agents), runs) in &groups {
        let csv = out.join(throughput_stem(scenario, *agents) + ".csv");
        std::fs::write(&csv, crate::plot::throughput::csv(runs))
            .with_context(|| format!("cannot write {}", csv.display()))?;
        crate::plot::plot_or_warn(&csv);
    }
    crate::plot::plot_or_warn(&out.join("summary.csv"));
    Ok(())
}

/// What the progress display says after run `n` of `total` finished with `row`.
fn run_status(row: &RunRow, n: usize, total: usize, started: Instant) -> Status {
    let run = format!(
        "{} {} robots {} seed {}: {} makespan {:.1} s TTD {:.1} s collisions {} ({:.1} s)",
        row.scenario,
        row.agents,
        row.policy,
        row.seed,
        row.outcome,
        row.makespan_s,
        row.ttd_s,
        row.collisions_agent_agent + row.collisions_agent_obstacle,
        row.wall_s
    );
    Status {
        position: n as u64,
        length: total as u64,
        line: format!(
            "[eval] {n}/{total} {:.0} s | {run}",
            started.elapsed().as_secs_f64()
        ),
        message: format!("last: {run}"),
    }
}

/// Runs the grid; returns every run's row and the summary.
pub fn run(opts: &EvalOptions) -> Result<(Vec<RunRow>, Vec<SummaryRow>)> {
    crate::policies::single_threaded_candle();
    if opts.scenarios.is_empty() || opts.policies.is_empty() || opts.seeds.is_empty() {
        bail!("eval: needs at least one scenario, policy and seed");
    }
    for p in &opts.policies {
        attention::build(p, opts.weights.as_deref())
            .map_err(|e| anyhow::anyhow!("--policies: {e}"))?;
    }
    let agents: Vec<Option<usize>> = if opts.agents.is_empty() {
        vec![None]
    } else {
        opts.agents.iter().map(|&a| Some(a)).collect()
    };
    let mut jobs = Vec::new();
    for s in &opts.scenarios {
        for &a in &agents {
            for p in &opts.policies {
                for &seed in &opts.seeds {
                    jobs.push(Job {
                        scenario: s.clone(),
                        agents: a,
                        policy: p.clone(),
                        seed,
                    });
                }
            }
        }
    }
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    std::fs::write(
        opts.out.join("eval.json"),
        serde_json::to_string_pretty(opts)? + "\n",
    )?;
    let runs_path = opts.out.join("runs.csv");
    let mut file = std::fs::File::create(&runs_path)
        .with_context(|| format!("cannot create {}", runs_path.display()))?;
    writeln!(file, "{RUN_HEADER}")?;
    let file = Mutex::new(file);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, RunRow, Series)>> = Mutex::new(Vec::new());
    let progress = Mutex::new(Reporter::new(
        Display::choose(opts.quiet),
        "eval",
        "runs",
        jobs.len() as u64,
        0,
    ));
    let first_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let started = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..opts.threads.max(1) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= jobs.len() || first_error.lock().is_ok_and(|e| e.is_some()) {
                        break;
                    }
                    match run_one(&jobs[i], opts) {
                        Ok((row, series)) => {
                            if let Ok(mut f) = file.lock() {
                                let _ = writeln!(f, "{}", row.csv());
                                let _ = f.flush();
                            }
                            let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                            if let Ok(mut p) = progress.lock() {
                                p.update(n == jobs.len(), || {
                                    run_status(&row, n, jobs.len(), started)
                                });
                            }
                            if let Ok(mut r) = results.lock() {
                                r.push((i, row, series));
                            }
                        }
                        Err(e) => {
                            if let Ok(mut slot) = first_error.lock() {
                                slot.get_or_insert(e);
                            }
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap_or(None) {
        return Err(e);
    }
    if let Ok(p) = progress.into_inner() {
        p.finish();
    }
    let mut done = results.into_inner().unwrap_or_default();
    done.sort_by_key(|r| r.0);
    let (rows, series): (Vec<RunRow>, Vec<Series>) = done.into_iter().map(|r| (r.1, r.2)).unzip();
    let summary = summarize(&rows);
    std::fs::write(opts.out.join("summary.csv"), summary_csv(&summary))?;
    std::fs::write(opts.out.join("summary.md"), summary_markdown(&summary))?;
    write_plots(&opts.out, &series)?;
    Ok((rows, summary))
}
