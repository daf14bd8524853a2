//! Training the attention policy: REINFORCE with a greedy-rollout baseline (Kool et al. 2019,
//! Sec. 4; here the baseline is the *current* policy's greedy rollout on the same instance, the
//! self-critical form of Rennie et al. 2017).
//!
//! - [`Actor`] takes decisions for a whole batch of robots at once (nearest, greedy or sampled)
//!   and records what it sampled.
//! - [`Env`] plays one episode of an instance with an actor: the fast travel-time model
//!   ([`fastsim`]) here, or the full simulator (ORCA navigation), which lives above this crate
//!   and drives the actor through [`RecordingPolicy`].
//! - [`reinforce`] is the trainer: rollouts, the loss, gradient steps, checkpoints.

pub mod fastsim;
pub mod reinforce;
pub mod rollouts;

use std::sync::{Arc, Mutex};

use candle_core::Device;

use crate::Error;
use crate::model::{AttentionModel, Encoded, WAIT, batch, encode};
use crate::policy::{Decoding, decide};
use allocator::Policy;
use allocator::observation::Observation;
use allocator::rng::SplitMix64;

/// One sampled decision: what the robot saw, when, and which task (index into `enc.ids`) it
/// took.
#[derive(Clone, Debug)]
pub struct Step {
    /// The observation's features.
    pub enc: Encoded,
    /// The chosen task's index, or [`WAIT`].
    pub action: usize,
    /// Simulated time of the decision; seconds.
    pub time_s: f64,
}

/// Who decides.
#[derive(Clone, Debug)]
enum Decider {
    /// The `nearest` rule on the encoded `k` (the reference every result is compared with).
    Nearest,
    /// The network, greedy.
    Greedy(Arc<AttentionModel>),
    /// The network, sampled with our own RNG (always [`Decoding::Sample`]); decisions with a
    /// real choice are recorded.
    Sample(Arc<AttentionModel>, Decoding),
}

/// Takes decisions for batches of observations.
#[derive(Clone, Debug)]
pub struct Actor {
    decider: Decider,
    scale_m: f32,
    /// Decisions recorded while sampling (only those with at least two available tasks: a
    /// forced choice has log-probability 0 and no gradient).
    pub steps: Vec<Step>,
    /// Decisions taken (all modes).
    pub decisions: usize,
    /// Seconds robots waited by choice before claiming, summed (filled by the driver that
    /// knows the clock: [`RecordingPolicy`]).
    pub wait_s: f64,
}

impl Actor {
    /// The nearest-task rule; `scale_m` only scales features.
    pub fn nearest(scale_m: f32) -> Self {
        Self::with(Decider::Nearest, scale_m)
    }

    /// The network, greedy decoding.
    pub fn greedy(model: Arc<AttentionModel>) -> Self {
        let s = model.config().distance_scale_m;
        Self::with(Decider::Greedy(model), s)
    }

    /// The network, sampled from its distribution with an RNG seeded by `seed`.
    pub fn sampling(model: Arc<AttentionModel>, seed: u64) -> Self {
        let s = model.config().distance_scale_m;
        Self::with(
            Decider::Sample(model, Decoding::Sample(SplitMix64::new(seed))),
            s,
        )
    }

    fn with(decider: Decider, scale_m: f32) -> Self {
        Self {
            decider,
            scale_m,
            steps: Vec::new(),
            decisions: 0,
            wait_s: 0.0,
        }
    }

    /// The distance scale of the features this actor expects.
    pub fn scale_m(&self) -> f32 {
        self.scale_m
    }

    /// Features of `obs` as this actor encodes them.
    pub fn encode(&self, obs: &Observation) -> Encoded {
        encode(obs, self.scale_m)
    }

