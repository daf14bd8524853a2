//! The robot's brain: a pure function of what the robot perceives, `Brain::step(&snapshot) ->
//! AgentState`. The `agent` process wraps it with iceoryx2; the in-process simulator calls the
//! very same code for every robot — so both hosts produce the same trajectories for a seed.
//!
//! Per tick, in order:
//! 1. **Task state** (`tasks.rs`). The world's booking (the snapshot's `task_id` of this robot)
//!    is the truth. A pending claim is settled with the shared claim rule over the relayed
//!    claims: if another robot wins, the claim is dropped and the robot chooses again at once.
//! 2. **Decision** (`decision.rs`). An idle robot without a claim builds the task views (path
//!    distance `k` to each open origin, task length `l`, the other robots and their busy times)
//!    and asks its [`Policy`]; the proposal becomes its claim. For policies with lazy distances
//!    (nearest, regret) `k` starts as the straight line and only chosen tasks get an exact path
//!    query (`allocator::refine`); exact values are cached while the robot stays in its cell.
//!    In a realtime agent process the decision runs beside the tick, in a thread of its own
//!    (`beside.rs`, [`Brain::decide_beside_the_tick`]); lockstep and `sim` decide in the tick.
//! 3. **Navigation** (`motion.rs`). The goal (claimed/booked origin, or destination once
//!    carrying) gets an A* path, kept until the goal changes, the robot is stuck or a shelf
//!    hides the next waypoint (step 4); the path gives the preferred velocity; ORCA over the
//!    neighbours inside the sensing radius (read from the snapshot's grid index) and the static
//!    obstacle edges gives the command. An idle robot stands still unless it has to make way.
//!    In grid navigation (`grid_motion.rs`) the goal goes to the grid protocol instead
//!    ([`crate::grid`]): it gives the cell to hold next, the robot drives to its centre, ORCA
//!    is only the safety layer, and steps 3's path and 4 are not used.
//! 4. **Stuck recovery** (`motion.rs`). No progress toward the goal for [`STUCK_TICKS`] ticks →
//!    replan and, for a few ticks, rotate the preferred velocity by a deterministic angle
//!    (symmetry breaking). A robot whose straight line to its next waypoint has crossed a shelf
//!    for [`STUCK_TICKS`] ticks (ORCA pushed it past a corner) replans from where it is: pressed
//!    against the shelf, it may still creep toward its goal fast enough to count as progress.
//!
//! What the brains of one map share — the planning grid, the obstacle edges, the origins'
//! distance fields — is the [`NavContext`] (`nav_context.rs`); a robot's fixed parameters are its
//! [`BrainConfig`] (`config.rs`).

mod beside;
mod config;
mod decision;
#[cfg(test)]
mod fixtures;
mod grid_motion;
mod motion;
mod nav_context;
mod tasks;

use std::sync::Arc;
use std::time::Instant;

use allocator::Policy;
use glam::Vec2;
use ipc_schema::{AgentState, BodyStatus, SCHEMA_VERSION, WorldSnapshot};

pub use beside::{BesideStats, DECISION_WAIT};
pub use config::BrainConfig;
pub use motion::{PERTURB_TICKS, PROGRESS_EPS_M, STUCK_TICKS, YIELD_GAP_M, YIELD_MIN_SPEED};
pub use nav_context::{NavContext, PLANNING_MARGIN_M, PlannerLease, SharedField};

use crate::grid::GridNav;
use crate::nav::path::GlobalPath;
use crate::orca::{Neighbor, Orca};
use beside::Beside;
use decision::{Decider, DecisionConfig};
use tasks::Job;

/// Where a robot's decisions run.
enum Deciding {
    /// In the tick: the answer waits for the decision (lockstep runs, `sim`).
    Here(Box<Decider>),
    /// Beside the tick, in a thread of its own (realtime agent processes, [`beside`]).
    Beside(Box<Beside>),
    /// Between the two while the decider moves into its thread (and for good if that failed).
    Moving,
}

/// One robot's decision-making state.
pub struct Brain {
    cfg: BrainConfig,
    nav: Arc<NavContext>,
    deciding: Deciding,
    orca: Orca,
    job: Option<Job>,
    path: Option<(Vec2, GlobalPath)>,
    best_dist: f32,
    best_tick: u64,
    perturb_until: u64,
    /// Since which tick a shelf has stood between the robot and its next waypoint.
    hidden_since: Option<u64>,
    neighbors: Vec<Neighbor>,
    /// Busy neighbours slow within the yield gap of this idle robot, and since which tick.
    blocked: Vec<(u32, u64)>,
    claims_lost: u64,
    /// This robot's side of the grid protocol (used in grid navigation only).
    grid: GridNav,
}

