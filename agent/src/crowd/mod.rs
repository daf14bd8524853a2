//! The crowd stepper: many agents with fixed goals, each running the robot's own ORCA
//! ([`crate::orca`]) against the neighbours found by a [`SpatialGrid`] rebuilt every step. It
//! plays the reference ORCA experiments (RVO2's Circle and Blocks, `scenario::goals`) for
//! `dcmrta sim` and the navigation benchmarks.
//!
//! One step has two phases, as a multi-process fleet has: every agent computes its new velocity
//! from the same immutable snapshot (positions, velocities, the grid), then all velocities are
//! committed and integrated. Phase 1 is split over threads by agent index; since an agent's
//! result depends on the snapshot alone (its random draws are a hash of seed, agent and step),
//! one and two threads give bit-identical trajectories.
//!
//! Beyond RVO2:
//! - **Safety margin**: ORCA sees every radius grown by `safety_margin_m`, so the small
//!   overlaps it tolerates when its half-planes are infeasible (LP3) fall into the margin
//!   instead of onto the bodies.
//! - **Separation guard** ([`Orca::separation_guard`]): after ORCA, each agent closes no gap
//!   to a neighbour by more than half within the step, so bodies never overlap at a step (RVO2
//!   lets them overlap by up to a third of the radius on Circle).
//! - **Stuck recovery**: an agent not at its goal that got closer to it by less than
//!   `stuck_fraction` of what it could have over a window is stuck for the next window: it veers
//!   to the right of its goal direction (the same side for everyone, so the biases of a
//!   symmetric jam add up to a rotation instead of cancelling), and a seeded half of the stuck
//!   also back off, making room for the others. This breaks the deadlocks ORCA is known for,
//!   and slides an agent along a wall that stands square across its way.
//! - **Measurements**: the minimum centre distance among agents at every step (through the
//!   same grid queries), and the deepest penetration of any agent into a solid obstacle.

mod network_sort;
pub mod spatial;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Barrier, Mutex, RwLock};

use allocator::rng;
use glam::Vec2;

use crate::orca::{Neighbor, ObstacleSet, Orca, OrcaParams, SeparationGuard};
pub use spatial::SpatialGrid;

/// Parameters of a crowd run (all agents share them).
#[derive(Clone, Debug, PartialEq)]
pub struct CrowdConfig {
    /// ORCA parameters; `radius` is the body radius (the margin is added inside).
    pub orca: OrcaParams,
    /// Added to the radius inside ORCA; metres, >= 0.
    pub safety_margin_m: f32,
    /// Preferred speed towards the goal; m/s.
    pub preferred_speed: f32,
    /// Time step; seconds, > 0.
    pub dt: f32,
    /// At goal within this distance; metres.
    pub goal_tolerance: f32,
    /// Largest random perturbation of the preferred velocity; m/s.
    pub perturbation: f32,
    /// Seed of the perturbation and the stuck recovery.
    pub seed: u64,
    /// Stuck-detection window; steps, >= 1.
    pub stuck_window: u32,
    /// Stuck below this fraction of the possible travel over the window; 0..1.
    pub stuck_fraction: f32,
    /// Limit every velocity so that no step closes more than half of any gap
    /// ([`Orca::separation_guard`]): bodies never overlap at a step.
    pub separation_guard: bool,
}

/// The state every agent reads in phase 1.
#[derive(Clone, Debug, Default)]
struct Snapshot {
    /// Positions; metres.
    pos: Vec<Vec2>,
    /// Velocities; m/s.
    vel: Vec<Vec2>,
    /// Goals; metres.
    goal: Vec<Vec2>,
    /// Sideways bias of stuck agents; m/s (zero when not stuck).
    bias: Vec<Vec2>,
    /// Stuck agents that make room: their preferred velocity is the bias alone.
    yielding: Vec<bool>,
    /// Distance to the goal at the start of the current stuck window; metres.
    anchor: Vec<f32>,
    /// Grid over `pos`.
    grid: SpatialGrid,
    /// Steps taken so far.
    step: u64,
}

