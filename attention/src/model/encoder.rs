//! One encoder layer over the open tasks: task self-attention (which tasks chain after which),
//! task→robot cross-attention (who else could serve each task, and how soon), a feed-forward
//! block; each a residual followed by layer normalisation (Kool et al. 2019 use batch norm; one
//! decision is a batch of one here, so layer norm).

use candle_core::{Module, Result, Tensor};
use candle_nn::{Linear, VarBuilder, linear};

use super::AttentionConfig;
use super::attention::MultiHeadAttention;

/// Layer normalisation over the last dimension, written with differentiable ops
/// (`ops::layer_norm_slow`): candle's fused `LayerNorm` has no backward.
#[derive(Clone, Debug)]
pub(crate) struct Norm {
    alpha: Tensor,
    beta: Tensor,
}

impl Norm {
    pub(crate) fn new(cfg: &AttentionConfig, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            alpha: vb.get_with_hints(cfg.d_model, "alpha", candle_nn::Init::Const(1.0))?,
            beta: vb.get_with_hints(cfg.d_model, "beta", candle_nn::Init::Const(0.0))?,
        })
    }

    pub(crate) fn forward(&self, x: &Tensor) -> Result<Tensor> {
        candle_nn::ops::layer_norm_slow(x, &self.alpha, &self.beta, 1e-5)
    }
}

/// `W₂ relu(W₁ x)`.
#[derive(Clone, Debug)]
pub(crate) struct FeedForward {
    l1: Linear,
    l2: Linear,
}

impl FeedForward {
    pub(crate) fn new(cfg: &AttentionConfig, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            l1: linear(cfg.d_model, cfg.ff_hidden, vb.pp("l1"))?,
            l2: linear(cfg.ff_hidden, cfg.d_model, vb.pp("l2"))?,
        })
    }

    pub(crate) fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.l2.forward(&self.l1.forward(x)?.relu()?)
    }
}

/// Self-attention, cross-attention to the robots, feed-forward.
#[derive(Clone, Debug)]
pub(crate) struct EncoderLayer {
    tasks: MultiHeadAttention,
    robots: MultiHeadAttention,
    ff: FeedForward,
    n1: Norm,
    n2: Norm,
    n3: Norm,
}

/// The per-batch inputs every encoder layer reads besides the task embeddings.
pub(crate) struct Context<'a> {
    /// `[N, R + 1, d]` robot embeddings (slot 0: nobody).
    pub robots: &'a Tensor,
    /// `[N, T, T]` task→task geometric distance.
    pub task_task: &'a Tensor,
    /// `[N, T]` additive key mask of the tasks.
    pub task_key_mask: &'a Tensor,
    /// `[N, T, R + 1]` task→robot geometric distance.
    pub task_robot: &'a Tensor,
    /// `[N, R + 1]` additive key mask of the robots.
    pub robot_key_mask: &'a Tensor,
}

impl EncoderLayer {
    pub(crate) fn new(cfg: &AttentionConfig, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            tasks: MultiHeadAttention::new(cfg, vb.pp("self_attn"))?,
            robots: MultiHeadAttention::new(cfg, vb.pp("cross_attn"))?,
            ff: FeedForward::new(cfg, vb.pp("ff"))?,
            n1: Norm::new(cfg, vb.pp("norm1"))?,
            n2: Norm::new(cfg, vb.pp("norm2"))?,
            n3: Norm::new(cfg, vb.pp("norm3"))?,
        })
    }

    /// `x [N, T, d]` → `[N, T, d]`.
    pub(crate) fn forward(&self, x: &Tensor, c: &Context) -> Result<Tensor> {
        let h = self
            .n1
            .forward(&(x + self.tasks.forward(x, x, c.task_task, c.task_key_mask)?)?)?;
        let h = self.n2.forward(
            &(&h + self
                .robots
                .forward(&h, c.robots, c.task_robot, c.robot_key_mask)?)?,
        )?;
        self.n3.forward(&(&h + self.ff.forward(&h)?)?)
    }
}
