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

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use agent::brain::NavContext;
use agent::nav::{DistanceField, PlanningGrid};
use anyhow::{Context as _, Result, bail};
use attention::train::fastsim::{self, Instance, PathLengths};
use attention::train::reinforce::{
    Reward, StepStats, TrainConfig, TrainState, Trainer, Validation,
};
use attention::train::{Actor, Env, EpisodeResult, RecordingPolicy};
use scenario::{Overrides, Scenario};
use serde::{Deserialize, Serialize};

use crate::host::InProcess;
use crate::progress::{Display, Reporter, Status};
use world::referee::World;

/// Which environment plays the training episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvKind {
    /// Travel time = path length / speed (event-driven).
    Fast,
    /// The full simulator with ORCA navigation.
    Sim,
}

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

fn with_seed(s: &Scenario, seed: u64) -> Scenario {
    let mut s = s.clone();
    s.file.seed = seed;
    s
}

/// Path lengths of one instance from distance fields of its task origins.
struct Fields<'a> {
    grid: &'a PlanningGrid,
    tasks: &'a [([f32; 2], [f32; 2])],
    fields: std::collections::HashMap<usize, Option<DistanceField>>,
    lengths: std::collections::HashMap<usize, f32>,
}

impl PathLengths for Fields<'_> {
    fn to_origin(&mut self, task: usize, from: [f32; 2]) -> f32 {
        let origin = self.tasks[task].0;
        let grid = self.grid;
        match self
            .fields
            .entry(task)
            .or_insert_with(|| DistanceField::new(grid, origin))
        {
            Some(f) => f.distance_from(grid, from),
            None => f32::INFINITY,
        }
    }

    fn length(&mut self, task: usize) -> f32 {
        if let Some(&l) = self.lengths.get(&task) {
            return l;
        }
        let l = self.to_origin(task, self.tasks[task].1);
        self.lengths.insert(task, l);
        l
    }

    fn forget(&mut self, task: usize) {
        self.fields.remove(&task);
    }
}

/// The fast travel-time model over the layouts of `scenarios`.
pub struct FastEnv {
    scenarios: Vec<(Scenario, Arc<NavContext>)>,
}

/// Each scenario with its navigation context (planning grid and obstacles), built once.
fn with_nav(scenarios: &[Scenario]) -> Vec<(Scenario, Arc<NavContext>)> {
    scenarios
        .iter()
        .map(|s| {
            let nav = Arc::new(NavContext::new(&s.map, s.file.robots.radius_m));
            (s.clone(), nav)
        })
        .collect()
}

impl FastEnv {
    /// An environment playing instances of `scenarios`.
    pub fn new(scenarios: &[Scenario]) -> Self {
        Self {
            scenarios: with_nav(scenarios),
        }
    }

    /// The instance `instance` as the fast model sees it.
    pub fn instance(&self, instance: u64) -> Result<(Instance, Arc<NavContext>)> {
        let (s, nav) = &self.scenarios[(instance % self.scenarios.len() as u64) as usize];
        let world = World::new(&with_seed(s, instance))?;
        Ok((
            Instance {
                spawns: world.robots().iter().map(|r| r.spawn.into()).collect(),
                tasks: world
                    .book()
                    .records()
                    .iter()
                    .map(|r| (r.spec.origin.into(), r.spec.destination.into()))
                    .collect(),
                window: s.file.tasks.window,
                max_speed: s.file.robots.max_speed_mps,
            },
            Arc::clone(nav),
        ))
    }
}

impl Env for FastEnv {
    fn play(
        &mut self,
        instance: u64,
        actor: &mut Actor,
    ) -> Result<EpisodeResult, attention::Error> {
        let (inst, nav) = self
            .instance(instance)
            .map_err(|e| attention::Error::env(instance, e))?;
        let mut fields = Fields {
            grid: &nav.grid,
            tasks: &inst.tasks,
            fields: Default::default(),
            lengths: Default::default(),
        };
        Ok(fastsim::play(&inst, &mut fields, actor))
    }

