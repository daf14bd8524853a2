//! The pointer decoder (Kool et al. 2019, Sec. 3.2, one step): a context query from the
//! pooled task embeddings and the decider's own embedding, one compatibility logit per task,
//! clipped by `C · tanh`, with masked (unavailable or padded) tasks at [`super::features::MASKED`].
//!
//! A learned scalar distance prior `−G · β · k` is added to each logit (β starts at 0, so a
//! fresh model is the uniform-ish random policy; the fixed gain `G` = [`PRIOR_GAIN`] makes one
//! optimiser step move it by a useful amount). It lets training find the greedy nearest-task
//! behaviour in a few dozen steps and spend the rest of its budget on what attention adds.
//! With [`AttentionConfig::lookahead_prior`] two more scalar priors join it, on the chaining
//! distance and on the decider's lateness behind the soonest other robot (the `lookahead`
//! policy's terms), so training can start from that stronger hand-made rule.

use candle_core::{D, Module, Result, Tensor};
use candle_nn::{Linear, VarBuilder, linear, linear_no_bias};

use super::AttentionConfig;
use super::features::ME_FEATURES;

/// Gain of the distance prior: logits per unit of scaled pickup distance `k` per unit of β.
pub const PRIOR_GAIN: f64 = 100.0;

/// Context query, task keys, clipped compatibility.
#[derive(Clone, Debug)]
pub(crate) struct PointerDecoder {
    me: Linear,
    context: Linear,
    key: Linear,
    distance_prior: Tensor,
    /// With [`AttentionConfig::lookahead_prior`]: the chaining and lateness priors.
    lookahead_prior: Option<(Tensor, Tensor)>,
    clip: f64,
    d: usize,
}

impl PointerDecoder {
    pub(crate) fn new(cfg: &AttentionConfig, vb: VarBuilder) -> Result<Self> {
        let d = cfg.d_model;
        Ok(Self {
            me: linear(ME_FEATURES, d, vb.pp("me"))?,
            context: linear(2 * d, d, vb.pp("context"))?,
            key: linear_no_bias(d, d, vb.pp("key"))?,
            distance_prior: vb.get_with_hints(1, "distance_prior", candle_nn::Init::Const(0.0))?,
            lookahead_prior: if cfg.lookahead_prior {
                Some((
                    vb.get_with_hints(1, "chain_prior", candle_nn::Init::Const(0.0))?,
                    vb.get_with_hints(1, "late_prior", candle_nn::Init::Const(0.0))?,
                ))
            } else {
                None
            },
            clip: cfg.tanh_clip as f64,
            d,
        })
    }

    /// `x [N, T, d]`, `valid [N, T]` (1 real, 0 padding), `me [N, ME]`, the prior inputs
    /// `pickup`, `chain`, `late` (each `[N, T]`), `choice_mask [N, T]` → logits `[N, T]`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn forward(
        &self,
        x: &Tensor,
        valid: &Tensor,
        me: &Tensor,
        pickup: &Tensor,
        chain: &Tensor,
        late: &Tensor,
        choice_mask: &Tensor,
    ) -> Result<Tensor> {
        let count = valid.sum_keepdim(1)?.clamp(1.0, f64::INFINITY)?;
        let pooled = x
            .broadcast_mul(&valid.unsqueeze(2)?)?
            .sum(1)?
            .broadcast_div(&count)?;
        let me = self.me.forward(me)?.relu()?;
        let q = self
            .context
            .forward(&Tensor::cat(&[&pooled, &me], D::Minus1)?)?;
        let k = self.key.forward(x)?;
        let u = (k.matmul(&q.unsqueeze(2)?)?.squeeze(2)? / (self.d as f64).sqrt())?;
        let logits = (u.tanh()? * self.clip)?;
        let mut prior = pickup.broadcast_mul(&(&self.distance_prior * PRIOR_GAIN)?)?;
        if let Some((chain_prior, late_prior)) = &self.lookahead_prior {
            prior = (prior + chain.broadcast_mul(&(chain_prior * PRIOR_GAIN)?)?)?;
            prior = (prior + late.broadcast_mul(&(late_prior * PRIOR_GAIN)?)?)?;
        }
        (logits - prior)? + choice_mask
    }
}
