//! One conformance suite for every policy of [`crate::policy::POLICY_NAMES`]: [`check`] asserts what
//! every policy's choice must satisfy (an available task or none, none only where nothing is
//! available or the policy may wait, deterministic, an empty queue, 64 tasks × 1000 robots,
//! hostile numbers, with and without a path table). This crate runs it on the hand-written
//! policies; the `attention` crate runs it on the learned one.

use crate::observation::{Observation, PathTable, RobotView, TaskView, distance};
use crate::policy::Policy;

/// A builder of fresh policies by name (each check builds its own).
pub type Build<'a> = &'a dyn Fn(&str) -> Box<dyn Policy>;

/// Runs the whole suite against the policy `name` built by `build`; panics naming the policy
/// and the case on the first failure.
pub fn check(name: &str, build: Build) {
    returns_an_available_task_or_none_and_is_deterministic(name, build);
    with_a_path_table_still_returns_an_available_task_or_none(name, build);
    assert_eq!(
        build(name).choose(&obs(&[], &[])),
        None,
        "{name}: empty queue"
    );
    handles_many_robots_and_a_large_window(name, build);
    hostile_numbers_never_make_it_choose_badly(name, build);
}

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
    Observation::for_test(7, [1.0, 2.0], 3.0, tasks, others)
}

/// Asserts what every policy's choice on `o` must satisfy: the same choice twice, an
/// available task, or none only where nothing is available or the policy may wait.
fn assert_conforms(name: &str, build: Build, seed: u64, o: &Observation) {
    let a = build(name).choose(o);
    assert_eq!(
        a,
        build(name).choose(o),
        "{name} seed {seed}: not deterministic"
    );
    match a {
        Some(id) => assert!(
            o.tasks.iter().any(|t| t.id == id && t.is_available()),
            "{name} seed {seed}: chose unavailable task {id}"
        ),
        None => {
            let policy = build(name);
            assert!(
                o.available().next().is_none()
                    || policy.may_wait() && o.available().all(|t| o.someone_sooner(t)),
                "{name} seed {seed}: stayed idle with tasks available"
            )
        }
    }
}

fn returns_an_available_task_or_none_and_is_deterministic(name: &str, build: Build) {
    for seed in 0..500 {
        let (tasks, others) = random_case(seed);
        assert_conforms(name, build, seed, &obs(&tasks, &others));
        assert_eq!(build(name).name(), name);
    }
}

/// A path table for `obs(tasks, others)`: each straight line stretched by a pseudo-random
/// detour of 0–150 %, one pair in twenty unreachable.
fn detoured_table(tasks: &[TaskView], others: &[RobotView], seed: u64) -> Vec<f32> {
    let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let me = obs(&[], &[]).me.position;
    tasks
        .iter()
        .flat_map(|t| {
            std::iter::once(me)
                .chain(others.iter().map(|r| r.position))
                .map(move |p| (p, t.origin))
                .collect::<Vec<_>>()
        })
        .map(|(p, o)| {
            let r = rng(&mut s);
            if r < 0.05 {
                f32::INFINITY
            } else {
                distance(p, o) * (1.0 + 1.5 * r)
            }
        })
        .collect()
}

fn with_a_path_table_still_returns_an_available_task_or_none(name: &str, build: Build) {
    for seed in 0..300 {
        let (tasks, others) = random_case(seed);
        let table = detoured_table(&tasks, &others, seed);
        let pt = PathTable {
            others: others.len(),
            metres: &table,
        };
        let o = Observation {
            paths: Some(&pt),
            ..obs(&tasks, &others)
        };
        assert_conforms(name, build, seed, &o);
    }
}

fn handles_many_robots_and_a_large_window(name: &str, build: Build) {
    // 64 tasks, 1000 robots: the largest observation the runtime can produce.
    let mut s = 99u64;
    let tasks: Vec<TaskView> = (0..64)
        .map(|i| TaskView {
            id: i,
            origin: [rng(&mut s) * 60.0, rng(&mut s) * 60.0],
            destination: [rng(&mut s) * 60.0, rng(&mut s) * 60.0],
            pickup_distance_m: rng(&mut s) * 80.0,
            length_m: rng(&mut s) * 80.0,
            claimed: i % 5 == 0,
        })
        .collect();
    let others: Vec<RobotView> = (0..1000)
        .map(|id| RobotView {
            id: id + 10,
            position: [rng(&mut s) * 60.0, rng(&mut s) * 60.0],
            busy_s: if id % 3 == 0 { 0.0 } else { rng(&mut s) * 30.0 },
        })
        .collect();
    let o = obs(&tasks, &others);
    let mut policy = build(name);
    match policy.choose(&o) {
        Some(id) => assert!(
            tasks.iter().any(|t| t.id == id && t.is_available()),
            "{name}"
        ),
        None => assert!(
            policy.may_wait() && o.available().all(|t| o.someone_sooner(t)),
            "{name} stayed idle with tasks available"
        ),
    }
}

