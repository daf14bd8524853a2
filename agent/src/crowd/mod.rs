//! The crowd stepper: many agents with fixed goals, each running the robot's own ORCA
//! ([`crate::orca`]) against the neighbours found by a [`SpatialGrid`] rebuilt every step. It
//! plays the reference ORCA experiments (RVO2's Circle and Blocks, `scenario::goals`) for
//! `dcmrta sim` and the navigation benchmarks.
//!
//! One step has two phases, as a multi-process fleet has: every agent computes its new velocity
//! from the same immutable snapshot (positions, velocities, the grid), then all velocities are
//! committed and integrated. Phase 1 is split over threads by agent index; since an agent's
//! result depends on the snapshot alone (its random draws are a hash of seed, agent and step),
//! one and two threads give bit-identical trajectories. Phase 1 is `plan` (with the neighbour
//! keys of `nearest` and the seeded draws of `hash`), phase 2 `commit`, the threads `threads`;
//! `solids` measures penetration.
//!
//! Beyond RVO2:
//! - **Safety margin**: ORCA sees every radius grown by `safety_margin_m`, so the small
//!   overlaps it tolerates when its half-planes are infeasible (LP3) fall into the margin
//!   instead of onto the bodies.
//! - **Separation guard** ([`Orca::separation_guard`](crate::orca::Orca::separation_guard)):
//!   after ORCA, each agent closes no gap to a neighbour by more than half within the step, so
//!   bodies never overlap at a step (RVO2 lets them overlap by up to a third of the radius on
//!   Circle).
//! - **Stuck recovery**: an agent not at its goal that got closer to it by less than
//!   `stuck_fraction` of what it could have over a window is stuck for the next window: it veers
//!   to the right of its goal direction (the same side for everyone, so the biases of a
//!   symmetric jam add up to a rotation instead of cancelling), and a seeded half of the stuck
//!   also back off, making room for the others. This breaks the deadlocks ORCA is known for,
//!   and slides an agent along a wall that stands square across its way.
//! - **Measurements**: the minimum centre distance among agents at every step (through the
//!   same grid queries), and the deepest penetration of any agent into a solid obstacle.

mod commit;
mod hash;
mod nearest;
mod network_sort;
mod plan;
mod solids;
pub mod spatial;
mod threads;

use glam::Vec2;

use crate::orca::{ObstacleSet, OrcaParams};
pub use spatial::SpatialGrid;

#[cfg(test)]
use crate::orca::{Neighbor, Orca, SeparationGuard};
use plan::Worker;
use solids::Solid;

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
    /// The stuck recovery on or off (off: no agent ever gets a sideways bias).
    pub stuck_recovery: bool,
    /// Limit every velocity so that no step closes more than half of any gap
    /// ([`Orca::separation_guard`](crate::orca::Orca::separation_guard)): bodies never overlap
    /// at a step.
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

/// Grid cells are this fraction of the neighbour distance: small enough that the ring scan
/// stops after a few rings in a crowd, large enough that an empty neighbourhood costs little.
const GRID_CELL_FRACTION: f32 = 0.5;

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
            .map(|p| Solid::new(p))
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
}

#[cfg(test)]
mod tests;