    fn describe(&self) -> String {
        format!(
            "fast travel-time model over {} scenarios",
            self.scenarios.len()
        )
    }
}

/// The full simulator (ORCA navigation) over the layouts of `scenarios`.
pub struct SimEnv {
    scenarios: Vec<(Scenario, Arc<NavContext>)>,
}

impl SimEnv {
    /// An environment playing instances of `scenarios` in the full simulator.
    pub fn new(scenarios: &[Scenario]) -> Self {
        Self {
            scenarios: with_nav(scenarios),
        }
    }
}

impl Env for SimEnv {
    fn play(
        &mut self,
        instance: u64,
        actor: &mut Actor,
    ) -> Result<EpisodeResult, attention::Error> {
        let (s, nav) = &self.scenarios[(instance % self.scenarios.len() as u64) as usize];
        let scenario = with_seed(s, instance);
        let shared = Arc::new(Mutex::new(std::mem::replace(
            actor,
            Actor::nearest(actor.scale_m()),
        )));
        let mut episode = InProcess::new(&scenario, Some(Arc::clone(nav)), |_| {
            Ok::<_, anyhow::Error>(Box::new(RecordingPolicy::new(Arc::clone(&shared))) as _)
        })
        .map_err(|e| attention::Error::env(instance, e))?;
        while episode.running() {
            episode.tick();
        }
        let InProcess { world, brains, .. } = episode;
        drop(brains);
        *actor = Arc::try_unwrap(shared)
            .map_err(|_| attention::Error::env(instance, "actor still shared"))?
            .into_inner()
            .unwrap_or_else(|p| p.into_inner());
        let t = world.task_figures();
        Ok(EpisodeResult {
            ttd_s: t.ttd_s,
            makespan_s: t.makespan_s.unwrap_or(world.time_s()),
            deliveries_s: world
                .book()
                .records()
                .iter()
                .filter_map(|r| r.delivery_s)
                .collect(),
            completed: t.makespan_s.is_some(),
            wait_s: std::mem::take(&mut actor.wait_s),
        })
    }

    fn describe(&self) -> String {
        format!("full simulator over {} scenarios", self.scenarios.len())
    }
}

/// Builds `threads` environments of `kind` over `scenarios`.
pub fn make_envs(kind: EnvKind, scenarios: &[Scenario], threads: usize) -> Vec<Box<dyn Env>> {
    (0..threads.max(1))
        .map(|_| -> Box<dyn Env> {
            match kind {
                EnvKind::Fast => Box::new(FastEnv::new(scenarios)),
                EnvKind::Sim => Box::new(SimEnv::new(scenarios)),
            }
        })
        .collect()
}

/// candle runs single-threaded inside each of our rollout threads.
pub(crate) fn single_threaded_candle() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: called at the start of a command, before this process starts any thread.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    }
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
    single_threaded_candle();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_environments_play_a_nearest_episode_to_its_end() {
        let s = load_scenario(Path::new("scenarios/quick.toml"), 12).unwrap();
        for mut env in [
            Box::new(FastEnv::new(std::slice::from_ref(&s))) as Box<dyn Env>,
            Box::new(SimEnv::new(std::slice::from_ref(&s))),
        ] {
            let out = env.play(7, &mut Actor::nearest(32.0)).unwrap();
            assert!(out.completed, "{}: {out:?}", env.describe());
            assert_eq!(out.deliveries_s.len(), 12, "{}: {out:?}", env.describe());
            assert!(out.ttd_s > 0.0, "{}: {out:?}", env.describe());
            assert!(
                out.deliveries_s
                    .iter()
                    .all(|&d| d > 0.0 && d <= out.makespan_s),
                "{}: {out:?}",
                env.describe()
            );
            assert_eq!(out.wait_s, 0.0, "nearest never waits");
        }
    }
}
