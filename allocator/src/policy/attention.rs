//! `attention`: the learned policy — the [`AttentionModel`] scores every open task and the robot
//! claims the best available one (greedy decoding). Weights and config are loaded from disk
//! (memory-mapped safetensors); nothing is downloaded.
//!
//! Guards: no available task → `None` without running the network; one available task → that
//! task; a network error (which would be a bug) falls back to the nearest available task, since
//! a robot must never stop because of its policy.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use candle_core::Device;

use super::{Policy, PolicyError, argmin_by_key};
use crate::model::{AttentionModel, Encoded, batch, encode};
use crate::observation::Observation;
use crate::rng::{SplitMix64, sample_index};

/// The weights shipped in the repository (`models/attention.safetensors`, config beside it).
pub fn default_weights() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/attention.safetensors")
}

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
    /// Greedy policy with the weights at `weights` (config at the same path with `.json`).
    pub fn load(weights: &Path) -> Result<Self, PolicyError> {
        let model = AttentionModel::load(weights).map_err(|message| PolicyError::Weights {
            path: weights.to_path_buf(),
            message,
        })?;
        Ok(Self::new(Arc::new(model), Decoding::Greedy))
    }

    /// A policy around an existing model.
    pub fn new(model: Arc<AttentionModel>, decoding: Decoding) -> Self {
        Self { model, decoding }
    }

    /// The network.
    pub fn model(&self) -> &Arc<AttentionModel> {
        &self.model
    }

    /// Index (into `enc.ids`) of the chosen task, `None` when none is available.
    pub fn pick(&mut self, enc: &Encoded) -> Option<usize> {
        let available: Vec<usize> = (0..enc.n_tasks()).filter(|&i| enc.available[i]).collect();
        match available.len() {
            0 => return None,
            1 if matches!(self.decoding, Decoding::Greedy) => return Some(available[0]),
            _ => {}
        }
        let logits = batch(&[enc], &Device::Cpu)
            .and_then(|b| self.model.forward(&b))
            .and_then(|l| l.squeeze(0)?.to_vec1::<f32>())
            .ok()?;
        match &mut self.decoding {
            Decoding::Greedy => available
                .iter()
                .copied()
                .filter(|&i| logits[i].is_finite())
                .min_by(|&a, &b| {
                    logits[b]
                        .total_cmp(&logits[a])
                        .then(enc.ids[a].cmp(&enc.ids[b]))
                }),
            Decoding::Sample(rng) => {
                let max = available
                    .iter()
                    .map(|&i| logits[i])
                    .fold(f32::NEG_INFINITY, f32::max);
                let w: Vec<f64> = (0..logits.len())
                    .map(|i| {
                        if enc.available[i] {
                            ((logits[i] - max) as f64).exp()
                        } else {
                            0.0
                        }
                    })
                    .collect();
                sample_index(rng, &w)
            }
        }
    }
}

impl Policy for Attention {
    fn name(&self) -> &'static str {
        "attention"
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        obs.available().next()?;
        let enc = encode(obs, self.model.config().distance_scale_m);
        match self.pick(&enc) {
            Some(i) => Some(enc.ids[i]),
            None => argmin_by_key(obs, |t| t.pickup_distance_m),
        }
    }
}
