//! REINFORCE with a greedy-rollout baseline.
//!
//! Per step, for each of `batch` training instances: one greedy rollout of the current policy
//! (the baseline `b`) and one sampled rollout (cost `c`). Every sampled decision `a` of that
//! episode gets the advantage `A = (b − c) / (|b| + 1)` (relative, so instances of any size weigh
//! alike), and the loss is `−Σ A · log π(a | s) / (number of decisions)`. Gradients are clipped
//! to a global norm and applied with AdamW.
//!
//! Costs (`--reward`): **coupled** is the episode's total travel delay, i.e. the sum of the
//! per-decision rewards `−Time(p_i, o_i)` (travel time from the claim to the pickup);
//! **decoupled** is minus the number of tasks delivered before a horizon (a fixed fraction of
//! the greedy rollout's makespan on the same instance): 1 per completed task, 0 otherwise.
//!
//! Expected result (checked on a small case by `tests::a_short_run_beats_the_random_policy`):
//! from the random initial policy (TTD 2–3× `nearest`'s), the greedy policy's cost falls within
//! a few dozen to a few hundred steps to the level of `nearest`. Measured on the paper's
//! 10-robot layouts (`docs/allocation.md`): 900 steps end 0.2–4.7 % below `nearest`'s TTD.

use std::sync::Arc;

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use super::rollouts::run_parallel;
use super::{Actor, Env, EpisodeResult, Step};
use crate::Error;
use crate::model::{AttentionConfig, AttentionModel, WAIT, batch};
use allocator::rng::SplitMix64;

/// What a training episode is scored by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// Total travel delay (sum of `Time(p_i, o_i)`), to minimise.
    Coupled,
    /// Tasks delivered before the horizon, to maximise.
    Decoupled,
}

/// Training parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Seed of initial weights, instance draws and sampling.
    pub seed: u64,
    /// Gradient steps; > 0.
    pub steps: usize,
    /// Training instances per step; > 0.
    pub batch: usize,
    /// AdamW learning rate; > 0.
    pub lr: f64,
    /// Global gradient-norm clip; > 0.
    pub max_grad_norm: f64,
    /// Decisions per forward/backward chunk (memory bound); > 0.
    pub chunk: usize,
    /// Reward.
    pub reward: Reward,
    /// Decoupled reward: the horizon as a fraction of the greedy makespan; in (0, 1].
    pub decoupled_horizon: f64,
    /// Coupled reward with a wait slot: seconds of cost per second a robot waits by choice
    /// before claiming (TTD alone would pay a robot to wait for ever); >= 0.
    pub wait_cost: f64,
    /// Validation every this many steps (0: never).
    pub validate_every: usize,
    /// Validation instances.
    pub validate_instances: usize,
    /// The network's shape.
    pub model: AttentionConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            steps: 200,
            batch: 8,
            lr: 1e-3,
            max_grad_norm: 1.0,
            chunk: 256,
            reward: Reward::Coupled,
            decoupled_horizon: 0.5,
            wait_cost: 1.0,
            validate_every: 10,
            validate_instances: 8,
            model: AttentionConfig::default(),
        }
    }
}

/// Training instances are seeds with the top bit set; evaluation uses small seeds, so the two
/// never meet. Validation instances use the second-highest bit.
pub const TRAIN_SEED_BIT: u64 = 1 << 63;
/// See [`TRAIN_SEED_BIT`].
pub const VALIDATE_SEED_BIT: u64 = 1 << 62;

/// One step's figures (one row of the learning curve).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepStats {
    /// Step number, from 1.
    pub step: usize,
    /// Mean cost of the sampled rollouts.
    pub cost_sample: f64,
    /// Mean cost of the greedy rollouts.
    pub cost_greedy: f64,
    /// Mean TTD of the greedy rollouts; seconds.
    pub ttd_greedy_s: f64,
    /// Mean makespan of the greedy rollouts; seconds.
    pub makespan_greedy_s: f64,
    /// Mean advantage.
    pub advantage: f64,
    /// Loss value.
    pub loss: f64,
    /// Gradient norm before clipping.
    pub grad_norm: f64,
    /// Sampled decisions with a real choice.
    pub decisions: usize,
    /// Learned distance prior β.
    pub distance_prior: f64,
    /// Mean seconds the greedy rollouts' robots waited by choice.
    pub wait_greedy_s: f64,
}