/// What phase 1 computes for one agent.
#[derive(Clone, Copy, Debug, Default)]
struct Planned {
    /// New velocity; m/s.
    vel: Vec2,
    /// Squared distance to the nearest other centre within the neighbour range; m².
    nearest_sq: f32,
    /// Depth of the body inside a solid obstacle; metres, 0 when clear.
    penetration: f32,
    /// ORCA needed LP3.
    lp3: bool,
}

/// Per-thread scratch of phase 1.
#[derive(Debug, Default)]
struct Worker {
    orca: Orca,
    candidates: Vec<Neighbor>,
    /// Keys `(squared distance bits << 32) | index` of the agents in range of the one being
    /// planned.
    keys: Vec<u64>,
}

/// Grid cells are this fraction of the neighbour distance: small enough that the ring scan
/// stops after a few rings in a crowd, large enough that an empty neighbourhood costs little.
const GRID_CELL_FRACTION: f32 = 0.5;

/// Most neighbours ORCA may take (the scenario check allows 1..=64).
const MAX_NEIGHBORS: usize = 64;

/// A solid polygon with its bounding box, for penetration checks.
#[derive(Clone, Debug)]
struct Solid {
    points: Vec<Vec2>,
    lo: Vec2,
    hi: Vec2,
}

/// Running figures of a crowd run.
#[derive(Clone, Debug, PartialEq)]
pub struct CrowdStats {
    /// Steps taken.
    pub steps: u64,
    /// Smallest centre distance between two agents seen at any step (before each step and
    /// after the last); metres (infinite when no two agents were ever within neighbour range).
    pub min_separation: f32,
    /// Deepest penetration of an agent's disc into a solid obstacle; metres.
    pub max_penetration: f32,
    /// Agent-steps in which ORCA's half-planes were infeasible (LP3 used).
    pub lp3_agent_steps: u64,
    /// Times an agent was found stuck and given a sideways bias.
    pub stuck_recoveries: u64,
}

/// Many agents with fixed goals; see the module doc.
#[derive(Debug)]
pub struct Crowd {
    cfg: CrowdConfig,
    /// ORCA parameters with the safety margin added to the radius.
    inflated: OrcaParams,
    obstacles: ObstacleSet,
    solids: Vec<Solid>,
    snap: Snapshot,
    stats: CrowdStats,
    worker: Worker,
    planned: Vec<Planned>,
}

impl Crowd {
    /// Agents at `starts` heading for `goals` among solid `obstacles` (polygons in any
    /// orientation; metres). Panics when `starts` and `goals` differ in length.
    pub fn new(cfg: CrowdConfig, starts: &[Vec2], goals: &[Vec2], obstacles: &[Vec<Vec2>]) -> Self {
        assert_eq!(starts.len(), goals.len(), "one goal per agent");
        let mut inflated = cfg.orca;
        inflated.radius += cfg.safety_margin_m;
        let solids = obstacles
            .iter()
            .filter(|p| p.len() >= 3)
            .map(|p| Solid {
                lo: p.iter().fold(Vec2::INFINITY, |a, b| a.min(*b)),
                hi: p.iter().fold(Vec2::NEG_INFINITY, |a, b| a.max(*b)),
                points: p.clone(),
            })
            .collect();
        let n = starts.len();
        let mut snap = Snapshot {
            pos: starts.to_vec(),
            vel: vec![Vec2::ZERO; n],
            goal: goals.to_vec(),
            bias: vec![Vec2::ZERO; n],
            yielding: vec![false; n],
            anchor: starts
                .iter()
                .zip(goals)
                .map(|(s, g)| s.distance(*g))
                .collect(),
            ..Snapshot::default()
        };
        snap.grid
            .rebuild(&snap.pos, cfg.orca.neighbor_dist * GRID_CELL_FRACTION);
        Self {
            obstacles: ObstacleSet::from_polygons(obstacles, None),
            solids,
            inflated,
            cfg,
            snap,
            stats: CrowdStats {
                steps: 0,
                min_separation: f32::INFINITY,
                max_penetration: 0.0,
                lp3_agent_steps: 0,
                stuck_recoveries: 0,
            },
            worker: Worker::default(),
            planned: vec![Planned::default(); n],
        }
    }

