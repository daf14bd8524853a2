use super::*;
use allocator::observation::{Observation, RobotView, TaskView};

fn small_cfg() -> AttentionConfig {
    AttentionConfig {
        d_model: 16,
        heads: 4,
        layers: 2,
        ff_hidden: 24,
        ..AttentionConfig::default()
    }
}

fn case(n_tasks: usize, n_robots: usize, seed: u64) -> (Vec<TaskView>, Vec<RobotView>) {
    let mut r = SplitMix64::new(seed);
    let mut f = move |s: f64| r.uniform(0.0, s) as f32;
    let tasks = (0..n_tasks)
        .map(|i| TaskView {
            id: i as u32 * 2,
            origin: [f(30.0), f(30.0)],
            destination: [f(30.0), f(30.0)],
            pickup_distance_m: if i == 1 { f32::INFINITY } else { f(40.0) },
            length_m: f(40.0),
            claimed: i == 2,
        })
        .collect();
    let robots = (0..n_robots)
        .map(|i| RobotView {
            id: 100 + i as u32,
            position: [f(30.0), f(30.0)],
            busy_s: if i % 2 == 0 { 0.0 } else { f(20.0) },
        })
        .collect();
    (tasks, robots)
}

fn obs<'a>(tasks: &'a [TaskView], others: &'a [RobotView]) -> Observation<'a> {
    Observation::for_test(1, [5.0, 5.0], 0.0, tasks, others)
}

#[test]
fn every_variable_gets_a_finite_gradient() {
    every_variable_gets_a_finite_gradient_with(small_cfg());
}

#[test]
fn the_look_ahead_priors_get_a_finite_gradient_too() {
    let cfg = AttentionConfig {
        lookahead_prior: true,
        ..small_cfg()
    };
    let (varmap, _) = AttentionModel::init(&cfg, 11).unwrap();
    let names: Vec<String> = varmap.data().lock().unwrap().keys().cloned().collect();
    assert!(
        names.iter().any(|n| n == "decoder.chain_prior"),
        "{names:?}"
    );
    assert!(names.iter().any(|n| n == "decoder.late_prior"), "{names:?}");
    every_variable_gets_a_finite_gradient_with(cfg);
}

fn every_variable_gets_a_finite_gradient_with(cfg: AttentionConfig) {
    let (varmap, model) = AttentionModel::init(&cfg, 11).unwrap();
    let cases: Vec<_> = [(6, 5), (3, 0), (9, 12)]
        .iter()
        .enumerate()
        .map(|(i, &(t, r))| case(t, r, i as u64))
        .collect();
    let encs: Vec<Encoded> = cases
        .iter()
        .map(|(t, r)| encode(&obs(t, r), cfg.distance_scale_m))
        .collect();
    let refs: Vec<&Encoded> = encs.iter().collect();
    let b = batch(&refs, &Device::Cpu).unwrap();
    // Pick the first available task of each observation.
    let actions: Vec<u32> = encs
        .iter()
        .map(|e| e.available.iter().position(|&a| a).unwrap() as u32)
        .collect();
    let logp = model.log_probs(&b).unwrap();
    let a = Tensor::from_vec(actions, (3, 1), &Device::Cpu).unwrap();
    // A non-trivial loss so that the distance prior gets a gradient too (its gradient is
    // exactly 0 only by accident).
    let loss = logp.gather(&a, 1).unwrap().sum_all().unwrap();
    let grads = loss.backward().unwrap();
    let data = varmap.data().lock().unwrap();
    assert!(data.len() > 20, "{} variables", data.len());
    for (name, var) in data.iter() {
        let g = grads
            .get(var.as_tensor())
            .unwrap_or_else(|| panic!("{name}: no gradient"));
        let v: Vec<f32> = g.flatten_all().unwrap().to_vec1().unwrap();
        assert!(
            v.iter().all(|x| x.is_finite()),
            "{name}: non-finite gradient"
        );
        assert!(v.iter().any(|x| *x != 0.0), "{name}: gradient is all zero");
    }
}