/// Validation figures: greedy policy vs `nearest` on fixed instances.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// Mean TTD of the policy; seconds.
    pub ttd_s: f64,
    /// Mean TTD of nearest; seconds.
    pub nearest_ttd_s: f64,
    /// Mean makespan of the policy; seconds.
    pub makespan_s: f64,
    /// Mean makespan of nearest; seconds.
    pub nearest_makespan_s: f64,
    /// Mean delivered-before-horizon count of the policy (decoupled score).
    pub delivered: f64,
    /// Mean delivered-before-horizon of nearest.
    pub nearest_delivered: f64,
    /// Mean seconds the policy's robots waited by choice (a model with a wait slot).
    pub wait_s: f64,
    /// The coupled reward's cost per second waited ([`TrainConfig::wait_cost`]).
    pub wait_cost: f64,
}

impl Validation {
    /// The number training minimises, comparable across steps (lower is better).
    pub fn score(&self, reward: Reward) -> f64 {
        match reward {
            Reward::Coupled => {
                (self.ttd_s + self.wait_cost * self.wait_s) / self.nearest_ttd_s.max(1e-9)
            }
            Reward::Decoupled => -self.delivered / self.nearest_delivered.max(1e-9),
        }
    }
}

/// What a trainer saves to resume.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Steps done.
    pub step: usize,
    /// The RNG's state, as a fresh generator seeded with this value at the next step.
    pub rng_seed: u64,
    /// Wall-clock seconds spent so far (over all resumed sessions).
    pub wall_s: f64,
    /// Best validation score so far (lower is better).
    pub best_score: Option<f64>,
    /// Step of the best validation score.
    pub best_step: usize,
}

/// REINFORCE trainer.
pub struct Trainer {
    /// Parameters.
    pub cfg: TrainConfig,
    varmap: VarMap,
    vars: Vec<(String, Var)>,
    opt: AdamW,
    /// Progress, saved in checkpoints.
    pub state: TrainState,
}

fn cost(reward: Reward, o: &EpisodeResult, horizon_s: f64, wait_cost: f64) -> f64 {
    match reward {
        Reward::Coupled => o.ttd_s + wait_cost * o.wait_s,
        Reward::Decoupled => -(o.deliveries_s.iter().filter(|&&d| d <= horizon_s).count() as f64),
    }
}

impl Trainer {
    /// A fresh trainer with weights drawn from `cfg.seed`.
    pub fn new(cfg: TrainConfig) -> Result<Self, Error> {
        let (varmap, _) = AttentionModel::init(&cfg.model, cfg.seed).map_err(init_error)?;
        let rng_seed = SplitMix64::new(cfg.seed).fork(7).next_u64();
        Self::from_varmap(
            cfg,
            varmap,
            TrainState {
                rng_seed,
                ..TrainState::default()
            },
        )
        .map_err(init_error)
    }

    /// A trainer that goes on from the weights in `weights` and the saved `state`.
    pub fn resume(
        cfg: TrainConfig,
        weights: &std::path::Path,
        state: TrainState,
    ) -> Result<Self, Error> {
        let (mut varmap, _) = AttentionModel::init(&cfg.model, cfg.seed).map_err(init_error)?;
        varmap.load(weights).map_err(|source| Error::Weights {
            path: weights.to_path_buf(),
            source,
        })?;
        Self::from_varmap(cfg, varmap, state).map_err(init_error)
    }

    /// A fresh trainer (state from `cfg.seed`) whose variables start from `weights` where the
    /// file has them: fine-tuning. A model with [`AttentionConfig::lookahead_prior`] started
    /// from weights without it gets its chaining and lateness priors at
    /// (`CHAIN_WEIGHT`, `YIELD_WEIGHT`) × the loaded distance prior, i.e. the loaded policy plus
    /// the `lookahead` rule's terms in its own proportions.
    pub fn warm_start(cfg: TrainConfig, weights: &std::path::Path) -> Result<Self, Error> {
        let trainer = Self::new(cfg)?;
        trainer
            .start_from(weights)
            .map_err(|source| Error::Weights {
                path: weights.to_path_buf(),
                source,
            })?;
        Ok(trainer)
    }

    /// [`Trainer::warm_start`]'s loading of `weights` into the variables.
    fn start_from(&self, weights: &std::path::Path) -> candle_core::Result<()> {
        let loaded = candle_core::safetensors::load(weights, &candle_core::Device::Cpu)?;
        let data = self.varmap.data().lock().expect("varmap lock");
        for (name, var) in data.iter() {
            if let Some(t) = loaded.get(name) {
                var.set(t)?;
            }
        }
        let beta = loaded
            .get("decoder.distance_prior")
            .map(|t| t.to_vec1::<f32>())
            .transpose()?
            .and_then(|v| v.first().copied())
            .unwrap_or(0.0);
        let starts = [
            (
                "decoder.chain_prior",
                allocator::policy::lookahead::CHAIN_WEIGHT,
            ),
            (
                "decoder.late_prior",
                allocator::policy::lookahead::YIELD_WEIGHT,
            ),
        ];
        for (name, weight) in starts {
            if let (Some(var), false) = (data.get(name), loaded.contains_key(name)) {
                var.set(&candle_core::Tensor::new(
                    &[beta * weight],
                    &candle_core::Device::Cpu,
                )?)?;
            }
        }
        drop(data);
        Ok(())
    }