fn hostile_numbers_never_make_it_choose_badly(name: &str, build: Build) {
    let t = |id, k: f32, origin: [f32; 2]| TaskView {
        id,
        origin,
        destination: [f32::NAN, 1.0],
        pickup_distance_m: k,
        length_m: 1.0,
        claimed: false,
    };
    let tasks = [
        t(1, f32::NAN, [0.0, 0.0]),
        t(2, 3.0, [f32::INFINITY, 2.0]),
        t(3, 4.0, [1.0, 1.0]),
    ];
    let others = [RobotView {
        id: 8,
        position: [f32::NAN, 2.0],
        busy_s: f32::INFINITY,
    }];
    let o = obs(&tasks, &others);
    let id = build(name).choose(&o);
    assert!(matches!(id, Some(2) | Some(3)), "{name}: {id:?}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::PathOracle;
    use crate::policy::{HAND_WRITTEN, by_name};

    #[test]
    fn every_hand_written_policy_conforms() {
        for name in HAND_WRITTEN {
            check(name, &|n: &str| by_name(n).unwrap());
        }
    }

    /// Counts the questions asked of a table.
    #[derive(Debug)]
    struct Counting<'a>(PathTable<'a>, std::cell::Cell<usize>);

    impl PathOracle for Counting<'_> {
        fn path_m(&self, task: usize, who: Option<usize>) -> f32 {
            self.1.set(self.1.get() + 1);
            self.0.path_m(task, who)
        }
    }

    /// The auction with every bid known at once: sell the lowest (bid, robot id, task id) among
    /// open pairs with a finite bid until the decider wins, else `nearest`.
    fn eager_auction(o: &Observation) -> Option<u32> {
        let paths = o.paths.unwrap();
        let items: Vec<usize> = (0..o.tasks.len())
            .filter(|&i| o.tasks[i].is_available())
            .collect();
        let mut bidders: Vec<(u32, Option<usize>)> = std::iter::once((o.me.id, None))
            .chain(
                o.others
                    .iter()
                    .enumerate()
                    .filter(|(_, r)| r.busy_s == 0.0 && r.id != o.me.id)
                    .map(|(j, r)| (r.id, Some(j))),
            )
            .collect();
        bidders.sort_by_key(|b| b.0);
        let (mut items_open, mut bidders_open) = (items.clone(), bidders.clone());
        loop {
            let mut best: Option<(f32, u32, u32, usize, usize)> = None;
            for (bi, b) in bidders_open.iter().enumerate() {
                for (ii, &i) in items_open.iter().enumerate() {
                    let bid = paths.path_m(i, b.1);
                    if !bid.is_finite() {
                        continue;
                    }
                    let key = (bid, b.0, o.tasks[i].id, bi, ii);
                    if best.is_none_or(|x| (key.0, key.1, key.2) < (x.0, x.1, x.2)) {
                        best = Some(key);
                    }
                }
            }
            let Some((_, robot, task, bi, ii)) = best else {
                return by_name("nearest").unwrap().choose(o);
            };
            if robot == o.me.id {
                return Some(task);
            }
            bidders_open.remove(bi);
            items_open.remove(ii);
        }
    }

    #[test]
    fn the_lazy_auction_sells_as_the_auction_with_every_bid_known_and_asks_less() {
        let (mut asked, mut all) = (0, 0);
        for seed in 0..400 {
            let (tasks, others) = random_case(seed);
            let table = detoured_table(&tasks, &others, seed);
            let counting = Counting(
                PathTable {
                    others: others.len(),
                    metres: &table,
                },
                std::cell::Cell::new(0),
            );
            let o = Observation {
                paths: Some(&counting),
                ..obs(&tasks, &others)
            };
            let lazy = by_name("auction").unwrap().choose(&o);
            asked += counting.1.get();
            all += table.len();
            assert_eq!(lazy, eager_auction(&o), "seed {seed}");
        }
        assert!(asked < all / 2, "asked {asked} of {all} pairs");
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
        let others = [RobotView::idle(8, [3.0, 2.0])];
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

    #[test]
    fn auction_leaves_a_task_to_the_idle_robot_that_is_closer() {
        let t = |id, k: f32, origin| TaskView {
            id,
            origin,
            destination: [0.0, 0.0],
            pickup_distance_m: k,
            length_m: 1.0,
            claimed: false,
        };
        // I am at (1, 2). Task 1 at (3, 2) is nearest for me (2 m) but robot 8 stands 0.5 m from
        // it; task 2 at (-1, 2) is 2 m from me. The auction sells task 1 to robot 8 first.
        let tasks = [t(1, 2.0, [3.0, 2.0]), t(2, 2.5, [-1.5, 2.0])];
        let idle = [RobotView::idle(8, [3.5, 2.0])];
        assert_eq!(
            by_name("auction").unwrap().choose(&obs(&tasks, &idle)),
            Some(2)
        );
        // A busy robot does not bid.
        let busy = [RobotView {
            busy_s: 5.0,
            ..idle[0]
        }];
        assert_eq!(
            by_name("auction").unwrap().choose(&obs(&tasks, &busy)),
            Some(1)
        );
        // Along the map's paths a shelf parts robot 8 from task 1 (9 m round it), and the path
        // table the host gives prices both robots that way: now I win task 1.
        assert!(by_name("auction").unwrap().wants_paths());
        let paths = [
            2.0, 9.0, // task 1: me, robot 8
            2.5, 5.0, // task 2
        ];
        let pt = PathTable {
            others: 1,
            metres: &paths,
        };
        let along = Observation {
            paths: Some(&pt),
            ..obs(&tasks, &idle)
        };
        assert_eq!(by_name("auction").unwrap().choose(&along), Some(1));
        // `auction-line` asks for no paths and keeps the straight-line bids, table or not.
        let line = by_name("auction-line").unwrap();
        assert!(!line.wants_paths());
        assert_eq!(by_name("auction-line").unwrap().choose(&along), Some(2));
        // A robot that cannot reach a task does not bid on it: robot 8 is walled off from both,
        // task 2 is not reachable for me either, and I take task 1.
        let walled = [2.0, f32::INFINITY, f32::INFINITY, f32::INFINITY];
        let pt = PathTable {
            others: 1,
            metres: &walled,
        };
        let o = Observation {
            paths: Some(&pt),
            ..obs(&tasks, &idle)
        };
        assert_eq!(by_name("auction").unwrap().choose(&o), Some(1));
    }
}
