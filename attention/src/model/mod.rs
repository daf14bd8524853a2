//! The learned attention policy's network: an encoder over the open tasks with context from the
//! robots the decider knows, and a pointer decoder with one logit per task (Kool, van Hoof,
//! Welling 2019, "Attention, Learn to Solve Routing Problems!", adapted to one decision of one
//! robot among many).
//!
//! ```text
//! tasks [N,T,9] ─ Linear ─┐            robots [N,R,4] ─ Linear ─┐ (+ a learned "nobody" slot)
//!                         ▼                                      ▼
//!            ┌ EncoderLayer × L ─────────────────────────────────────────┐
//!            │ self-attention over tasks, bias −s_h·|dest_i − origin_j|  │
//!            │ cross-attention tasks→robots, bias −s_h·(|p_r − o_t| + b_r)│
//!            │ feed-forward; residual + layer norm after each            │
//!            └───────────────────────────────────────────────────────────┘
//!                         ▼
//!  PointerDecoder: q = W[mean(tasks); me], logit_t = C·tanh(q·K h_t/√d) − β·k_t, masked
//!                  (+ wait slot: LSE(logits) + gate, where the decider may wait)
//! ```
//!
//! The layers are private structs with `new(cfg, vb)` and `forward`; only [`AttentionModel`]
//! is public. The same struct is built from a `VarMap` for training ([`AttentionModel::init`],
//! weights drawn from our own seeded RNG) and from memory-mapped safetensors for inference
//! ([`AttentionModel::load`]). Only ops with a backward are used (`ops::softmax`,
//! `ops::layer_norm_slow`, matmul, tanh), which `tests::every_variable_gets_a_finite_gradient`
//! guards.

mod attention;
mod config;
mod decoder;
mod encoder;
pub mod features;
mod wait_reach;

pub use config::AttentionConfig;
pub use features::{Batch, Encoded, batch, encode};
pub use wait_reach::WaitReach;

use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Module, Result, Tensor};
use candle_nn::{Linear, VarBuilder, VarMap, linear};

use crate::Error;
use allocator::rng::SplitMix64;
use decoder::PointerDecoder;
use encoder::{Context, EncoderLayer};
use features::{ROBOT_FEATURES, TASK_FEATURES};

/// The attention policy network.
#[derive(Clone, Debug)]
pub struct AttentionModel {
    cfg: AttentionConfig,
    task_embed: Linear,
    robot_embed: Linear,
    nobody: Tensor,
    layers: Vec<EncoderLayer>,
    decoder: PointerDecoder,
}

/// The shipped weights, `models/attention.safetensors`, built into the binary.
pub const SHIPPED_WEIGHTS: &[u8] = include_bytes!("../../../models/attention.safetensors");
/// The shipped model's config, `models/attention.json`, built into the binary.
pub const SHIPPED_CONFIG: &str = include_str!("../../../models/attention.json");

/// The index of the wait slot in a decision (see [`AttentionModel::choices`]).
pub const WAIT: usize = usize::MAX;

/// Refuses a weights file with a NaN or infinite value, naming the first such tensor (by name
/// order): such a network would give NaN scores and choose arbitrarily.
fn check_finite(weights: &Path) -> std::result::Result<(), Error> {
    let tensors =
        candle_core::safetensors::load(weights, &Device::Cpu).map_err(|source| Error::Weights {
            path: weights.to_path_buf(),
            source,
        })?;
    let mut names: Vec<&String> = tensors.keys().collect();
    names.sort();
    for name in names {
        let values = tensors[name]
            .to_dtype(DType::F32)
            .and_then(|t| t.flatten_all())
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(|source| Error::Weights {
                path: weights.to_path_buf(),
                source,
            })?;
        let bad = values.iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            return Err(Error::NonFinite {
                path: weights.to_path_buf(),
                tensor: name.clone(),
                values: bad,
            });
        }
    }
    Ok(())
}

/// The config file that belongs to a weights file: `NAME.json` beside `NAME.safetensors`.
pub fn config_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

/// Reads and checks the config beside `weights`; errors name the config file.
pub fn read_config(weights: &Path) -> std::result::Result<AttentionConfig, Error> {
    let path = config_path(weights);
    parse_config(&path, || std::fs::read_to_string(&path))
}

