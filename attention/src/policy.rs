//! `attention`: the learned policy — the [`AttentionModel`] scores every open task and the robot
//! claims the best available one (greedy decoding). The shipped weights are built into the
//! binary ([`Attention::shipped`]); others are loaded from disk (memory-mapped safetensors).
//! Nothing is downloaded.
//!
//! With a wait slot ([`crate::model::AttentionConfig::wait_action`]) the network may also
//! choose to claim nothing this time, only where every available task has another robot that
//! would reach it sooner ([`Policy::may_wait`]); the robot then decides again on its next step.
//!
//! Guards: no available task → `None` without running the network; one available task and no
//! wait open → that task; a network error (which would be a bug) falls back to the nearest
//! available task, since a robot must never stop because of its policy.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use candle_core::Device;

use crate::model::{AttentionModel, Encoded, WAIT, batch, encode};
use allocator::observation::Observation;
use allocator::policy::argmin_by_key;
use allocator::rng::{SplitMix64, sample_index};
use allocator::{Policy, PolicyError};

/// How a task is picked from the network's distribution.
#[derive(Clone, Debug)]
pub enum Decoding {
    /// The most probable available task (ties: lowest task id). Deterministic.
    Greedy,
    /// A draw from the distribution, with the policy's own seeded RNG (training).
    Sample(SplitMix64),
}

/// The learned attention policy.
#[derive(Clone, Debug)]
pub struct Attention {
    model: Arc<AttentionModel>,
    decoding: Decoding,
}

impl Attention {
    /// Greedy policy with the weights at `weights` (config at the same path with `.json`). The
    /// error's message is the whole chain of the [`crate::Error`] (it names the file).
    pub fn load(weights: &Path) -> Result<Self, PolicyError> {
        let model = AttentionModel::load(weights).map_err(|e| PolicyError::Weights {
            path: weights.to_path_buf(),
            message: e.chain(),
        })?;
        Ok(Self::new(Arc::new(model), Decoding::Greedy))
    }

    /// Greedy policy with the shipped model, built into the binary
    /// ([`AttentionModel::shipped`]); parsed once per process and shared.
    pub fn shipped() -> Self {
        static SHIPPED: OnceLock<Arc<AttentionModel>> = OnceLock::new();
        let model = SHIPPED.get_or_init(|| {
            Arc::new(AttentionModel::shipped().expect("the built-in model loads (tested)"))
        });
        Self::new(Arc::clone(model), Decoding::Greedy)
    }

    /// A policy around an existing model.
    pub fn new(model: Arc<AttentionModel>, decoding: Decoding) -> Self {
        Self { model, decoding }
    }

    /// The network.
    pub fn model(&self) -> &Arc<AttentionModel> {
        &self.model
    }

    /// Index (into `enc.ids`) of the chosen task, [`WAIT`] to wait, `None` when none is
    /// available (or the network failed).
    pub fn pick(&mut self, enc: &Encoded) -> Option<usize> {
        let forced = enc.n_available() <= 1 && !(self.model.has_wait() && enc.may_wait);
        if forced && matches!(self.decoding, Decoding::Greedy) {
            return (0..enc.n_tasks()).find(|&i| enc.available[i]);
        }
        let logits = batch(&[enc], &Device::Cpu)
            .and_then(|b| self.model.forward(&b))
            .and_then(|l| l.squeeze(0)?.to_vec1::<f32>())
            .ok()?;
        decide(
            &self.model.choices(enc, &logits),
            &enc.ids,
            &mut self.decoding,
        )
    }
}

/// One decision among `choices` (`(index, logit)`, from [`AttentionModel::choices`]): greedy
/// takes the largest logit (ties: the lowest task id, a task before waiting); sampling draws
/// from the softmax of the logits. `None` when there is no choice.
pub fn decide(choices: &[(usize, f32)], ids: &[u32], decoding: &mut Decoding) -> Option<usize> {
    let id = |i: usize| if i == WAIT { u32::MAX } else { ids[i] };
    match decoding {
        Decoding::Greedy => choices
            .iter()
            .min_by(|a, b| b.1.total_cmp(&a.1).then(id(a.0).cmp(&id(b.0))))
            .map(|c| c.0),
        Decoding::Sample(rng) => {
            let max = choices
                .iter()
                .map(|c| c.1)
                .fold(f32::NEG_INFINITY, f32::max);
            let w: Vec<f64> = choices.iter().map(|c| ((c.1 - max) as f64).exp()).collect();
            sample_index(rng, &w).map(|j| choices[j].0)
        }
    }
}

impl Policy for Attention {
    fn name(&self) -> &'static str {
        "attention"
    }

    fn may_wait(&self) -> bool {
        self.model.has_wait()
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        obs.available().next()?;
        let cfg = self.model.config();
        let enc = encode(obs, cfg.distance_scale_m);
        match self.pick(&enc) {
            Some(WAIT) => None,
            Some(i) => Some(enc.ids[i]),
            None => argmin_by_key(obs, |t| t.pickup_distance_m),
        }
    }
}
