use super::*;
use crate::train::fastsim::{Instance, PathLengths, play};

/// Straight-line path lengths: an empty square.
struct Open<'a>(&'a Instance);

impl PathLengths for Open<'_> {
    fn to_origin(&mut self, task: usize, from: [f32; 2]) -> f32 {
        let o = self.0.tasks[task].0;
        ((o[0] - from[0]).powi(2) + (o[1] - from[1]).powi(2)).sqrt()
    }
    fn length(&mut self, task: usize) -> f32 {
        let (o, d) = self.0.tasks[task];
        ((o[0] - d[0]).powi(2) + (o[1] - d[1]).powi(2)).sqrt()
    }
}

/// 3 robots, 12 tasks drawn uniformly in a 20 m square, window 4.
struct Small;

impl Env for Small {
    fn play(&mut self, instance: u64, actor: &mut Actor) -> Result<Outcome, String> {
        let mut r = SplitMix64::new(instance);
        let mut p = || [r.uniform(0.0, 20.0) as f32, r.uniform(0.0, 20.0) as f32];
        let inst = Instance {
            spawns: (0..3).map(|_| p()).collect(),
            tasks: (0..12).map(|_| (p(), p())).collect(),
            window: 4,
            max_speed: 1.0,
        };
        Ok(play(&inst, &mut Open(&inst), actor))
    }
    fn describe(&self) -> String {
        "small".into()
    }
}

fn envs() -> Vec<Box<dyn Env>> {
    vec![Box::new(Small), Box::new(Small)]
}

/// 40 steps of a small model from random weights on [`Small`] (credit by window when
/// `credit_horizon_s` is set); asserts they close most of the gap to `nearest` and returns
/// the trainer.
fn short_run_beats_the_random_policy(credit_horizon_s: Option<f64>) -> Trainer {
    let cfg = TrainConfig {
        seed: 3,
        steps: 40,
        batch: 16,
        lr: 3e-3,
        validate_instances: 32,
        credit_horizon_s,
        model: AttentionConfig {
            d_model: 16,
            heads: 2,
            layers: 1,
            ff_hidden: 32,
            ..AttentionConfig::default()
        },
        ..TrainConfig::default()
    };
    let mut t = Trainer::new(cfg).unwrap();
    let mut envs = envs();
    let mut nearest = Vec::new();
    let before = t.validate(&mut envs, &mut nearest).unwrap();
    for _ in 0..t.cfg.steps {
        let s = t.step(&mut envs).unwrap();
        assert!(s.loss.is_finite() && s.grad_norm.is_finite(), "{s:?}");
    }
    let after = t.validate(&mut envs, &mut nearest).unwrap();
    // The random initial policy is far worse than nearest; 40 steps must close most of the gap.
    assert!(
        after.ttd_s < 0.8 * before.ttd_s,
        "before {before:?} after {after:?}"
    );
    assert!(
        after.ttd_s < 1.25 * after.nearest_ttd_s,
        "before {before:?} after {after:?}"
    );
    t
}

#[test]
fn a_short_run_beats_the_random_policy() {
    let t = short_run_beats_the_random_policy(None);
    assert!(t.distance_prior() > 0.0, "β = {}", t.distance_prior());
}

#[test]
fn same_seed_same_training() {
    let cfg = TrainConfig {
        seed: 5,
        batch: 4,
        model: AttentionConfig {
            d_model: 8,
            heads: 2,
            layers: 1,
            ff_hidden: 8,
            ..AttentionConfig::default()
        },
        ..TrainConfig::default()
    };
    let mut a = Trainer::new(cfg.clone()).unwrap();
    let mut b = Trainer::new(cfg).unwrap();
    for _ in 0..3 {
        let sa = a.step(&mut envs()).unwrap();
        let sb = b.step(&mut envs()).unwrap();
        assert_eq!(sa, sb);
    }
}