/// The config read by `read` (from the file at `path`, or built in), parsed and checked; errors
/// name `path`.
fn parse_config(
    path: &Path,
    read: impl FnOnce() -> std::io::Result<String>,
) -> std::result::Result<AttentionConfig, Error> {
    let text = read().map_err(|source| Error::ReadConfig {
        path: path.to_path_buf(),
        source,
    })?;
    let cfg: AttentionConfig =
        serde_json::from_str(&text).map_err(|source| Error::ParseConfig {
            path: path.to_path_buf(),
            source,
        })?;
    cfg.check().map_err(|e| in_file(e, path))?;
    Ok(cfg)
}

/// `e` (from [`AttentionConfig::check`]) naming the config file at `path`.
fn in_file(e: Error, path: &Path) -> Error {
    match e {
        Error::ConfigValue {
            path: None,
            field,
            message,
        } => Error::ConfigValue {
            path: Some(path.to_path_buf()),
            field,
            message,
        },
        e => e,
    }
}

impl AttentionModel {
    /// Builds the model's layers from `vb` (a `VarMap` for training, safetensors for inference).
    pub fn new(cfg: &AttentionConfig, vb: VarBuilder) -> Result<Self> {
        if let Err(e) = cfg.check() {
            candle_core::bail!("attention config: {e}");
        }
        let d = cfg.d_model;
        let layers = (0..cfg.layers)
            .map(|i| EncoderLayer::new(cfg, vb.pp(format!("layer{i}"))))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            cfg: cfg.clone(),
            task_embed: linear(TASK_FEATURES, d, vb.pp("task_embed"))?,
            robot_embed: linear(ROBOT_FEATURES, d, vb.pp("robot_embed"))?,
            nobody: vb.get_with_hints((1, 1, d), "nobody", candle_nn::Init::Const(0.0))?,
            layers,
            decoder: PointerDecoder::new(cfg, vb.pp("decoder"))?,
        })
    }

    /// A fresh trainable model: variables in a new `VarMap`, every weight matrix drawn from
    /// `U(−1/√fan_in, 1/√fan_in)` with our own RNG seeded by `seed`, biases 0, norms 1/0,
    /// geometric scales 1, distance prior 0.
    pub fn init(cfg: &AttentionConfig, seed: u64) -> Result<(VarMap, Self)> {
        let varmap = VarMap::new();
        let model = Self::new(
            cfg,
            VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu),
        )?;
        let mut rng = SplitMix64::new(seed);
        let data = varmap.data().lock().expect("varmap lock");
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        for name in names {
            let var = &data[name];
            let dims = var.dims().to_vec();
            let value = if name.ends_with(".weight") && dims.len() == 2 {
                let bound = 1.0 / (dims[1] as f64).sqrt();
                let v: Vec<f32> = (0..dims[0] * dims[1])
                    .map(|_| rng.uniform(-bound, bound) as f32)
                    .collect();
                Tensor::from_vec(v, (dims[0], dims[1]), &Device::Cpu)?
            } else if name.ends_with(".bias") {
                Tensor::zeros(dims.as_slice(), DType::F32, &Device::Cpu)?
            } else if name == "nobody" {
                let v: Vec<f32> = (0..var.elem_count())
                    .map(|_| rng.uniform(-0.1, 0.1) as f32)
                    .collect();
                Tensor::from_vec(v, dims.as_slice(), &Device::Cpu)?
            } else {
                continue; // constants set by their init hints
            };
            var.set(&value)?;
        }
        drop(data);
        Ok((varmap, model))
    }

    /// The shipped model (`models/attention.*`), from the bytes built into the binary, so a
    /// binary copied anywhere still has it. Errors ([`Error::Shipped`]) name the files it was
    /// built from.
    pub fn shipped() -> std::result::Result<Self, Error> {
        let shipped = |source| Error::Shipped {
            source: Box::new(source),
        };
        let cfg = parse_config(Path::new("models/attention.json"), || {
            Ok(SHIPPED_CONFIG.to_string())
        })
        .map_err(shipped)?;
        let weights = |source| {
            shipped(Error::Weights {
                path: PathBuf::from("models/attention.safetensors"),
                source,
            })
        };
        let vb = VarBuilder::from_slice_safetensors(SHIPPED_WEIGHTS, DType::F32, &Device::Cpu)
            .map_err(weights)?;
        Self::new(&cfg, vb).map_err(weights)
    }

    /// Loads `weights` (safetensors, memory-mapped, no autograd) and its config beside it.
    pub fn load(weights: &Path) -> std::result::Result<Self, Error> {
        let cfg = read_config(weights)?;
        let in_weights = |source| Error::Weights {
            path: weights.to_path_buf(),
            source,
        };
        // SAFETY: the file is mapped read-only; we never write it while mapped (a concurrent
        // writer would be a user error, as for any memory-mapped model file).
        let vb =
            unsafe { VarBuilder::from_mmaped_safetensors(&[weights], DType::F32, &Device::Cpu) }
                .map_err(in_weights)?;
        let model = Self::new(&cfg, vb).map_err(in_weights)?;
        check_finite(weights)?;
        Ok(model)
    }

    /// Saves the variables of `varmap` to `weights` and `cfg` to the config path beside it.
    pub fn save(varmap: &VarMap, cfg: &AttentionConfig, weights: &Path) -> std::io::Result<()> {
        if let Some(dir) = weights.parent() {
            std::fs::create_dir_all(dir)?;
        }
        varmap.save(weights).map_err(std::io::Error::other)?;
        let json = serde_json::to_string_pretty(cfg).map_err(std::io::Error::other)?;
        std::fs::write(config_path(weights), json + "\n")
    }

    /// The model's config.
    pub fn config(&self) -> &AttentionConfig {
        &self.cfg
    }

    /// Masked logits `[N, T]`: unavailable and padded tasks at [`features::MASKED`]; with
    /// [`AttentionConfig::wait_action`] `[N, T + 1]`, the wait slot last (masked where the
    /// decider may not wait).
    pub fn forward(&self, b: &Batch) -> Result<Tensor> {
        let (n, _, _) = b.tasks.dims3()?;
        let d = self.cfg.d_model;
        let nobody = self.nobody.broadcast_as((n, 1, d))?;
        let robots = if b.robots.dim(1)? == 0 {
            nobody.contiguous()?
        } else {
            Tensor::cat(&[&nobody, &self.robot_embed.forward(&b.robots)?], 1)?
        };
        let ctx = Context {
            robots: &robots,
            task_task: &b.task_task,
            task_key_mask: &b.task_key_mask,
            task_robot: &b.task_robot,
            robot_key_mask: &b.robot_key_mask,
        };
        let mut x = self.task_embed.forward(&b.tasks)?;
        for layer in &self.layers {
            x = layer.forward(&x, &ctx)?;
        }
        let log_robots = b.me.narrow(1, 2, 1)?.squeeze(1)?;
        self.decoder.forward(
            &x,
            &b.task_valid,
            &b.me,
            &b.pickup,
            &b.chain,
            &b.late,
            &b.choice_mask,
            &decoder::WaitInputs {
                mask: &b.wait_mask,
                wait_for: &b.wait_for,
                log_robots: &log_robots,
            },
        )
    }

    /// The choices open to the decider of `e`, with their logits from `row` (its row of a
    /// batch's logits): `(index into e.ids, logit)` of every available task with a finite logit,
    /// then `(`[`WAIT`]`, logit)` when the model has a wait slot and the decider may wait.
    pub fn choices(&self, e: &Encoded, row: &[f32]) -> Vec<(usize, f32)> {
        let mut out: Vec<(usize, f32)> = (0..e.n_tasks())
            .filter(|&i| e.available[i] && row.get(i).is_some_and(|l| l.is_finite()))
            .map(|i| (i, row[i]))
            .collect();
        if self.has_wait()
            && e.may_wait
            && !out.is_empty()
            && let Some(&l) = row.last().filter(|l| l.is_finite())
        {
            out.push((WAIT, l));
        }
        out
    }

    /// True when the logits have a wait slot after the tasks (column `T` of a batch whose
    /// widest observation has `T` tasks).
    pub fn has_wait(&self) -> bool {
        self.cfg.wait_action
    }

    /// Log-probabilities `[N, T]` (or `[N, T + 1]`) of each choice (masked ones ≈ −10⁴).
    pub fn log_probs(&self, b: &Batch) -> Result<Tensor> {
        candle_nn::ops::log_softmax(&self.forward(b)?, 1)
    }
}

#[cfg(test)]
mod tests;
