//! The attention model's hyper-parameters, saved as JSON next to the weights.

use serde::{Deserialize, Serialize};

use crate::Error;

/// Shape of an [`super::AttentionModel`]. Saved as `NAME.json` beside `NAME.safetensors`; a
/// weights file is only meaningful together with the config it was trained with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AttentionConfig {
    /// Format version of this config; must equal [`AttentionConfig::VERSION`].
    pub version: u32,
    /// Embedding width `d`; > 0 and a multiple of `heads`.
    pub d_model: usize,
    /// Attention heads per attention layer; > 0.
    pub heads: usize,
    /// Encoder layers (each: task self-attention, task→robot cross-attention, feed-forward); > 0.
    pub layers: usize,
    /// Hidden width of each feed-forward block; > 0.
    pub ff_hidden: usize,
    /// Pointer logits are `tanh_clip · tanh(u)` (Kool et al. 2019 use 10); > 0.
    pub tanh_clip: f32,
    /// Every distance feature is divided by this; metres, > 0 (about the map's size).
    pub distance_scale_m: f32,
    /// Two more learned priors in the decoder besides the distance prior: the chaining
    /// distance (task destination → nearest other origin) and the decider's lateness behind
    /// the soonest other robot, the two look-aheads of the `lookahead` policy. Configs written
    /// before this field existed load as `false`.
    #[serde(default)]
    pub lookahead_prior: bool,
    /// A "wait" slot after the tasks: the decider may claim nothing this time and decide again
    /// later, where every available task has another robot that would reach it sooner
    /// ([`allocator::Observation::someone_sooner`], so the fleet cannot stall). Its logit is the
    /// log-sum-exp of the task logits plus a learned gate (`decoder` module). Configs written
    /// before this field existed load as `false`.
    #[serde(default)]
    pub wait_action: bool,
}

impl AttentionConfig {
    /// The current config format.
    pub const VERSION: u32 = 1;

    /// Checks every field; the error ([`Error::ConfigValue`], no file) names the field.
    pub fn check(&self) -> Result<(), Error> {
        let bad = |field: &'static str, message: String| {
            Err(Error::ConfigValue {
                path: None,
                field,
                message,
            })
        };
        if self.version != Self::VERSION {
            return bad(
                "version",
                format!("expected {}, got {}", Self::VERSION, self.version),
            );
        }
        let positive = [
            ("d_model", self.d_model),
            ("heads", self.heads),
            ("layers", self.layers),
            ("ff_hidden", self.ff_hidden),
        ];
        for (k, v) in positive {
            if v == 0 {
                return bad(k, "must be > 0".into());
            }
        }
        if !self.d_model.is_multiple_of(self.heads) {
            return bad(
                "d_model",
                format!(
                    "must be a multiple of heads ({}), got {}",
                    self.heads, self.d_model
                ),
            );
        }
        if !(self.tanh_clip.is_finite() && self.tanh_clip > 0.0) {
            return bad("tanh_clip", format!("must be > 0, got {}", self.tanh_clip));
        }
        if !(self.distance_scale_m.is_finite() && self.distance_scale_m > 0.0) {
            return bad(
                "distance_scale_m",
                format!("must be > 0, got {}", self.distance_scale_m),
            );
        }
        Ok(())
    }
}

impl Default for AttentionConfig {
    fn default() -> Self {
        Self {
            version: Self::VERSION,
            d_model: 32,
            heads: 4,
            layers: 2,
            ff_hidden: 64,
            tanh_clip: 10.0,
            distance_scale_m: 32.0,
            lookahead_prior: false,
            wait_action: false,
        }
    }
}