#[test]
fn masked_and_padded_tasks_get_no_probability() {
    let cfg = small_cfg();
    let (_, model) = AttentionModel::init(&cfg, 1).unwrap();
    let (t1, r1) = case(5, 3, 1);
    let (t2, r2) = case(8, 0, 2);
    let e1 = encode(&obs(&t1, &r1), cfg.distance_scale_m);
    let e2 = encode(&obs(&t2, &r2), cfg.distance_scale_m);
    let b = batch(&[&e1, &e2], &Device::Cpu).unwrap();
    let p: Vec<Vec<f32>> = candle_nn::ops::softmax(&model.forward(&b).unwrap(), 1)
        .unwrap()
        .to_vec2()
        .unwrap();
    for (row, e) in p.iter().zip([&e1, &e2]) {
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        for (i, &pi) in row.iter().enumerate() {
            let available = i < e.n_tasks() && e.available[i];
            assert_eq!(pi > 0.0, available, "task {i}: p = {pi}");
        }
    }
}

#[test]
fn batching_does_not_change_a_decision() {
    let cfg = small_cfg();
    let (_, model) = AttentionModel::init(&cfg, 2).unwrap();
    let (t1, r1) = case(4, 2, 5);
    let (t2, r2) = case(10, 7, 6);
    let e1 = encode(&obs(&t1, &r1), cfg.distance_scale_m);
    let e2 = encode(&obs(&t2, &r2), cfg.distance_scale_m);
    let alone: Vec<f32> = model
        .forward(&batch(&[&e1], &Device::Cpu).unwrap())
        .unwrap()
        .squeeze(0)
        .unwrap()
        .to_vec1()
        .unwrap();
    let both: Vec<Vec<f32>> = model
        .forward(&batch(&[&e1, &e2], &Device::Cpu).unwrap())
        .unwrap()
        .to_vec2()
        .unwrap();
    for i in 0..e1.n_tasks() {
        if e1.available[i] {
            assert!((alone[i] - both[0][i]).abs() < 1e-4, "{alone:?} {both:?}");
        }
    }
}

