//! The fast travel-time model: robots move along their shortest paths at full speed, without
//! other robots in the way — travel time = path length / speed. Event-driven: nothing happens
//! between the moments robots become free, so an episode costs one policy batch per decision
//! round instead of thousands of ORCA ticks.
//!
//! Decisions mirror the runtime: every idle robot decides on the same observation; conflicts
//! are settled by the claim rule (same claim time, so lowest ETA, then lowest id); losers
//! decide again on the refreshed window at the same moment. A robot that chooses to wait (a
//! network with a wait slot) decides again with them, and then at every later event until it
//! claims; the time from its first wait to that claim goes to [`EpisodeResult::wait_s`]. A busy robot is reported to the
//! others at its straight-line interpolated position with its remaining busy time.
//!
//! What it leaves out (measured against the full simulator in `docs/allocation.md`): queueing
//! and detours from ORCA avoidance, the one-tick delay of a lost claim, acceleration.

use crate::model::WAIT;
use allocator::observation::{Observation, RobotView, TaskView};

use super::{Actor, EpisodeResult};

/// Path lengths on the instance's map.
pub trait PathLengths {
    /// Path distance from `from` to the origin of task `task`; metres, +inf when unreachable.
    fn to_origin(&mut self, task: usize, from: [f32; 2]) -> f32;
    /// Path distance from the origin to the destination of task `task`; metres.
    fn length(&mut self, task: usize) -> f32;
    /// Task `task` has been booked and will not be asked about again.
    fn forget(&mut self, _task: usize) {}
}

/// One episode's data: where robots start, the task stream, the window.
#[derive(Clone, Debug)]
pub struct Instance {
    /// Start positions; metres.
    pub spawns: Vec<[f32; 2]>,
    /// `(origin, destination)` of every task, in release order; metres.
    pub tasks: Vec<([f32; 2], [f32; 2])>,
    /// Open tasks visible at once; >= 1.
    pub window: usize,
    /// Robot speed; m/s, > 0.
    pub max_speed: f32,
}

#[derive(Clone, Copy, Debug)]
struct Robot {
    /// Where the current leg started and when.
    start: [f32; 2],
    t_start: f64,
    origin: [f32; 2],
    destination: [f32; 2],
    t_pickup: f64,
    t_free: f64,
}

impl Robot {
    fn position(&self, t: f64) -> [f32; 2] {
        let lerp = |a: [f32; 2], b: [f32; 2], t0: f64, t1: f64| {
            let f = if t1 > t0 {
                ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) as f32
            } else {
                1.0
            };
            [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]
        };
        if t >= self.t_free {
            self.destination
        } else if t < self.t_pickup {
            lerp(self.start, self.origin, self.t_start, self.t_pickup)
        } else {
            lerp(self.origin, self.destination, self.t_pickup, self.t_free)
        }
    }
}

