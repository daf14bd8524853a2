//! The attention model's hyper-parameters, saved as JSON next to the weights.

use serde::{Deserialize, Serialize};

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
    /// later, where every available task has another robot that would reach it sooner (the
    /// condition of the `defer` rule, so the fleet cannot stall). Its logit is the log-sum-exp
    /// of the task logits plus a learned gate (`decoder` module). Configs written before this
    /// field existed load as `false`.
    #[serde(default)]
    pub wait_action: bool,
    /// Estimate how soon another robot could reach a task from where it will be free (its
    /// task's destination) instead of from where it is ([`crate::observation::Reach`]); this
    /// feeds the task→robot attention bias, the yielding prior and the wait slot's test.
    /// Configs written before this field existed load as `false`, and `false` is not written,
    /// so the configs of earlier models come out byte-identical.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub reach_from_free_at: bool,
    /// Estimate how soon a robot could reach a task along the static map's shortest path from
    /// where it is, for the decider and every other robot alike, instead of the straight line
    /// ([`crate::observation::Reach::AlongPath`]; the host supplies the distances). Feeds the
    /// same three terms as `reach_from_free_at`, with which it cannot be combined. Configs
    /// written before this field existed load as `false`, and `false` is not written.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub reach_along_path: bool,
    /// Open the wait slot only where the decider is outbid: a sequential auction among it and
    /// the robots it knows sells every available task to another robot before it wins one
    /// ([`crate::policy::outbid`]), instead of wherever each task alone has a sooner robot.
    /// Needs `wait_action`. Configs written before this field existed load as `false`, and
    /// `false` is not written.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub wait_if_outbid: bool,
}

impl AttentionConfig {
    /// The current config format.
    pub const VERSION: u32 = 1;

    /// The reach estimate the features use.
    pub fn reach(&self) -> crate::observation::Reach {
        if self.reach_along_path {
            crate::observation::Reach::AlongPath
        } else if self.reach_from_free_at {
            crate::observation::Reach::FromFreeAt
        } else {
            crate::observation::Reach::FromPosition
        }
    }

    /// The test that opens the wait slot.
    pub fn wait_test(&self) -> crate::model::WaitTest {
        if self.wait_if_outbid {
            crate::model::WaitTest::Outbid
        } else {
            crate::model::WaitTest::EveryTaskSooner
        }
    }

    /// Checks every field; the message names the field.
    pub fn check(&self) -> Result<(), String> {
        if self.version != Self::VERSION {
            return Err(format!(
                "version: expected {}, got {}",
                Self::VERSION,
                self.version
            ));
        }
        let positive = [
            ("d_model", self.d_model),
            ("heads", self.heads),
            ("layers", self.layers),
            ("ff_hidden", self.ff_hidden),
        ];
        for (k, v) in positive {
            if v == 0 {
                return Err(format!("{k}: must be > 0"));
            }
        }
        if !self.d_model.is_multiple_of(self.heads) {
            return Err(format!(
                "d_model: must be a multiple of heads ({}), got {}",
                self.heads, self.d_model
            ));
        }
        if !(self.tanh_clip.is_finite() && self.tanh_clip > 0.0) {
            return Err(format!("tanh_clip: must be > 0, got {}", self.tanh_clip));
        }
        if !(self.distance_scale_m.is_finite() && self.distance_scale_m > 0.0) {
            return Err(format!(
                "distance_scale_m: must be > 0, got {}",
                self.distance_scale_m
            ));
        }
        if self.reach_from_free_at && self.reach_along_path {
            return Err(
                "reach_along_path: cannot be combined with reach_from_free_at (choose one reach)"
                    .into(),
            );
        }
        if self.wait_if_outbid && !self.wait_action {
            return Err("wait_if_outbid: needs wait_action (a wait slot to open)".into());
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
            reach_from_free_at: false,
            reach_along_path: false,
            wait_if_outbid: false,
            wait_action: false,
        }
    }
}