    /// Number of agents.
    pub fn len(&self) -> usize {
        self.snap.pos.len()
    }

    /// True when there are no agents.
    pub fn is_empty(&self) -> bool {
        self.snap.pos.is_empty()
    }

    /// Positions; metres.
    pub fn positions(&self) -> &[Vec2] {
        &self.snap.pos
    }

    /// Velocities; m/s.
    pub fn velocities(&self) -> &[Vec2] {
        &self.snap.vel
    }

    /// The figures so far.
    pub fn stats(&self) -> &CrowdStats {
        &self.stats
    }

    /// Agents within the goal tolerance of their goal.
    pub fn at_goal(&self) -> usize {
        let tol_sq = self.cfg.goal_tolerance * self.cfg.goal_tolerance;
        self.snap
            .pos
            .iter()
            .zip(&self.snap.goal)
            .filter(|(p, g)| p.distance_squared(**g) <= tol_sq)
            .count()
    }

    /// True when every agent is at its goal.
    pub fn done(&self) -> bool {
        self.at_goal() == self.len()
    }

    /// One step on this thread.
    pub fn step(&mut self) {
        let n = self.len();
        let ctx = Ctx {
            cfg: &self.cfg,
            inflated: &self.inflated,
            obstacles: &self.obstacles,
            solids: &self.solids,
        };
        ctx.plan(&self.snap, 0..n, &mut self.worker, &mut self.planned);
        ctx.commit(&mut self.snap, &[&self.planned], &mut self.stats);
    }

    /// Steps until every agent is at its goal or `max_steps` steps were taken in all, with
    /// phase 1 split over `threads` threads (>= 1); `progress` is called on this thread after
    /// every step with the crowd's figures and returns false to stop early. Returns true when
    /// every agent reached its goal. The last positions are measured too.
    pub fn run(
        &mut self,
        threads: usize,
        max_steps: u64,
        mut progress: impl FnMut(&CrowdStats, &[Vec2]) -> bool,
    ) -> bool {
        let threads = threads.clamp(1, self.len().max(1));
        let n = self.len();
        let chunk = n.div_ceil(threads).max(1);
        let ranges: Vec<std::ops::Range<usize>> = (0..threads)
            .map(|t| (t * chunk).min(n)..((t + 1) * chunk).min(n))
            .collect();
        let ctx = Ctx {
            cfg: &self.cfg,
            inflated: &self.inflated,
            obstacles: &self.obstacles,
            solids: &self.solids,
        };
        let shared = RwLock::new(std::mem::take(&mut self.snap));
        let outs: Vec<Mutex<Vec<Planned>>> = ranges
            .iter()
            .map(|r| Mutex::new(vec![Planned::default(); r.len()]))
            .collect();
        let start = Barrier::new(threads);
        let finished = Barrier::new(threads);
        let stop = AtomicBool::new(false);
        let stats = &mut self.stats;
        let worker = &mut self.worker;
        let mut reached = false;
        std::thread::scope(|s| {
            for t in 1..threads {
                let (ctx, shared, outs, start, finished, stop, range) = (
                    &ctx,
                    &shared,
                    &outs,
                    &start,
                    &finished,
                    &stop,
                    ranges[t].clone(),
                );
                s.spawn(move || {
                    let mut worker = Worker::default();
                    loop {
                        start.wait();
                        if stop.load(Ordering::Acquire) {
                            break;
                        }
                        {
                            let snap = shared.read().expect("crowd snapshot lock");
                            let mut out = outs[t].lock().expect("crowd output lock");
                            ctx.plan(&snap, range.clone(), &mut worker, &mut out);
                        }
                        finished.wait();
                    }
                });
            }
            loop {
                let over = {
                    let snap = shared.read().expect("crowd snapshot lock");
                    reached = ctx.all_at_goal(&snap);
                    reached || snap.step >= max_steps
                };
                if over {
                    stop.store(true, Ordering::Release);
                    start.wait();
                    break;
                }
                start.wait();
                {
                    let snap = shared.read().expect("crowd snapshot lock");
                    let mut out = outs[0].lock().expect("crowd output lock");
                    ctx.plan(&snap, ranges[0].clone(), worker, &mut out);
                }
                finished.wait();
                let mut snap = shared.write().expect("crowd snapshot lock");
                let guards: Vec<_> = outs
                    .iter()
                    .map(|o| o.lock().expect("crowd output lock"))
                    .collect();
                let parts: Vec<&[Planned]> = guards.iter().map(|g| g.as_slice()).collect();
                ctx.commit(&mut snap, &parts, stats);
                drop(guards);
                if !progress(stats, &snap.pos) {
                    stop.store(true, Ordering::Release);
                    start.wait();
                    break;
                }
            }
        });
        self.snap = shared.into_inner().expect("crowd snapshot lock");
        self.measure_separation();
        reached
    }