#[test]
fn checkpoint_and_resume_continue_the_same_run() {
    let cfg = TrainConfig {
        seed: 9,
        batch: 4,
        model: AttentionConfig {
            d_model: 8,
            heads: 2,
            layers: 1,
            ff_hidden: 8,
            ..AttentionConfig::default()
        },
        ..TrainConfig::default()
    };
    let dir = std::env::temp_dir().join(format!("dcmrta-resume-{}", std::process::id()));
    let path = dir.join("ckpt.safetensors");
    let mut a = Trainer::new(cfg.clone()).unwrap();
    a.step(&mut envs()).unwrap();
    a.save(&path).unwrap();
    let mut b = Trainer::resume(cfg, &path, a.state.clone()).unwrap();
    // Same weights and RNG: the next rollouts agree (AdamW moments restart, so only the
    // rollouts of the step, not its update, are compared).
    let sa = a.step(&mut envs()).unwrap();
    let sb = b.step(&mut envs()).unwrap();
    assert_eq!(sa.cost_greedy, sb.cost_greedy);
    assert_eq!(sa.cost_sample, sb.cost_sample);
    let loaded = AttentionModel::load(&path).unwrap();
    assert_eq!(loaded.config(), &a.cfg.model);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_wait_cost_steers_the_wait_gate() {
    // The same run twice but for the price of waiting: free (the travel delay alone, which
    // waiting lowers once the fleet acts like `nearest`) or 20 s per second waited. The gate's
    // bias must end higher in the first.
    let bias_after = |wait_cost: f64| {
        let cfg = TrainConfig {
            seed: 5,
            steps: 20,
            batch: 16,
            lr: 3e-3,
            wait_cost,
            model: AttentionConfig {
                d_model: 16,
                heads: 2,
                layers: 1,
                ff_hidden: 32,
                wait_action: true,
                ..AttentionConfig::default()
            },
            ..TrainConfig::default()
        };
        let mut t = Trainer::new(cfg).unwrap();
        {
            // Start near `nearest`, where the robot waited for does take the task, with a
            // gate of bias alone (κ = 0): waiting at even odds wherever it is open.
            let data = t.varmap().data().lock().unwrap();
            let set = |name: &str, x: f32| {
                let x = Tensor::new(&[x], &Device::Cpu).unwrap();
                data[name].set(&x).unwrap();
            };
            set("decoder.distance_prior", 0.3);
            set("decoder.wait_gain", 0.0);
        }
        let mut envs = envs();
        let mut waited = 0;
        for _ in 0..t.cfg.steps {
            let s = t.step(&mut envs).unwrap();
            assert!(s.loss.is_finite() && s.grad_norm.is_finite(), "{s:?}");
            waited += (s.wait_greedy_s > 0.0) as usize;
        }
        assert!(waited > 0, "the greedy policy never waited");
        let data = t.varmap().data().lock().unwrap();
        data["decoder.wait_bias"]
            .as_tensor()
            .to_vec1::<f32>()
            .unwrap()[0]
    };
    let free = bias_after(0.0);
    let costly = bias_after(20.0);
    assert!(
        free > 0.0 && free > costly,
        "bias {free} (free) vs {costly} (costly)"
    );
}

#[test]
fn window_cost_counts_claims_made_in_the_window_and_the_waiting_inside_it() {
    let o = Outcome {
        claims: vec![(0.0, 3.0), (5.0, 2.0), (10.0, 7.0)],
        waits: vec![(1.0, 5.0), (8.0, 10.0)],
        ..Outcome::default()
    };
    // [0, 10): claims at 0 and 5; waits 4 s and 2 s, charged at 0.5.
    assert_eq!(window_cost(&o, 0.0, 10.0, 0.5), 3.0 + 2.0 + 0.5 * 6.0);
    // [4, 9): the claim at 5; 1 s of the first wait and 1 s of the second.
    assert_eq!(window_cost(&o, 4.0, 5.0, 1.0), 2.0 + 2.0);
    // The window is half-open: a claim at its end belongs to the next one.
    assert_eq!(window_cost(&o, 5.0, 5.0, 0.0), 2.0);
    assert_eq!(window_cost(&o, 20.0, 5.0, 1.0), 0.0);
}

#[test]
fn a_window_as_long_as_the_episode_credits_the_first_decision_like_the_whole_episode() {
    let greedy = Outcome {
        ttd_s: 10.0,
        makespan_s: 50.0,
        claims: vec![(0.0, 4.0), (20.0, 6.0)],
        ..Outcome::default()
    };
    let sampled = Outcome {
        ttd_s: 14.0,
        makespan_s: 55.0,
        claims: vec![(0.0, 5.0), (30.0, 9.0)],
        ..Outcome::default()
    };
    let step = |time_s| Step {
        enc: crate::model::encode(
            &crate::Observation::for_test(0, [0.0, 0.0], time_s, &[], &[]),
            32.0,
            crate::Reach::FromPosition,
        ),
        action: 0,
        time_s,
    };
    let steps = [step(0.0), step(25.0)];
    let whole = TrainConfig::default();
    let windowed = TrainConfig {
        credit_horizon_s: Some(100.0),
        ..TrainConfig::default()
    };
    let (b, c) = (greedy.ttd_s, sampled.ttd_s);
    let a = advantages(&whole, &steps, &greedy, &sampled, b, c);
    assert_eq!(a, vec![(b - c) / (b + 1.0); 2]);
    let w = advantages(&windowed, &steps, &greedy, &sampled, b, c);
    assert_eq!(w[0], a[0]);
    // From t = 25 on, the sampled run spent 9 s and the greedy one nothing: only that counts.
    assert_eq!(w[1], -9.0 / (b + 1.0));
    // A short window charges the first decision with its own claim only.
    let short = TrainConfig {
        credit_horizon_s: Some(10.0),
        ..TrainConfig::default()
    };
    let s = advantages(&short, &steps, &greedy, &sampled, b, c);
    assert_eq!(s[0], (4.0 - 5.0) / (b * 10.0 / 50.0 + 1.0));
}

#[test]
fn a_short_run_with_credit_by_window_beats_the_random_policy() {
    short_run_beats_the_random_policy(Some(10.0));
}
