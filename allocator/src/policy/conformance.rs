//! One conformance suite, run against every policy of [`super::POLICY_NAMES`].

use super::*;
use crate::observation::{RobotView, TaskView};

fn rng(state: &mut u64) -> f32 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 40) as f32 / (1u64 << 24) as f32
}

fn random_case(seed: u64) -> (Vec<TaskView>, Vec<RobotView>) {
    let mut s = seed.wrapping_mul(0x2545_f491_4f6c_dd1d) | 1;
    let n_tasks = (rng(&mut s) * 12.0) as usize;
    let tasks = (0..n_tasks)
        .map(|i| {
            let roll = rng(&mut s);
            TaskView {
                id: i as u32 * 3 + 1,
                origin: [rng(&mut s) * 30.0, rng(&mut s) * 30.0],
                destination: [rng(&mut s) * 30.0, rng(&mut s) * 30.0],
                pickup_distance_m: if roll < 0.1 {
                    f32::INFINITY
                } else {
                    rng(&mut s) * 40.0
                },
                length_m: rng(&mut s) * 40.0,
                claimed: roll > 0.7,
            }
        })
        .collect();
    let others = (0..(rng(&mut s) * 6.0) as u32)
        .map(|id| RobotView {
            id: id + 100,
            position: [rng(&mut s) * 30.0, rng(&mut s) * 30.0],
            busy_s: if rng(&mut s) < 0.5 {
                0.0
            } else {
                rng(&mut s) * 20.0
            },
        })
        .collect();
    (tasks, others)
}

fn obs<'a>(tasks: &'a [TaskView], others: &'a [RobotView]) -> Observation<'a> {
    Observation {
        me: RobotView {
            id: 7,
            position: [1.0, 2.0],
            busy_s: 0.0,
        },
        max_speed: 1.0,
        time_s: 3.0,
        tasks,
        others,
    }
}

#[test]
fn every_policy_returns_an_available_task_or_none_and_is_deterministic() {
    for name in POLICY_NAMES {
        for seed in 0..500 {
            let (tasks, others) = random_case(seed);
            let o = obs(&tasks, &others);
            let a = by_name(name).unwrap().choose(&o);
            let b = by_name(name).unwrap().choose(&o);
            assert_eq!(a, b, "{name} seed {seed}: not deterministic");
            match a {
                Some(id) => {
                    let t = tasks.iter().find(|t| t.id == id);
                    assert!(
                        t.is_some_and(|t| t.is_available()),
                        "{name} seed {seed}: chose unavailable task {id}"
                    );
                }
                None => assert!(
                    o.available().next().is_none(),
                    "{name} seed {seed}: stayed idle with tasks available"
                ),
            }
            assert_eq!(by_name(name).unwrap().name(), *name);
        }
    }
}

#[test]
fn empty_queue_gives_none() {
    for name in POLICY_NAMES {
        assert_eq!(by_name(name).unwrap().choose(&obs(&[], &[])), None);
    }
}

#[test]
fn nearest_picks_smallest_k_and_regret_prefers_the_uncontested_task() {
    let t = |id, k: f32, origin| TaskView {
        id,
        origin,
        destination: [0.0, 0.0],
        pickup_distance_m: k,
        length_m: 1.0,
        claimed: false,
    };
    // Task 1 is nearest for me, but another idle robot stands on it; task 2 is a bit further
    // and nobody else is near.
    let tasks = [t(1, 2.0, [3.0, 2.0]), t(2, 3.0, [-2.0, 2.0])];
    let others = [RobotView {
        id: 8,
        position: [3.0, 2.0],
        busy_s: 0.0,
    }];
    let o = obs(&tasks, &others);
    assert_eq!(by_name("nearest").unwrap().choose(&o), Some(1));
    assert_eq!(by_name("regret").unwrap().choose(&o), Some(2));
}

#[test]
fn unknown_name_lists_the_known_ones() {
    let e = by_name("greedy").err().unwrap().to_string();
    assert!(
        e.contains("greedy") && e.contains("nearest") && e.contains("regret"),
        "{e}"
    );
}