    /// Folds the current positions' minimum separation into the stats.
    fn measure_separation(&mut self) {
        let range = self.cfg.orca.neighbor_dist;
        let snap = &self.snap;
        let mut best = self.stats.min_separation * self.stats.min_separation;
        for (i, p) in snap.pos.iter().enumerate() {
            snap.grid.for_each_near(*p, range, |j, q| {
                if j as usize != i {
                    best = best.min(p.distance_squared(q));
                }
            });
        }
        self.stats.min_separation = best.sqrt();
    }
}

/// The read-only context of both phases.
struct Ctx<'a> {
    cfg: &'a CrowdConfig,
    inflated: &'a OrcaParams,
    obstacles: &'a ObstacleSet,
    solids: &'a [Solid],
}

impl Ctx<'_> {
    fn all_at_goal(&self, snap: &Snapshot) -> bool {
        let tol_sq = self.cfg.goal_tolerance * self.cfg.goal_tolerance;
        snap.pos
            .iter()
            .zip(&snap.goal)
            .all(|(p, g)| p.distance_squared(*g) <= tol_sq)
    }

    /// Phase 1 for agents `range`, into `out` (indexed from `range.start`).
    fn plan(
        &self,
        snap: &Snapshot,
        range: std::ops::Range<usize>,
        worker: &mut Worker,
        out: &mut [Planned],
    ) {
        let cfg = self.cfg;
        let reach = cfg.orca.neighbor_dist;
        let reach_sq = reach * reach;
        let radius = self.inflated.radius;
        let k = cfg.orca.max_neighbors.clamp(1, MAX_NEIGHBORS);
        // Neighbours this close may matter to the separation guard even when they are not among
        // the `k` nearest (a superset of the guard's own test).
        let close = 2.0 * radius + 2.0 * cfg.orca.max_speed * cfg.dt;
        let close_sq = close * close;
        for (slot, i) in out.iter_mut().zip(range) {
            let p = snap.pos[i];
            // The keys `(squared distance bits << 32) | index` of the agents in range (the bits
            // of a non-negative f32 order like the number, so keys order like ORCA's (distance,
            // id)), gathered without a branch per agent (about half of what a scan reads is out
            // of range, a coin flip a branch would mispredict), then sorted: the first `k` are
            // the ones ORCA would select from every agent in range, and the close ones after
            // them matter to the separation guard.
            let keys = &mut worker.keys;
            let room = snap.grid.len() + network_sort::SLACK;
            if keys.len() < room {
                keys.resize(room, 0);
            }
            let mut n = 0;
            if snap.grid.count_in_cell(p) * 2 < k {
                // Sparse: the k nearest lie far out, so take the whole square of the range, in
                // row spans.
                n = snap.grid.keys_within(p, reach, i as u32, keys);
            } else {
                // Dense: rings of cells, nearest first. Ring `r + 1` is at least
                // `r · cell + border` away (`border`: from `p` to the edge of its own cell), so
                // the scan stops once that is beyond the neighbour range, or once k agents and
                // the close distance are nearer than it (RVO2's shrinking query range, on a
                // grid): the rings beyond cannot change the pick.
                let cell = snap.grid.cell_size();
                let border = snap.grid.border_distance(p);
                let mut ring = 0usize;
                loop {
                    let found = snap
                        .grid
                        .ring_keys(p, ring, reach, i as u32, &mut keys[n..]);
                    n += found.unwrap_or(0);
                    let bound = ring as f32 * cell + border;
                    let bound_sq = bound * bound;
                    if found.is_none() && ring > 0 || bound_sq >= reach_sq {
                        break;
                    }
                    if close_sq < bound_sq && count_nearer(&keys[..n], bound_sq) >= k {
                        break;
                    }
                    ring += 1;
                }
            }
            let m = gather_nearest(keys, n, k, close_sq, reach_sq);
            let keys = &worker.keys[..m];
            let len = m.min(k);
            let nearest_sq = keys.first().map_or(f32::INFINITY, |&key| key_dist(key));
            // The close ones follow the k nearest: `keys[..len + close]` are the candidates.
            let close = keys[len..]
                .iter()
                .position(|&key| key_dist(key) >= close_sq)
                .unwrap_or(m - len);
            worker.candidates.clear();
            let neighbor = |&key: &u64| {
                let j = key as u32 as usize;
                Neighbor {
                    id: j as u32,
                    position: snap.pos[j],
                    velocity: snap.vel[j],
                    radius,
                }
            };
            worker
                .candidates
                .extend(keys[..len + close].iter().map(neighbor));
            let pref = self.preferred_velocity(snap, i);
            worker.orca.separation_guard = cfg.separation_guard.then_some(SeparationGuard {
                radius: cfg.orca.radius,
                neighbor_shrink: cfg.safety_margin_m,
            });
            let vel = worker.orca.compute_velocity_selected(
                p,
                snap.vel[i],
                pref,
                &worker.candidates,
                len,
                self.obstacles,
                self.inflated,
                cfg.dt,
            );
            *slot = Planned {
                vel,
                nearest_sq,
                penetration: self.penetration(p),
                lp3: worker.orca.used_lp3(),
            };
        }
    }

    /// RVO2's preferred velocity (towards the goal at the preferred speed, slower within one
    /// second of it), plus the seeded perturbation and any stuck bias.
    fn preferred_velocity(&self, snap: &Snapshot, i: usize) -> Vec2 {
        let cfg = self.cfg;
        let to_goal = snap.goal[i] - snap.pos[i];
        let mut pref = if to_goal.length_squared() > cfg.preferred_speed * cfg.preferred_speed {
            to_goal.normalize() * cfg.preferred_speed
        } else {
            to_goal
        };
        if cfg.perturbation > 0.0 {
            let h = mix(cfg.seed, i as u64, snap.step);
            let angle = unit(h) * std::f32::consts::TAU;
            let dist = unit(h >> 24) * cfg.perturbation;
            pref += dist * Vec2::from_angle(angle);
        }
        if snap.yielding[i] {
            snap.bias[i]
        } else {
            pref + snap.bias[i]
        }
    }

    /// How deep the disc at `p` reaches into a solid obstacle; metres.
    fn penetration(&self, p: Vec2) -> f32 {
        let r = self.cfg.orca.radius;
        let mut deepest = 0.0f32;
        for s in self.solids {
            if (p + r).cmplt(s.lo).any() || (p - r).cmpgt(s.hi).any() {
                continue;
            }
            let n = s.points.len();
            let mut inside = false;
            let mut d_sq = f32::INFINITY;
            for k in 0..n {
                let (a, b) = (s.points[k], s.points[(k + 1) % n]);
                d_sq = d_sq.min(crate::orca::obstacles::dist_sq_point_segment(a, b, p));
                if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x)
                {
                    inside = !inside;
                }
            }
            let d = d_sq.sqrt();
            deepest = deepest.max(if inside { r + d } else { r - d });
        }
        deepest
    }

    /// Phase 2: adopt the planned velocities, integrate, fold the figures, update the stuck
    /// detector, rebuild the grid.
    fn commit(&self, snap: &mut Snapshot, parts: &[&[Planned]], stats: &mut CrowdStats) {
        let cfg = self.cfg;
        let mut nearest_sq = stats.min_separation * stats.min_separation;
        let mut i = 0;
        for part in parts {
            for planned in part.iter() {
                nearest_sq = nearest_sq.min(planned.nearest_sq);
                stats.max_penetration = stats.max_penetration.max(planned.penetration);
                stats.lp3_agent_steps += planned.lp3 as u64;
                snap.vel[i] = planned.vel;
                snap.pos[i] += planned.vel * cfg.dt;
                i += 1;
            }
        }
        stats.min_separation = nearest_sq.sqrt();
        snap.step += 1;
        stats.steps = snap.step;
        if snap.step.is_multiple_of(cfg.stuck_window as u64) {
            let expected =
                cfg.stuck_fraction * cfg.orca.max_speed * cfg.stuck_window as f32 * cfg.dt;
            let tol_sq = cfg.goal_tolerance * cfg.goal_tolerance;
            for i in 0..snap.pos.len() {
                let to_goal = snap.goal[i] - snap.pos[i];
                let left = to_goal.length();
                let gained = snap.anchor[i] - left;
                let stuck = left * left > tol_sq && gained < expected;
                snap.yielding[i] = false;
                snap.bias[i] = if stuck {
                    stats.stuck_recoveries += 1;
                    // Everyone veers to the same side (right of the goal direction), so that the
                    // biases of a symmetric jam add up to a rotation instead of cancelling; a
                    // seeded half of the stuck also back off, making room for the others.
                    let dir = to_goal / left;
                    let right = -dir.perp() * cfg.preferred_speed * 0.5;
                    if mix(cfg.seed ^ 0x5eed, i as u64, snap.step) & 1 == 0 {
                        snap.yielding[i] = true;
                        right - dir * cfg.preferred_speed * 0.5
                    } else {
                        right
                    }
                } else {
                    Vec2::ZERO
                };
                snap.anchor[i] = left;
            }
        }
        snap.grid
            .rebuild(&snap.pos, cfg.orca.neighbor_dist * GRID_CELL_FRACTION);
    }
}

