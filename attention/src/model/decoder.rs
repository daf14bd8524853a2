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
//!
//! With [`AttentionConfig::wait_action`] one more logit follows the tasks', the wait slot:
//! `LSE(task logits) + g`, so that the probability of waiting is exactly `σ(g)` and the tasks
//! share the rest in their own proportions. The gate is
//! `g = G·κ·(D − w) + 10·b + q·u` with the reach `D = exp(ρ₀ + ρ₁ · ln(1 + n))`: wait while the
//! busy distance `w` the decider would wait for ([`super::features`]) is below a reach that
//! scales as a power of the number `n` of other robots, plus a learned bias and a learned
//! direction `u` of the context query `q`. `κ` starts at [`WAIT_GAIN_START`] (a soft gate, so
//! that sampled rollouts try both sides of the reach and training gets a signal), `ρ₀` and `ρ₁`
//! at [`WAIT_REACH_START`], `b` and `u` at 0. The slot is masked where the decider may not wait.

use candle_core::{D, Module, Result, Tensor};
use candle_nn::{Linear, VarBuilder, linear, linear_no_bias};

use super::AttentionConfig;
use super::features::ME_FEATURES;

/// Gain of the distance prior: logits per unit of scaled pickup distance `k` per unit of β.
pub const PRIOR_GAIN: f64 = 100.0;

/// Where the wait gate's reach `D = exp(ρ₀ + ρ₁ · ln(1 + n))` (scaled distance) starts:
/// 10 m of busy distance with 10 robots, 2 m with 100, at the default 32 m scale — the best
/// fixed waits of the hand-made rule on training seeds 101–110 of the paper's 10- and 100-robot
/// scenarios (docs/allocation.md, "The wait slot").
pub const WAIT_REACH_START: (f64, f64) = (0.446, -0.699);

/// Where the wait gate's gain `κ` starts: 0.1 × [`PRIOR_GAIN`], i.e. 0.1 logit per metre of busy
/// distance past the reach at the default 32 m scale.
pub const WAIT_GAIN_START: f64 = 0.1;

/// Logits per unit of the wait gate's bias variable.
const WAIT_BIAS_GAIN: f64 = 10.0;

/// The learned variables of the wait gate (module doc).
#[derive(Clone, Debug)]
struct WaitGate {
    gain: Tensor,
    reach: Tensor,
    reach_slope: Tensor,
    bias: Tensor,
    query: Tensor,
}

/// The wait slot's inputs, each `[N]`: mask (0 or masked), `w`, `ln(1 + n)`.
pub(crate) struct WaitInputs<'a> {
    pub(crate) mask: &'a Tensor,
    pub(crate) wait_for: &'a Tensor,
    pub(crate) log_robots: &'a Tensor,
}

/// Context query, task keys, clipped compatibility.
#[derive(Clone, Debug)]
pub(crate) struct PointerDecoder {
    me: Linear,
    context: Linear,
    key: Linear,
    distance_prior: Tensor,
    /// With [`AttentionConfig::lookahead_prior`]: the chaining and lateness priors.
    lookahead_prior: Option<(Tensor, Tensor)>,
    /// With [`AttentionConfig::wait_action`]: the wait gate.
    wait: Option<WaitGate>,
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
            wait: if cfg.wait_action {
                let scalar = |name, x| vb.get_with_hints(1, name, candle_nn::Init::Const(x));
                Some(WaitGate {
                    gain: scalar("wait_gain", WAIT_GAIN_START)?,
                    reach: scalar("wait_reach", WAIT_REACH_START.0)?,
                    reach_slope: scalar("wait_reach_slope", WAIT_REACH_START.1)?,
                    bias: vb.get_with_hints(1, "wait_bias", candle_nn::Init::Const(0.0))?,
                    query: vb.get_with_hints(d, "wait_query", candle_nn::Init::Const(0.0))?,
                })
            } else {
                None
            },
            clip: cfg.tanh_clip as f64,
            d,
        })
    }

    /// `x [N, T, d]`, `valid [N, T]` (1 real, 0 padding), `me [N, ME]`, the prior inputs
    /// `pickup`, `chain`, `late` (each `[N, T]`), `choice_mask [N, T]`, the wait slot's inputs →
    /// logits `[N, T]`, or `[N, T + 1]` with the wait slot last.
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
        wait: &WaitInputs,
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
        let logits = ((logits - prior)? + choice_mask)?;
        let Some(gate) = &self.wait else {
            return Ok(logits);
        };
        let reach = wait
            .log_robots
            .broadcast_mul(&gate.reach_slope)?
            .broadcast_add(&gate.reach)?
            .exp()?;
        let slack = (reach - wait.wait_for)?;
        let g = (slack
            .broadcast_mul(&(&gate.gain * PRIOR_GAIN)?)?
            .broadcast_add(&(&gate.bias * WAIT_BIAS_GAIN)?)?
            + q.matmul(&gate.query.unsqueeze(1)?)?.squeeze(1)?)?;
        let max = logits.max_keepdim(1)?.detach();
        let lse = (logits.broadcast_sub(&max)?.exp()?.sum_keepdim(1)?.log()? + max)?;
        let slot = (lse + (g + wait.mask)?.unsqueeze(1)?)?;
        Tensor::cat(&[&logits, &slot], 1)
    }
}