    /// One decision per observation, all taken at simulated time `time_s`: index into its
    /// `ids`, [`WAIT`] to claim nothing this time (only a network with a wait slot, where the
    /// decider may wait), `None` when nothing is available. All observations with a real
    /// choice go through the network in one batch.
    pub fn act(&mut self, encs: &[Encoded], time_s: f64) -> Vec<Option<usize>> {
        /// Marks an observation that needs the network (never a task index, and not [`WAIT`]).
        const UNDECIDED: usize = usize::MAX - 1;
        let can_wait = match &self.decider {
            Decider::Nearest => false,
            Decider::Greedy(m) | Decider::Sample(m, _) => m.has_wait(),
        };
        let mut out: Vec<Option<usize>> = encs
            .iter()
            .map(|e| {
                let mut avail = (0..e.n_tasks()).filter(|&i| e.available[i]);
                match (avail.next(), avail.next()) {
                    (None, _) => None,
                    (Some(i), None) if !(can_wait && e.may_wait) => Some(i),
                    _ => Some(UNDECIDED), // to be decided below
                }
            })
            .collect();
        self.decisions += out.iter().filter(|o| o.is_some()).count();
        let open: Vec<usize> = (0..encs.len())
            .filter(|&i| out[i] == Some(UNDECIDED))
            .collect();
        if open.is_empty() {
            return out;
        }
        let model = match &self.decider {
            Decider::Nearest => {
                for &i in &open {
                    out[i] = nearest_index(&encs[i]);
                }
                return out;
            }
            Decider::Greedy(m) | Decider::Sample(m, _) => Arc::clone(m),
        };
        let items: Vec<&Encoded> = open.iter().map(|&i| &encs[i]).collect();
        let logits = batch(&items, &Device::Cpu)
            .and_then(|b| model.forward(&b))
            .and_then(|l| l.to_vec2::<f32>());
        let Ok(logits) = logits else {
            for &i in &open {
                out[i] = nearest_index(&encs[i]);
            }
            return out;
        };
        for (row, &i) in open.iter().enumerate() {
            let e = &encs[i];
            let choices = model.choices(e, &logits[row]);
            let choice = match &mut self.decider {
                Decider::Nearest => unreachable!(),
                Decider::Greedy(_) => decide(&choices, &e.ids, &mut Decoding::Greedy),
                Decider::Sample(_, sampling) => {
                    let c = decide(&choices, &e.ids, sampling);
                    if let Some(a) = c {
                        self.steps.push(Step {
                            enc: e.clone(),
                            action: a,
                            time_s,
                        });
                    }
                    c
                }
            };
            out[i] = choice.or_else(|| nearest_index(e));
        }
        out
    }
}

/// The available task with the smallest encoded `k` (ties: lowest id).
fn nearest_index(e: &Encoded) -> Option<usize> {
    use crate::model::features::TASK_FEATURES;
    (0..e.n_tasks())
        .filter(|&i| e.available[i])
        .min_by(|&a, &b| {
            e.tasks[a * TASK_FEATURES]
                .total_cmp(&e.tasks[b * TASK_FEATURES])
                .then(e.ids[a].cmp(&e.ids[b]))
        })
}

/// What an episode produced; times in seconds of simulated time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeResult {
    /// Total travel delay: sum over tasks of pickup − claim.
    pub ttd_s: f64,
    /// Time of the last delivery (or the time the episode stopped, if not all were delivered).
    pub makespan_s: f64,
    /// Delivery time of every delivered task.
    pub deliveries_s: Vec<f64>,
    /// True when every task was delivered.
    pub completed: bool,
    /// Seconds robots waited by choice (the wait slot) before their next claim, summed.
    pub wait_s: f64,
}

/// Something that can play an episode of instance `instance` (a seed) with an actor.
pub trait Env: Send {
    /// Plays the instance to its end; a failure is an [`Error::Env`] ([`Error::env`]).
    fn play(&mut self, instance: u64, actor: &mut Actor) -> Result<EpisodeResult, Error>;
    /// A one-line description for logs.
    fn describe(&self) -> String;
}

/// A [`Policy`] that hands every decision to a shared [`Actor`] — how the full simulator,
/// which builds one policy per robot, is driven during training. Robots are stepped in a fixed
/// order, so the sampled stream is reproducible.
pub struct RecordingPolicy {
    actor: Arc<Mutex<Actor>>,
    /// When this robot began to wait by choice, if it is waiting.
    waiting_since: Option<f64>,
}

impl RecordingPolicy {
    /// A policy feeding `actor`.
    pub fn new(actor: Arc<Mutex<Actor>>) -> Self {
        Self {
            actor,
            waiting_since: None,
        }
    }
}

impl Policy for RecordingPolicy {
    fn name(&self) -> &'static str {
        "attention"
    }

    fn may_wait(&self) -> bool {
        true
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        obs.available().next()?;
        let mut actor = self.actor.lock().unwrap_or_else(|p| p.into_inner());
        let enc = actor.encode(obs);
        let i = actor.act(std::slice::from_ref(&enc), obs.time_s)[0]?;
        if i == WAIT {
            self.waiting_since.get_or_insert(obs.time_s);
            return None;
        }
        if let Some(since) = self.waiting_since.take() {
            actor.wait_s += (obs.time_s - since).max(0.0);
        }
        Some(enc.ids[i])
    }
}