/// How many of `keys` are nearer than `sqrt(bound_sq)`, counted without a branch per key.
fn count_nearer(keys: &[u64], bound_sq: f32) -> usize {
    keys.iter()
        .map(|&key| usize::from(key_dist(key) < bound_sq))
        .sum()
}

/// Sorts the front of `keys[..n]` so that it holds, ascending, the `k` smallest keys (all of
/// them when there are fewer) and after them every other key nearer than `sqrt(close_sq)`,
/// possibly with more keys behind; returns the length of that sorted front. Keys are at most
/// `reach_sq` away. `keys` needs [`network_sort::SLACK`] entries past `n`.
///
/// Up to 32 keys are sorted whole. Beyond that (the dense middle of a crowd) only the keys
/// nearer than a threshold are kept and sorted: the close distance, widened by a quarter
/// until at least `k` keys lie inside, which is exact because every key left out is farther
/// than all of the kept ones.
fn gather_nearest(keys: &mut [u64], n: usize, k: usize, close_sq: f32, reach_sq: f32) -> usize {
    const WHOLE: usize = 32;
    if n <= WHOLE {
        network_sort::sort_prefix(keys, n);
        return n;
    }
    let mut bound_sq = close_sq.max(f32::MIN_POSITIVE);
    while bound_sq < reach_sq && count_nearer(&keys[..n], bound_sq) < k {
        bound_sq *= 1.5625;
    }
    let m = if bound_sq < reach_sq {
        // Move the keys inside to the front (the order among them does not matter, they are
        // sorted next).
        let mut m = 0;
        for r in 0..n {
            let key = keys[r];
            keys[m] = key;
            m += usize::from(key_dist(key) < bound_sq);
        }
        m
    } else {
        n
    };
    network_sort::sort_prefix(keys, m);
    m
}

/// The squared distance of a neighbour key; m².
fn key_dist(key: u64) -> f32 {
    f32::from_bits((key >> 32) as u32)
}

/// A 64-bit hash of (seed, agent, step): the SplitMix64 finaliser ([`rng::mix`]) over a
/// combination.
fn mix(seed: u64, agent: u64, step: u64) -> u64 {
    rng::mix(seed ^ agent.wrapping_mul(rng::GAMMA) ^ step.wrapping_mul(0xD1B5_4A32_D192_ED03))
}

/// The low 24 bits of `h` as a number in [0, 1).
fn unit(h: u64) -> f32 {
    (h & 0xFF_FFFF) as f32 / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests;
