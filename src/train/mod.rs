//! `dcmrta train`: trains the attention policy by REINFORCE with a greedy-rollout baseline
//! (`attention::train::reinforce`) on the instances of one or more scenario files.
//!
//! An instance is a scenario with a training seed (spawn points and task stream drawn from it;
//! training seeds have the top bit set, evaluation uses small seeds, so they never meet) and
//! `episode_tasks` tasks. Two environments play it:
//!
//! - **fast** (default): the event-driven travel-time model (`attention::train::fastsim`), with
//!   path lengths from the same inflated planning grid and distance fields the robots use;
//!   travel time = path length / speed, no other robots in the way.
//! - **sim**: the full in-process simulator — the same referee and brains as `dcmrta sim`,
//!   ORCA navigation included; the reward is the measured time from claim to pickup.
//!
//! Output folder: `curve.csv` (one row per step, validation columns every
//! `validate_every` steps), `checkpoint.safetensors` + `.json` and `state.json` (every
//! `checkpoint_every` steps; `--resume` continues from them), `best.safetensors` (best
//! validation score), `attention.safetensors` (last), `train.json` (the options), and at the
//! end the learning curve drawn from `curve.csv` as `curve.svg` and `curve.png`
//! (`crate::plot::curve`).

mod env;

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use attention::train::reinforce::{
    Reward, StepStats, TrainConfig, TrainState, Trainer, Validation,
};
use scenario::{Overrides, Scenario};
use serde::{Deserialize, Serialize};

pub use env::{EnvKind, FastEnv, SimEnv, make_envs};

use crate::progress::{Display, Reporter, Status};

/// Everything `dcmrta train` needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Scenario files whose layouts and robot counts make the instances (round-robin).
    pub scenarios: Vec<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Tasks per training episode; > 0.
    pub episode_tasks: usize,
    /// Environment.
    pub env: EnvKind,
    /// Rollout threads; > 0.
    pub threads: usize,
    /// Checkpoint every this many steps; > 0.
    pub checkpoint_every: usize,
    /// Continue from `out/checkpoint.safetensors` and `out/state.json`.
    pub resume: bool,
    /// Start a new run from these weights (fine-tuning) instead of random ones.
    #[serde(default)]
    pub init: Option<PathBuf>,
    /// No progress lines.
    pub quiet: bool,
    /// The trainer's parameters.
    pub train: TrainConfig,
}

/// What a finished training run reports.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainReport {
    /// Steps done in total.
    pub steps: usize,
    /// Wall-clock seconds in total (over resumed sessions).
    pub wall_s: f64,
    /// The last validation.
    pub last: Option<Validation>,
    /// Best validation score and its step.
    pub best_score: Option<f64>,
    /// Step of the best score.
    pub best_step: usize,
    /// The weights written last.
    pub weights: PathBuf,
    /// The best weights.
    pub best_weights: PathBuf,
}

/// Loads `path` for training: the scenario with `tasks` tasks.
fn load_scenario(path: &Path, tasks: usize) -> Result<Scenario> {
    // Its errors name the scenario, or the map or task file at fault.
    let s = Scenario::load(path, &Overrides::default())?;
    let mut file = s.file.clone();
    file.tasks.count = tasks;
    file.policy.name = "nearest".into();
    let mut s2 = Scenario::from_parts(file, s.map.clone())?;
    s2.source = s.source;
    Ok(s2)
}

const CURVE_HEADER: &str = "step,wall_s,cost_sample,cost_greedy,ttd_greedy_s,makespan_greedy_s,advantage,loss,grad_norm,decisions,distance_prior,val_ttd_s,val_nearest_ttd_s,val_makespan_s,val_nearest_makespan_s,val_delivered,val_nearest_delivered,val_score,wait_greedy_s,val_wait_s";

