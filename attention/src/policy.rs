//! `attention`: the learned policy — the [`AttentionModel`] scores every open task and the robot
//! claims the best available one (greedy decoding). The shipped weights are built into the
//! binary ([`Attention::shipped`]); others are loaded from disk (memory-mapped safetensors).
//! Nothing is downloaded.
//!
//! With a wait slot ([`crate::model::AttentionConfig::wait_action`]) the network may also
//! choose to claim nothing this time, only where every available task has another robot that
//! would reach it sooner ([`Policy::may_wait`]); the robot then decides again on its next step.
//!
//! **Candidates.** With a wait slot, the robot runs the network only where it is a
//! *candidate*: among the [`CANDIDATES`] robots soonest at some available task
//! ([`Observation::among_soonest`], straight line plus busy time). Elsewhere it waits without
//! the network; that is a case where the network may wait anyway (others are sooner at every
//! available task), and the soonest robot at each task always decides, so no task is passed
//! by all. With 1000 robots and 64 open tasks a few dozen robots decide instead of every idle
//! one, and a far robot's answer costs a few straight lines.
//!
//! Guards: no available task → `None` without running the network; one available task and no
//! wait open → that task; a network error (which would be a bug) falls back to the nearest
//! available task, since a robot must never stop because of its policy.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use candle_core::Device;

use crate::model::{AttentionModel, Encoded, WAIT, batch, encode};
use allocator::observation::{Observation, RobotView, TaskView};
use allocator::policy::argmin_by_key;
use allocator::rng::{SplitMix64, sample_index};
use allocator::{Policy, PolicyError};

/// How many robots decide with the network at each available task: a robot with this many
/// others sooner at every available task waits without running it (module doc). With 8 the
/// paper's layouts keep their figures within the runs' spread (10 robots: all 40 episodes the
/// same; 100 robots: makespan −4 … +5 % over ten seeds; docs/allocation.md); with 1 or 2 the
/// 100-robot makespans grow by up to 19 %, since the soonest robot often goes for another task.
pub const CANDIDATES: usize = 8;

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
    /// Decisions that ran the network.
    network_runs: u64,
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
        Self {
            model,
            decoding,
            network_runs: 0,
        }
    }

    /// The network.
    pub fn model(&self) -> &Arc<AttentionModel> {
        &self.model
    }

    /// How many of this policy's decisions ran the network (the others were decided by the
    /// guards or the candidates' rule).
    pub fn network_runs(&self) -> u64 {
        self.network_runs
    }

    /// Index (into `enc.ids`) of the chosen task, [`WAIT`] to wait, `None` when none is
    /// available (or the network failed).
    pub fn pick(&mut self, enc: &Encoded) -> Option<usize> {
        let forced = enc.n_available() <= 1 && !(self.model.has_wait() && enc.may_wait);
        if forced && matches!(self.decoding, Decoding::Greedy) {
            return (0..enc.n_tasks()).find(|&i| enc.available[i]);
        }
        self.network_runs += 1;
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

    /// One pass of the network over the largest window (64 tasks) and 256 robots, spread over
    /// a 32 m square; not counted in [`Attention::network_runs`].
    fn warm_up(&mut self) {
        let mut rng = SplitMix64::new(1);
        let mut p = move || [rng.uniform(0.0, 32.0) as f32, rng.uniform(0.0, 32.0) as f32];
        let tasks: Vec<TaskView> = (0..64) // the largest window (`ipc_schema::MAX_OPEN_TASKS`)
            .map(|i| {
                let (origin, destination) = (p(), p());
                TaskView {
                    id: i as u32,
                    origin,
                    destination,
                    pickup_distance_m: 10.0,
                    length_m: 10.0,
                    claimed: false,
                }
            })
            .collect();
        let others: Vec<RobotView> = (1..256).map(|i| RobotView::idle(i, p())).collect();
        let obs = Observation {
            me: RobotView::idle(0, [16.0, 16.0]),
            max_speed: 1.0,
            time_s: 0.0,
            tasks: &tasks,
            others: &others,
            paths: None,
        };
        let enc = encode(&obs, self.model.config().distance_scale_m);
        let runs = self.network_runs;
        let _ = self.pick(&enc);
        self.network_runs = runs;
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        obs.available().next()?;
        if self.model.has_wait() && !obs.available().any(|t| obs.among_soonest(t, CANDIDATES)) {
            return None; // a candidate nowhere: wait, without the network
        }
        let cfg = self.model.config();
        let enc = encode(obs, cfg.distance_scale_m);
        match self.pick(&enc) {
            Some(WAIT) => None,
            Some(i) => Some(enc.ids[i]),
            None => argmin_by_key(obs, |t| t.pickup_distance_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(id: u32, x: f32) -> TaskView {
        TaskView {
            id,
            origin: [x, 0.0],
            destination: [x, 5.0],
            pickup_distance_m: 20.0,
            length_m: 5.0,
            claimed: false,
        }
    }

    /// `n` idle robots beside each origin, 1 m from it.
    fn crowd(tasks: &[TaskView], n: usize) -> Vec<RobotView> {
        let mut id = 10;
        let mut out = Vec::new();
        for t in tasks {
            for j in 0..n {
                id += 1;
                out.push(RobotView::idle(id, [t.origin[0] + 0.1 * j as f32, -1.0]));
            }
        }
        out
    }

    #[test]
    fn a_robot_that_is_no_candidate_anywhere_waits_and_a_candidate_gets_the_networks_pick() {
        let mut policy = Attention::shipped();
        assert!(policy.model().has_wait());
        // Two tasks 100 m apart, each crowd sooner at its own task only.
        let tasks = [task(1, 0.0), task(2, 100.0)];
        let me = [50.0, -20.0];
        // CANDIDATES robots sooner at both tasks: the decider waits.
        let others = crowd(&tasks, CANDIDATES);
        let o = Observation::for_test(0, me, 0.0, &tasks, &others);
        assert!(o.available().all(|t| !o.among_soonest(t, CANDIDATES)));
        assert_eq!(policy.choose(&o), None);
        // One fewer at task 2: a candidate there, and what it does is the network's own
        // decision on the same features.
        let mut fewer = others.clone();
        fewer.pop();
        let o = Observation::for_test(0, me, 0.0, &tasks, &fewer);
        assert!(!o.among_soonest(&tasks[0], CANDIDATES) && o.among_soonest(&tasks[1], CANDIDATES));
        let enc = encode(&o, policy.model().config().distance_scale_m);
        let expected = policy
            .pick(&enc)
            .and_then(|i| (i != WAIT).then(|| enc.ids[i]));
        assert_eq!(policy.choose(&o), expected);
        // The candidate's decision ran the network, as `pick` did for the expected answer; the
        // first decision did not.
        assert_eq!(policy.network_runs(), 2);
        // Without a wait slot nothing is gated: the network must claim.
        let nowait = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../models/attention-nowait.safetensors");
        let mut nowait = Attention::load(&nowait).unwrap();
        let o = Observation::for_test(0, me, 0.0, &tasks, &others);
        assert!(nowait.choose(&o).is_some());
    }
}