#[test]
fn same_seed_same_weights_and_save_load_round_trip() {
    let cfg = small_cfg();
    let (vm, a) = AttentionModel::init(&cfg, 42).unwrap();
    let (_, b) = AttentionModel::init(&cfg, 42).unwrap();
    let (_, c) = AttentionModel::init(&cfg, 43).unwrap();
    let (t, r) = case(7, 4, 9);
    let e = encode(&obs(&t, &r), cfg.distance_scale_m);
    let bt = batch(&[&e], &Device::Cpu).unwrap();
    let out = |m: &AttentionModel| -> Vec<f32> {
        m.forward(&bt)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap()
    };
    assert_eq!(out(&a), out(&b));
    assert_ne!(out(&a), out(&c));
    let dir = std::env::temp_dir().join(format!("dcmrta-model-{}", std::process::id()));
    let path = dir.join("m.safetensors");
    AttentionModel::save(&vm, &cfg, &path).unwrap();
    let loaded = AttentionModel::load(&path).unwrap();
    assert_eq!(out(&loaded), out(&a));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn weights_with_nan_are_refused_naming_the_tensor() {
    let cfg = small_cfg();
    let (vm, _) = AttentionModel::init(&cfg, 42).unwrap();
    let dir = std::env::temp_dir().join(format!("dcmrta-nan-{}", std::process::id()));
    let path = dir.join("m.safetensors");
    AttentionModel::save(&vm, &cfg, &path).unwrap();
    let mut tensors = candle_core::safetensors::load(&path, &Device::Cpu).unwrap();
    let name = tensors.keys().min().unwrap().clone();
    let shape = tensors[&name].shape().clone();
    let mut values = vec![0.5f32; shape.elem_count()];
    values[0] = f32::NAN;
    values[1] = f32::INFINITY;
    tensors.insert(
        name.clone(),
        Tensor::from_vec(values, shape, &Device::Cpu).unwrap(),
    );
    candle_core::safetensors::save(&tensors, &path).unwrap();
    let e = AttentionModel::load(&path).unwrap_err().to_string();
    assert!(
        e.contains(&format!("tensor {name} has 2 NaN or infinite values")),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_config_and_missing_files_are_named() {
    let e = AttentionModel::load(Path::new("/nonexistent/w.safetensors")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/w.json"), "{e}");
    // The cause (the system's) comes once, after the file.
    let cause = std::fs::read_to_string("/nonexistent/w.json")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e.chain(),
        format!("/nonexistent/w.json: cannot read: {cause}")
    );
    let bad = AttentionConfig {
        d_model: 10,
        heads: 4,
        ..AttentionConfig::default()
    };
    assert!(bad.check().unwrap_err().to_string().contains("d_model"));
}

#[test]
fn large_window_and_many_robots() {
    let cfg = AttentionConfig::default();
    let (_, model) = AttentionModel::init(&cfg, 4).unwrap();
    let (t, r) = case(64, 1000, 3);
    let e = encode(&obs(&t, &r), cfg.distance_scale_m);
    let l: Vec<f32> = model
        .forward(&batch(&[&e], &Device::Cpu).unwrap())
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    assert_eq!(l.len(), 64);
    assert!(l.iter().all(|x| x.is_finite()));
}

/// The decider at (5, 5) is 20 m from both tasks; an idle robot stands beside each origin and
/// a busy one is on its way, so every task has a sooner robot: the decider may wait.
fn a_case_where_the_decider_may_wait() -> (Vec<TaskView>, Vec<RobotView>) {
    let task = |id, x: f32| TaskView {
        id,
        origin: [x, 25.0],
        destination: [x, 28.0],
        pickup_distance_m: 21.0,
        length_m: 3.0,
        claimed: false,
    };
    let robot = |id, x: f32, busy_s| RobotView {
        id,
        position: [x, 24.0],
        busy_s,
    };
    (
        vec![task(1, 5.0), task(2, 9.0)],
        vec![
            robot(10, 5.0, 0.0),
            robot(11, 9.0, 0.0),
            robot(12, 20.0, 4.0),
        ],
    )
}

fn wait_cfg() -> AttentionConfig {
    AttentionConfig {
        lookahead_prior: true,
        wait_action: true,
        ..small_cfg()
    }
}

#[test]
fn wait_features_follow_the_wait_test() {
    let (t, r) = a_case_where_the_decider_may_wait();
    let o = obs(&t, &r);
    let e = encode(&o, 32.0);
    assert!(e.may_wait);
    // Both tasks have an idle robot 1 m away: the decider would wait for nobody busy.
    assert_eq!(e.wait_for, 0.0);
    // Only a busy robot between the tasks: the decider would wait for its 4 m of busy distance.
    let r2 = [RobotView {
        position: [7.0, 24.5],
        ..r[2]
    }];
    let e2 = encode(&obs(&t, &r2), 32.0);
    assert!(e2.may_wait);
    assert!((e2.wait_for - 4.0 / 32.0).abs() < 1e-6, "{}", e2.wait_for);
    // Against the rule itself on random cases.
    for seed in 0..200 {
        let (t, r) = case(6, 5, seed);
        let o = obs(&t, &r);
        let rule = o.available().next().is_some() && o.available().all(|t| o.someone_sooner(t));
        assert_eq!(encode(&o, 32.0).may_wait, rule, "seed {seed}");
    }
}

#[test]
fn the_wait_slot_takes_sigma_of_the_gate_and_the_tasks_keep_their_proportions() {
    let cfg = wait_cfg();
    let (_, model) = AttentionModel::init(&cfg, 3).unwrap();
    let plain = AttentionConfig {
        wait_action: false,
        ..cfg.clone()
    };
    let (_, without) = AttentionModel::init(&plain, 3).unwrap();
    let (t, r) = a_case_where_the_decider_may_wait();
    // A third task 1 m from the decider: it may not wait.
    let mut t2 = t.clone();
    t2.push(TaskView {
        id: 3,
        origin: [5.0, 6.0],
        pickup_distance_m: 1.0,
        ..t[0]
    });
    let r2 = r.clone();
    let e1 = encode(&obs(&t, &r), cfg.distance_scale_m);
    let e2 = encode(&obs(&t2, &r2), cfg.distance_scale_m);
    assert!(e1.may_wait && !e2.may_wait);
    let b = batch(&[&e1, &e2], &Device::Cpu).unwrap();
    let with: Vec<Vec<f32>> = candle_nn::ops::softmax(&model.forward(&b).unwrap(), 1)
        .unwrap()
        .to_vec2()
        .unwrap();
    let base: Vec<Vec<f32>> = candle_nn::ops::softmax(&without.forward(&b).unwrap(), 1)
        .unwrap()
        .to_vec2()
        .unwrap();
    let width = b.tasks.dim(1).unwrap();
    assert_eq!(with[0].len(), width + 1);
    // At the start the gate opens wide for a decider 20 m behind idle robots.
    let p_wait = with[0][width];
    assert!(p_wait > 0.5, "{p_wait}");
    let p_tasks: f32 = with[0][..width].iter().sum();
    assert!(p_tasks > 0.0);
    for i in 0..width {
        assert!(
            (with[0][i] / p_tasks - base[0][i]).abs() < 1e-4,
            "task {i}: {} vs {}",
            with[0][i],
            base[0][i]
        );
    }
    // Where the decider may not wait the slot has no probability and the tasks are unchanged.
    assert_eq!(with[1][width], 0.0);
    for i in 0..width {
        assert!((with[1][i] - base[1][i]).abs() < 1e-6);
    }
    // `choices` lists the wait slot only where it is open.
    let l: Vec<Vec<f32>> = model.forward(&b).unwrap().to_vec2().unwrap();
    assert_eq!(model.choices(&e1, &l[0]).last().unwrap().0, WAIT);
    assert!(model.choices(&e2, &l[1]).iter().all(|c| c.0 != WAIT));
}

#[test]
fn the_wait_gate_gets_a_finite_gradient_too() {
    let cfg = wait_cfg();
    let (varmap, model) = AttentionModel::init(&cfg, 5).unwrap();
    let (t, mut r) = a_case_where_the_decider_may_wait();
    assert_eq!(r[1].position, [9.0, 24.0]);
    r[0].busy_s = 0.3; // a busy robot to wait for, so the busy distance enters
    let e = encode(&obs(&t, &r), cfg.distance_scale_m);
    let b = batch(&[&e], &Device::Cpu).unwrap();
    let logp = model.log_probs(&b).unwrap();
    // Claiming task 0 rather than waiting: d/dg log(1 − σ(g)) = −σ(g), large with the gate open.
    let loss = logp.get(0).unwrap().get(0).unwrap();
    let grads = loss.backward().unwrap();
    let data = varmap.data().lock().unwrap();
    for name in [
        "decoder.wait_gain",
        "decoder.wait_reach",
        "decoder.wait_reach_slope",
        "decoder.wait_bias",
        "decoder.wait_query",
    ] {
        let g: Vec<f32> = grads
            .get(data[name].as_tensor())
            .unwrap_or_else(|| panic!("{name}: no gradient"))
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        assert!(g.iter().all(|x| x.is_finite()), "{name}: {g:?}");
        assert!(g.iter().any(|x| *x != 0.0), "{name}: gradient is all zero");
    }
}

#[test]
fn configs_without_the_newer_fields_load_as_before_and_retired_fields_are_named() {
    // The shape of a config written before `lookahead_prior` and `wait_action` existed.
    let old = r#"{"version": 1, "d_model": 32, "heads": 4, "layers": 2, "ff_hidden": 64,
        "tanh_clip": 10.0, "distance_scale_m": 32.0}"#;
    let cfg: AttentionConfig = serde_json::from_str(old).unwrap();
    assert!(!cfg.lookahead_prior && !cfg.wait_action);
    assert!(cfg.check().is_ok());
    // A field that no shipped model uses any more is refused, and the error names it.
    for retired in ["reach_from_free_at", "reach_along_path", "wait_if_outbid"] {
        let err = serde_json::from_str::<AttentionConfig>(&old.replace(
            "\"distance_scale_m\": 32.0",
            &format!("\"distance_scale_m\": 32.0, \"{retired}\": true"),
        ))
        .unwrap_err()
        .to_string();
        assert!(err.contains(retired), "{err}");
    }
}

#[test]
fn beyond_the_attended_robots_the_tasks_attend_to_those_soonest_at_some_task() {
    use features::ATTENDED_ROBOTS;
    // Up to the bound every robot is encoded.
    let (t, r) = case(8, ATTENDED_ROBOTS, 5);
    let whole = encode(&obs(&t, &r), 32.0);
    assert_eq!(whole.n_robots, ATTENDED_ROBOTS);
    assert_eq!(
        whole.robots.len(),
        ATTENDED_ROBOTS * features::ROBOT_FEATURES
    );
    // 300 robots: 128 attended, the others only counted.
    let (t, r) = case(8, 300, 5);
    let o = obs(&t, &r);
    let e = encode(&o, 32.0);
    assert_eq!(e.n_robots, ATTENDED_ROBOTS);
    assert_eq!(e.robots.len(), ATTENDED_ROBOTS * features::ROBOT_FEATURES);
    assert_eq!(e.task_robot.len(), t.len() * ATTENDED_ROBOTS);
    assert!(
        (e.me[2] - 301f32.ln()).abs() < 1e-6,
        "ln(1 + robots) counts all"
    );
    // The kept robots are those with the least reach over the tasks, in their order.
    let reach = |j: usize| {
        (0..t.len())
            .map(|i| o.reach_m(&r[j], t[i].origin))
            .fold(f32::INFINITY, f32::min)
    };
    let mut order: Vec<usize> = (0..r.len()).collect();
    order.sort_by(|&a, &b| reach(a).total_cmp(&reach(b)).then(a.cmp(&b)));
    let mut keep = order[..ATTENDED_ROBOTS].to_vec();
    keep.sort_unstable();
    for (k, &j) in keep.iter().enumerate() {
        let alone = [r[j]];
        let one = encode(&obs(&t, &alone), 32.0);
        assert_eq!(
            e.robots[k * features::ROBOT_FEATURES..(k + 1) * features::ROBOT_FEATURES],
            one.robots[..],
            "robot {j}"
        );
        for i in 0..t.len() {
            assert_eq!(e.task_robot[i * ATTENDED_ROBOTS + k], one.task_robot[i]);
        }
    }
    // The yielding prior's soonest robot and the wait test still see every robot.
    for (i, s) in e.soonest.iter().enumerate() {
        let least = (0..r.len())
            .map(|j| features::scaled(o.reach_m(&r[j], t[i].origin), 32.0))
            .fold(f32::INFINITY, f32::min);
        assert_eq!(*s, least, "task {i}");
    }
    let rule = o.available().next().is_some() && o.available().all(|t| o.someone_sooner(t));
    assert_eq!(e.may_wait, rule);
    // And the network decides on it.
    let cfg = wait_cfg();
    let (_, model) = AttentionModel::init(&cfg, 3).unwrap();
    let b = batch(&[&e], &Device::Cpu).unwrap();
    let logits = model.forward(&b).unwrap().flatten_all().unwrap();
    let logits: Vec<f32> = logits.to_vec1().unwrap();
    assert!(logits.iter().all(|l| l.is_finite()), "{logits:?}");
}