impl Brain {
    /// A brain for robot `cfg.id` that chooses tasks with `policy`.
    pub fn new(cfg: BrainConfig, nav: Arc<NavContext>, policy: Box<dyn Policy>) -> Self {
        let guard = cfg.separation_guard;
        let decider = Decider::new(
            DecisionConfig {
                id: cfg.id,
                max_speed: cfg.max_speed,
                grid: cfg.grid,
            },
            Arc::clone(&nav),
            policy,
        );
        Self {
            cfg,
            nav,
            deciding: Deciding::Here(Box::new(decider)),
            orca: {
                let mut orca = Orca::default();
                orca.separation_guard = guard;
                orca
            },
            job: None,
            path: None,
            best_dist: f32::INFINITY,
            best_tick: 0,
            perturb_until: 0,
            hidden_since: None,
            neighbors: Vec::new(),
            blocked: Vec::new(),
            claims_lost: 0,
            grid: GridNav::default(),
        }
    }

    /// The robot's id.
    pub fn id(&self) -> u32 {
        self.cfg.id
    }

    /// How many of this robot's claims another robot won.
    pub fn claims_lost(&self) -> u64 {
        self.claims_lost
    }

    /// Runs this robot's decisions beside the tick from now on, in a thread of their own that
    /// the tick waits for at most `budget` (`brain/beside.rs`): for realtime agent processes.
    /// Lockstep and `sim` keep deciding in the tick, so that their results never depend on
    /// timing.
    pub fn decide_beside_the_tick(&mut self, budget: std::time::Duration) -> std::io::Result<()> {
        match std::mem::replace(&mut self.deciding, Deciding::Moving) {
            // A thread that cannot be made takes the decider with it: the robot cannot decide
            // any more, and the caller stops with the error.
            Deciding::Here(d) => {
                self.deciding = Deciding::Beside(Box::new(Beside::start(*d, budget)?))
            }
            other => self.deciding = other,
        }
        Ok(())
    }

    /// What deciding beside the tick did, if this brain does.
    pub fn beside_stats(&self) -> Option<BesideStats> {
        match &self.deciding {
            Deciding::Beside(b) => Some(b.stats()),
            _ => None,
        }
    }

    /// One decision in the tick, or a poll of the one beside it: the job to claim, if any.
    fn decide(&mut self, snap: &WorldSnapshot, pos: Vec2) -> Option<Job> {
        match &mut self.deciding {
            Deciding::Here(d) => d.decide(snap, pos),
            Deciding::Beside(b) => b.poll(snap, pos, self.cfg.id),
            Deciding::Moving => None,
        }
    }

    /// One tick: reads the snapshot, returns this robot's answer.
    pub fn step(&mut self, snap: &WorldSnapshot) -> AgentState {
        let started = Instant::now();
        let id = self.cfg.id;
        let mut out = AgentState {
            schema_version: SCHEMA_VERSION,
            robot_id: id,
            tick: snap.tick,
            ..AgentState::default()
        };
        let Some(me) = snap.bodies().get(id as usize).copied() else {
            return out;
        };
        let status = BodyStatus::from_u8(me.status).unwrap_or(BodyStatus::Failed);
        out.status = status as u8;
        if !status.is_active() {
            self.job = None;
            self.path = None;
            return out;
        }
        let pos = Vec2::from(me.position);

        // 1-2. Task state, then a decision if free.
        self.settle_task(snap, &me, status);
        if self.job.is_none() && status == BodyStatus::Idle {
            if let Some(job) = self.decide(snap, pos) {
                self.job = Some(job);
                self.path = None;
            }
        } else if let Deciding::Beside(b) = &mut self.deciding {
            b.forget();
        }
        // 3-4. Navigation and stuck recovery.
        out.cmd_velocity = self.command(snap, &me, status).into();
        self.answer_job(&mut out, status, pos);
        self.answer_grid(&mut out);
        out.decision_us = started.elapsed().as_micros().clamp(1, u32::MAX as u128) as u32;
        out
    }
}