fn curve_row(s: &StepStats, wall_s: f64, v: Option<&Validation>, reward: Reward) -> String {
    let mut row = format!(
        "{},{:.2},{:.3},{:.3},{:.3},{:.3},{:.5},{:.6},{:.5},{},{:.5}",
        s.step,
        wall_s,
        s.cost_sample,
        s.cost_greedy,
        s.ttd_greedy_s,
        s.makespan_greedy_s,
        s.advantage,
        s.loss,
        s.grad_norm,
        s.decisions,
        s.distance_prior
    );
    match v {
        Some(v) => {
            let _ = write!(
                row,
                ",{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.5}",
                v.ttd_s,
                v.nearest_ttd_s,
                v.makespan_s,
                v.nearest_makespan_s,
                v.delivered,
                v.nearest_delivered,
                v.score(reward)
            );
        }
        None => row.push_str(",,,,,,,"),
    }
    let _ = write!(row, ",{:.3},", s.wait_greedy_s);
    if let Some(v) = v {
        let _ = write!(row, "{:.3}", v.wait_s);
    }
    row
}

fn bar(done: usize, total: usize) -> String {
    let w = 20;
    let filled = (done * w).checked_div(total).unwrap_or(w).min(w);
    format!("[{}{}]", "#".repeat(filled), "-".repeat(w - filled))
}

