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
    fn play(&mut self, instance: u64, actor: &mut Actor) -> Result<EpisodeResult, crate::Error> {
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

/// 40 steps of a small model from random weights on [`Small`]; asserts they close most of the
/// gap to `nearest` and returns the trainer.
fn short_run_beats_the_random_policy() -> Trainer {
    let cfg = TrainConfig {
        seed: 3,
        steps: 40,
        batch: 16,
        lr: 3e-3,
        validate_instances: 32,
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
    let t = short_run_beats_the_random_policy();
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