/// Plays `inst` to its end with `actor`.
pub fn play(inst: &Instance, paths: &mut dyn PathLengths, actor: &mut Actor) -> EpisodeResult {
    let v = inst.max_speed.max(1e-3) as f64;
    let mut robots: Vec<Robot> = inst
        .spawns
        .iter()
        .map(|&p| Robot {
            start: p,
            t_start: 0.0,
            origin: p,
            destination: p,
            t_pickup: 0.0,
            t_free: 0.0,
        })
        .collect();
    let mut open: Vec<usize> = Vec::new();
    let mut next_release = 0;
    let refill = |open: &mut Vec<usize>, next: &mut usize| {
        while open.len() < inst.window.max(1) && *next < inst.tasks.len() {
            open.push(*next);
            *next += 1;
        }
    };
    refill(&mut open, &mut next_release);
    let mut out = EpisodeResult::default();
    let mut waiting_since: Vec<Option<f64>> = vec![None; robots.len()];
    let mut t = 0.0f64;
    let mut views: Vec<TaskView> = Vec::new();
    let mut others: Vec<RobotView> = Vec::new();
    loop {
        // Decision rounds at time t.
        let mut deciding: Vec<usize> = (0..robots.len())
            .filter(|&r| robots[r].t_free <= t)
            .collect();
        while !deciding.is_empty() && !open.is_empty() {
            let positions: Vec<[f32; 2]> = robots.iter().map(|r| r.position(t)).collect();
            let mut encs = Vec::with_capacity(deciding.len());
            let mut ks: Vec<Vec<f32>> = Vec::with_capacity(deciding.len());
            for &r in &deciding {
                views.clear();
                for &task in &open {
                    let (origin, destination) = inst.tasks[task];
                    views.push(TaskView {
                        id: task as u32,
                        origin,
                        destination,
                        pickup_distance_m: paths.to_origin(task, positions[r]),
                        length_m: paths.length(task),
                        claimed: false,
                    });
                }
                others.clear();
                others.extend((0..robots.len()).filter(|&o| o != r).map(|o| RobotView {
                    id: o as u32,
                    position: positions[o],
                    busy_s: (robots[o].t_free - t).max(0.0) as f32,
                }));
                let obs = Observation {
                    me: RobotView::idle(r as u32, positions[r]),
                    max_speed: inst.max_speed,
                    time_s: t,
                    tasks: &views,
                    others: &others,
                    paths: None,
                };
                ks.push(views.iter().map(|v| v.pickup_distance_m).collect());
                encs.push(actor.encode(&obs));
            }
            let choices = actor.act(&encs, t);
            // Claim rule: per task, lowest ETA then lowest robot id.
            let mut winner: Vec<Option<(f32, usize, usize)>> = vec![None; open.len()];
            for (n, c) in choices.iter().enumerate() {
                let Some(i) = *c else { continue };
                if i == WAIT {
                    waiting_since[deciding[n]].get_or_insert(t);
                    continue;
                }
                let cand = (ks[n][i], deciding[n], n);
                let better = match winner[i] {
                    None => true,
                    Some(w) => cand.0.total_cmp(&w.0).then(cand.1.cmp(&w.1)).is_lt(),
                };
                if better {
                    winner[i] = Some(cand);
                }
            }
            let mut booked: Vec<usize> = Vec::new();
            let mut won = vec![false; deciding.len()];
            for (i, w) in winner.iter().enumerate() {
                let Some((k, r, n)) = *w else { continue };
                let task = open[i];
                let (origin, destination) = inst.tasks[task];
                let to_pickup = k as f64 / v;
                let l = paths.length(task) as f64 / v;
                robots[r] = Robot {
                    start: positions[r],
                    t_start: t,
                    origin,
                    destination,
                    t_pickup: t + to_pickup,
                    t_free: t + to_pickup + l,
                };
                out.ttd_s += to_pickup;
                if let Some(since) = waiting_since[r].take() {
                    out.wait_s += t - since;
                }
                out.deliveries_s.push(t + to_pickup + l);
                won[n] = true;
                booked.push(task);
            }
            if booked.is_empty() {
                break; // nobody could take anything (all unreachable)
            }
            for task in &booked {
                paths.forget(*task);
            }
            open.retain(|task| !booked.contains(task));
            refill(&mut open, &mut next_release);
            deciding = deciding
                .iter()
                .zip(&won)
                .filter(|(_, w)| !**w)
                .map(|(r, _)| *r)
                .collect();
        }
        // Next event: the earliest robot to become free after t.
        let next = robots
            .iter()
            .map(|r| r.t_free)
            .filter(|&f| f > t)
            .fold(f64::INFINITY, f64::min);
        if !next.is_finite() {
            break;
        }
        t = next;
    }
    out.completed = open.is_empty() && next_release == inst.tasks.len();
    out.makespan_s = out.deliveries_s.iter().copied().fold(0.0, f64::max);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Straight-line distances: an empty map.
    struct Euclid<'a>(&'a Instance);

    impl PathLengths for Euclid<'_> {
        fn to_origin(&mut self, task: usize, from: [f32; 2]) -> f32 {
            let o = self.0.tasks[task].0;
            ((o[0] - from[0]).powi(2) + (o[1] - from[1]).powi(2)).sqrt()
        }
        fn length(&mut self, task: usize) -> f32 {
            let (o, d) = self.0.tasks[task];
            ((o[0] - d[0]).powi(2) + (o[1] - d[1]).powi(2)).sqrt()
        }
    }

    #[test]
    fn one_robot_delivers_everything_in_order_of_nearness() {
        let inst = Instance {
            spawns: vec![[0.0, 0.0]],
            tasks: vec![([3.0, 0.0], [3.0, 1.0]), ([1.0, 0.0], [1.0, 2.0])],
            window: 2,
            max_speed: 1.0,
        };
        let out = play(&inst, &mut Euclid(&inst), &mut Actor::nearest(32.0));
        assert!(out.completed);
        // Task 1 first (k = 1, l = 2), then task 0 from (1, 2): k = √8, l = 1.
        let k2 = 8f64.sqrt();
        assert!((out.ttd_s - (1.0 + k2)).abs() < 1e-4, "{out:?}");
        assert!((out.makespan_s - (3.0 + k2 + 1.0)).abs() < 1e-4, "{out:?}");
    }

    #[test]
    fn simultaneous_claims_go_to_the_nearer_robot_and_the_loser_takes_the_next() {
        let inst = Instance {
            spawns: vec![[0.0, 0.0], [2.0, 0.0]],
            tasks: vec![([2.5, 0.0], [2.5, 1.0]), ([-5.0, 0.0], [-5.0, 1.0])],
            window: 2,
            max_speed: 1.0,
        };
        let out = play(&inst, &mut Euclid(&inst), &mut Actor::nearest(32.0));
        assert!(out.completed);
        // Both want task 0: robot 1 (0.5 away) wins; robot 0 then takes task 1 (5 away).
        assert!((out.ttd_s - 5.5).abs() < 1e-4, "{out:?}");
    }

    /// A network with a wait slot whose gate is wide open: it waits wherever it may.
    fn always_waiting() -> Actor {
        let cfg = crate::model::AttentionConfig {
            d_model: 8,
            heads: 2,
            layers: 1,
            ff_hidden: 8,
            wait_action: true,
            ..Default::default()
        };
        let (varmap, model) = crate::model::AttentionModel::init(&cfg, 1).unwrap();
        let one = candle_core::Tensor::new(&[10f32], &candle_core::Device::Cpu).unwrap();
        varmap.data().lock().unwrap()["decoder.wait_bias"]
            .set(&one)
            .unwrap();
        Actor::greedy(std::sync::Arc::new(model))
    }

    #[test]
    fn a_robot_that_waits_leaves_the_task_to_the_sooner_one_and_its_wait_is_counted() {
        // Robot 1 stands by the tasks, robot 0 is 9 m away. Task 1 sends robot 1 far away.
        let inst = Instance {
            spawns: vec![[10.0, 0.0], [0.9, 0.0]],
            tasks: vec![
                ([1.0, 0.0], [1.0, 1.0]),
                ([1.5, 0.0], [1.5, 30.0]),
                ([2.0, 0.0], [2.0, 1.0]),
            ],
            window: 1,
            max_speed: 1.0,
        };
        let out = play(&inst, &mut Euclid(&inst), &mut always_waiting());
        assert!(out.completed, "{out:?}");
        // t = 0: robot 1 takes task 0 (0.1 m); robot 0 waits, since robot 1 is sooner for
        // task 0 and then for task 1. t = 1.1: robot 1, free at (1, 1), takes task 1 (30 m
        // long); robot 0 is now the soonest for task 2 and must claim it: it waited 1.1 s.
        let k1 = (0.5f64 * 0.5 + 1.0).sqrt();
        assert!((out.wait_s - 1.1).abs() < 1e-4, "{out:?}");
        assert!((out.ttd_s - (0.1 + k1 + 8.0)).abs() < 1e-3, "{out:?}");
        assert_eq!(out.deliveries_s.len(), 3, "{out:?}");
        // Nearest never waits: robot 0 takes task 1 at t = 0 (8.5 m).
        let near = play(&inst, &mut Euclid(&inst), &mut Actor::nearest(32.0));
        assert_eq!(near.wait_s, 0.0);
        assert!(near.ttd_s > out.ttd_s, "{near:?} vs {out:?}");
    }

    #[test]
    fn no_tasks_and_no_robots_end_at_once() {
        let inst = Instance {
            spawns: vec![[0.0, 0.0]],
            tasks: vec![],
            window: 3,
            max_speed: 1.0,
        };
        let out = play(&inst, &mut Euclid(&inst), &mut Actor::nearest(32.0));
        assert!(out.completed && out.ttd_s == 0.0);
    }
}