/// Runs a training session as `opts` says.
pub fn run(opts: &TrainOptions) -> Result<TrainReport> {
    crate::policies::single_threaded_candle();
    if opts.scenarios.is_empty() {
        bail!("train: give at least one scenario file");
    }
    if opts.episode_tasks == 0 || opts.checkpoint_every == 0 || opts.train.batch == 0 {
        bail!("train: --episode-tasks, --checkpoint-every and --batch must be > 0");
    }
    opts.train.model.check().context("model config")?;
    let scenarios = opts
        .scenarios
        .iter()
        .map(|p| load_scenario(p, opts.episode_tasks))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let ckpt = opts.out.join("checkpoint.safetensors");
    let state_path = opts.out.join("state.json");
    let curve_path = opts.out.join("curve.csv");
    let best = opts.out.join("best.safetensors");
    let last = opts.out.join("attention.safetensors");
    let mut trainer = if opts.resume {
        let text = std::fs::read_to_string(&state_path)
            .with_context(|| format!("--resume: cannot read {}", state_path.display()))?;
        let state: TrainState = serde_json::from_str(&text)
            .with_context(|| format!("--resume: {}", state_path.display()))?;
        Trainer::resume(opts.train.clone(), &ckpt, state).context("--resume")?
    } else if let Some(init) = &opts.init {
        Trainer::warm_start(opts.train.clone(), init).context("--init")?
    } else {
        Trainer::new(opts.train.clone())?
    };
    std::fs::write(
        opts.out.join("train.json"),
        serde_json::to_string_pretty(opts)? + "\n",
    )?;
    let mut curve = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&curve_path)
        .with_context(|| format!("cannot open {}", curve_path.display()))?;
    if !opts.resume || curve.metadata()?.len() == 0 {
        writeln!(curve, "{CURVE_HEADER}")?;
    }
    let mut envs = make_envs(opts.env, &scenarios, opts.threads);
    let mut progress = Reporter::new(
        Display::choose(opts.quiet),
        "train",
        "steps",
        opts.train.steps as u64,
        trainer.state.step as u64,
    );
    progress.note(&format!(
        "[train] {} | {} | reward {:?} | {} tasks/episode | batch {} | steps {}..{}",
        envs[0].describe(),
        opts.scenarios
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" "),
        opts.train.reward,
        opts.episode_tasks,
        opts.train.batch,
        trainer.state.step + 1,
        opts.train.steps
    ));
    let session = Instant::now();
    let wall_before = trainer.state.wall_s;
    let mut nearest = Vec::new();
    let mut last_val: Option<Validation> = None;
    let save_state = |t: &Trainer| -> Result<()> {
        t.save(&ckpt)?;
        std::fs::write(&state_path, serde_json::to_string_pretty(&t.state)? + "\n")?;
        Ok(())
    };
    let validate_every = opts.train.validate_every;
    if trainer.state.step == 0 && validate_every > 0 {
        let v = trainer.validate(&mut envs, &mut nearest)?;
        let s = StepStats {
            distance_prior: trainer.distance_prior(),
            ..StepStats::default()
        };
        writeln!(curve, "{}", curve_row(&s, 0.0, Some(&v), opts.train.reward))?;
        progress.note(&format!(
            "[train] step 0 (initial): val TTD {:.1} s vs nearest {:.1} s, makespan {:.1} vs {:.1} s",
            v.ttd_s, v.nearest_ttd_s, v.makespan_s, v.nearest_makespan_s
        ));
        last_val = Some(v);
    }
    while trainer.state.step < opts.train.steps {
        let t0 = Instant::now();
        let stats = trainer.step(&mut envs)?;
        let step = trainer.state.step;
        let mut val = None;
        if validate_every > 0 && (step % validate_every == 0 || step == opts.train.steps) {
            let v = trainer.validate(&mut envs, &mut nearest)?;
            let score = v.score(opts.train.reward);
            if trainer.state.best_score.is_none_or(|b| score < b) {
                trainer.state.best_score = Some(score);
                trainer.state.best_step = step;
                trainer.save(&best)?;
            }
            val = Some(v);
        }
        trainer.state.wall_s = wall_before + session.elapsed().as_secs_f64();
        writeln!(
            curve,
            "{}",
            curve_row(
                &stats,
                trainer.state.wall_s,
                val.as_ref(),
                opts.train.reward
            )
        )?;
        curve.flush()?;
        if step % opts.checkpoint_every == 0 || step == opts.train.steps {
            save_state(&trainer)?;
        }
        let per_step = t0.elapsed().as_secs_f64();
        let validation = val.as_ref().map(|v| {
            format!(
                "val TTD {:.1} vs nearest {:.1} ({:+.1} %), makespan {:+.1} %, waited {:.1} s",
                v.ttd_s,
                v.nearest_ttd_s,
                100.0 * (v.ttd_s / v.nearest_ttd_s - 1.0),
                100.0 * (v.makespan_s / v.nearest_makespan_s - 1.0),
                v.wait_s
            )
        });
        if let Some(text) = &validation
            && progress.has_bar()
        {
            progress.note(&format!("[train] step {step}: {text}"));
        }
        let last_step = step == opts.train.steps;
        progress.update(last_step || validation.is_some(), || {
            let left = (opts.train.steps - step) as f64 * per_step;
            let figures = format!(
                "greedy TTD {:.1} s sample cost {:.1} | β {:.2}",
                stats.ttd_greedy_s, stats.cost_sample, stats.distance_prior
            );
            let mut line = format!(
                "[train] {} {step}/{} {per_step:.1} s/step eta {:.0} min | {figures}",
                bar(step, opts.train.steps),
                opts.train.steps,
                left / 60.0,
            );
            if let Some(text) = &validation {
                let _ = write!(line, " | {text}");
            }
            Status {
                position: step as u64,
                length: opts.train.steps as u64,
                message: format!("{per_step:.1} s/step · {figures}"),
                line,
            }
        });
        if val.is_some() {
            last_val = val;
        }
    }
    progress.finish();
    trainer.save(&last)?;
    save_state(&trainer)?;
    if !best.exists() {
        trainer.save(&best)?;
    }
    drop(curve);
    crate::plot::plot_or_warn(&curve_path);
    Ok(TrainReport {
        steps: trainer.state.step,
        wall_s: trainer.state.wall_s,
        last: last_val,
        best_score: trainer.state.best_score,
        best_step: trainer.state.best_step,
        weights: last,
        best_weights: best,
    })
}