    fn from_varmap(
        cfg: TrainConfig,
        varmap: VarMap,
        state: TrainState,
    ) -> candle_core::Result<Self> {
        let mut vars: Vec<(String, Var)> = varmap
            .data()
            .lock()
            .expect("varmap lock")
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let opt = AdamW::new(
            vars.iter().map(|(_, v)| v.clone()).collect(),
            ParamsAdamW {
                lr: cfg.lr,
                weight_decay: 0.0,
                ..ParamsAdamW::default()
            },
        )?;
        Ok(Self {
            cfg,
            varmap,
            vars,
            opt,
            state,
        })
    }

    /// The trainable variables, by name.
    pub fn vars(&self) -> &[(String, Var)] {
        &self.vars
    }

    /// The variables as a `VarMap` (for saving).
    pub fn varmap(&self) -> &VarMap {
        &self.varmap
    }

    /// A detached copy of the current network for rollouts (no autograd graph is built).
    pub fn snapshot(&self) -> candle_core::Result<Arc<AttentionModel>> {
        let tensors = self
            .vars
            .iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().detach()))
            .collect();
        let vb = VarBuilder::from_tensors(tensors, DType::F32, &Device::Cpu);
        Ok(Arc::new(AttentionModel::new(&self.cfg.model, vb)?))
    }

    /// Saves the current weights (and config beside them).
    pub fn save(&self, weights: &std::path::Path) -> std::io::Result<()> {
        AttentionModel::save(&self.varmap, &self.cfg.model, weights)
    }

    /// Greedy policy vs nearest on the fixed validation instances. `nearest` caches nearest's
    /// outcomes across calls (they never change).
    pub fn validate(
        &self,
        envs: &mut [Box<dyn Env>],
        nearest: &mut Vec<EpisodeResult>,
    ) -> Result<Validation, Error> {
        let model = self.snapshot().map_err(snapshot_error)?;
        let instances: Vec<u64> = (0..self.cfg.validate_instances as u64)
            .map(|i| VALIDATE_SEED_BIT | (self.cfg.seed << 20) | i)
            .collect();
        if nearest.len() != instances.len() {
            let scale = self.cfg.model.distance_scale_m;
            *nearest = run_parallel(envs, &instances, |_, _| Actor::nearest(scale))?
                .into_iter()
                .map(|(o, _)| o)
                .collect();
        }
        let mine = run_parallel(envs, &instances, |_, _| Actor::greedy(Arc::clone(&model)))?;
        let n = instances.len().max(1) as f64;
        let mut v = Validation {
            wait_cost: self.cfg.wait_cost,
            ..Validation::default()
        };
        for ((o, _), near) in mine.iter().zip(nearest.iter()) {
            let h = self.cfg.decoupled_horizon * near.makespan_s;
            v.ttd_s += o.ttd_s / n;
            v.nearest_ttd_s += near.ttd_s / n;
            v.makespan_s += o.makespan_s / n;
            v.nearest_makespan_s += near.makespan_s / n;
            v.wait_s += o.wait_s / n;
            v.delivered += -cost(Reward::Decoupled, o, h, 0.0) / n;
            v.nearest_delivered += -cost(Reward::Decoupled, near, h, 0.0) / n;
        }
        Ok(v)
    }

    /// One gradient step on `cfg.batch` fresh instances, rollouts spread over `envs` (one
    /// thread each).
    pub fn step(&mut self, envs: &mut [Box<dyn Env>]) -> Result<StepStats, Error> {
        let mut rng = SplitMix64::new(self.state.rng_seed);
        let instances: Vec<u64> = (0..self.cfg.batch)
            .map(|_| TRAIN_SEED_BIT | (rng.next_u64() >> 1))
            .collect();
        let sample_seeds: Vec<u64> = (0..self.cfg.batch).map(|_| rng.next_u64()).collect();
        self.state.rng_seed = rng.next_u64();
        let model = self.snapshot().map_err(snapshot_error)?;
        let greedy = run_parallel(envs, &instances, |_, _| Actor::greedy(Arc::clone(&model)))?;
        let sampled = run_parallel(envs, &instances, |i, _| {
            Actor::sampling(Arc::clone(&model), sample_seeds[i])
        })?;
        let n = instances.len() as f64;
        let mut stats = StepStats {
            step: self.state.step + 1,
            ..StepStats::default()
        };
        let mut weighted: Vec<(Step, f64)> = Vec::new();
        for ((g, _), (s, actor)) in greedy.iter().zip(sampled) {
            let h = self.cfg.decoupled_horizon * g.makespan_s;
            let b = cost(self.cfg.reward, g, h, self.cfg.wait_cost);
            let c = cost(self.cfg.reward, &s, h, self.cfg.wait_cost);
            let adv = (b - c) / (b.abs() + 1.0);
            stats.cost_greedy += b / n;
            stats.cost_sample += c / n;
            stats.ttd_greedy_s += g.ttd_s / n;
            stats.wait_greedy_s += g.wait_s / n;
            stats.makespan_greedy_s += g.makespan_s / n;
            stats.advantage += adv / n;
            weighted.extend(actor.steps.into_iter().map(|st| (st, adv)));
        }
        stats.decisions = weighted.len();
        if !weighted.is_empty() {
            let (loss, norm) = self
                .gradient_step(&weighted)
                .map_err(|source| Error::Network {
                    what: "gradient step",
                    source,
                })?;
            stats.loss = loss;
            stats.grad_norm = norm;
        }
        stats.distance_prior = self.distance_prior();
        self.state.step += 1;
        Ok(stats)
    }

    /// The learned distance prior β of the decoder.
    pub fn distance_prior(&self) -> f64 {
        self.vars
            .iter()
            .find(|(k, _)| k == "decoder.distance_prior")
            .and_then(|(_, v)| v.as_tensor().to_vec1::<f32>().ok())
            .map_or(0.0, |v| v[0] as f64)
    }

    /// Loss `−Σ w · log π(a)` / |decisions| over `weighted`, in chunks; returns the loss and the
    /// gradient norm before clipping.
    fn gradient_step(&mut self, weighted: &[(Step, f64)]) -> candle_core::Result<(f64, f64)> {
        let model = AttentionModel::new(
            &self.cfg.model,
            VarBuilder::from_varmap(&self.varmap, DType::F32, &Device::Cpu),
        )?;
        let total = weighted.len() as f64;
        let mut sums: Vec<Option<Tensor>> = vec![None; self.vars.len()];
        let mut loss_sum = 0.0;
        for chunk in weighted.chunks(self.cfg.chunk.max(1)) {
            let encs: Vec<&_> = chunk.iter().map(|(s, _)| &s.enc).collect();
            let b = batch(&encs, &Device::Cpu)?;
            let logp = model.log_probs(&b)?;
            let wait_column = b.tasks.dim(1)?;
            let actions: Vec<u32> = chunk
                .iter()
                .map(|(s, _)| {
                    if s.action == WAIT {
                        wait_column as u32
                    } else {
                        s.action as u32
                    }
                })
                .collect();
            let actions = Tensor::from_vec(actions, (chunk.len(), 1), &Device::Cpu)?;
            let chosen = logp.gather(&actions, 1)?.squeeze(1)?;
            let w: Vec<f32> = chunk.iter().map(|(_, a)| (-a / total) as f32).collect();
            let w = Tensor::from_vec(w, chunk.len(), &Device::Cpu)?;
            let loss = (chosen * w)?.sum_all()?;
            loss_sum += loss.to_scalar::<f32>()? as f64;
            let grads = loss.backward()?;
            for (slot, (_, var)) in sums.iter_mut().zip(&self.vars) {
                if let Some(g) = grads.get(var.as_tensor()) {
                    *slot = Some(match slot.take() {
                        Some(s) => (s + g)?,
                        None => g.clone(),
                    });
                }
            }
        }
        let mut sq = 0.0f64;
        for g in sums.iter().flatten() {
            sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
        }
        let norm = sq.sqrt();
        let scale = if norm > self.cfg.max_grad_norm && norm.is_finite() {
            self.cfg.max_grad_norm / norm
        } else {
            1.0
        };
        if !norm.is_finite() {
            candle_core::bail!("non-finite gradient norm {norm}");
        }
        let mut store = candle_core::backprop::GradStore::default();
        for (g, (_, var)) in sums.into_iter().zip(&self.vars) {
            if let Some(g) = g {
                store.insert(var.as_tensor(), (g * scale)?);
            }
        }
        self.opt.step(&store)?;
        Ok((loss_sum, norm))
    }
}

/// A candle failure while making a trainer's network.
fn init_error(source: candle_core::Error) -> Error {
    Error::Network {
        what: "cannot initialise the network",
        source,
    }
}

/// A candle failure while copying the network for rollouts.
fn snapshot_error(source: candle_core::Error) -> Error {
    Error::Network {
        what: "cannot copy the network for the rollouts",
        source,
    }
}

#[cfg(test)]
mod tests;
