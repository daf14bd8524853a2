//! The robot's brain: a pure function of what the robot perceives, `Brain::step(&snapshot) ->
//! AgentState`. The `agent` process wraps it with iceoryx2; the in-process simulator calls the
//! very same code for every robot — so both hosts produce the same trajectories for a seed.
//!
//! Per tick, in order:
//! 1. **Task state.** The world's booking (the snapshot's `task_id` of this robot) is the truth.
//!    A pending claim is settled with the shared claim rule over the relayed claims: if another
//!    robot wins, the claim is dropped and the robot chooses again at once.
//! 2. **Decision.** An idle robot without a claim builds the task views (path distance `k` to
//!    each open origin, task length `l`, the other robots and their busy times) and asks its
//!    [`Policy`]; the proposal becomes its claim. For policies with lazy distances (nearest,
//!    regret) `k` starts as the straight line and only chosen tasks get an exact path query
//!    (`allocator::refine`); exact values are cached while the robot stays in its cell.
//! 3. **Navigation.** The goal (claimed/booked origin, or destination once carrying) gets an A*
//!    path, kept until the goal changes, the robot is stuck or a shelf hides the next waypoint
//!    (step 4); the path gives the preferred velocity; ORCA over the neighbours inside the
//!    sensing radius (read from the snapshot's grid index) and the static obstacle edges gives
//!    the command.
//! 4. **Stuck recovery.** No progress toward the goal for [`STUCK_TICKS`] ticks → replan and, for
//!    a few ticks, rotate the preferred velocity by a deterministic angle (symmetry breaking).
//!    A robot whose straight line to its next waypoint has crossed a shelf for [`STUCK_TICKS`]
//!    ticks (ORCA pushed it past a corner) replans from where it is: pressed against the shelf,
//!    it may still creep toward its goal fast enough to count as progress.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use allocator::refine::{Context, choose_refining};
use allocator::{Claim, Policy, RobotView, TaskView, resolve};
use glam::Vec2;
use ipc_schema::{AgentState, Body, BodyStatus, NO_TASK, SCHEMA_VERSION, WorldSnapshot};
use scenario::map::GridMap;
use scenario::ScenarioFile;

use crate::nav::astar::AStar;
use crate::nav::field::DistanceField;
use crate::nav::grid::PlanningGrid;
use crate::nav::path::{GlobalPath, path_distance, plan_path};
use crate::nav::smooth::sight_line_blocked;
use crate::orca::{Neighbor, ObstacleSet, Orca, OrcaParams, SeparationGuard};

/// Ticks without progress before a robot counts as stuck.
pub const STUCK_TICKS: u64 = 24;
/// Progress below this is no progress; metres.
pub const PROGRESS_EPS_M: f32 = 0.05;
/// An idle robot yields to robots approaching within this gap (surface to surface); metres.
pub const YIELD_GAP_M: f32 = 0.4;
/// An idle robot yields to a robot faster than this that drives toward it; a busy robot slower
/// than this beside it for [`STUCK_TICKS`] is blocked, and the idle robot steps away; m/s.
pub const YIELD_MIN_SPEED: f32 = 0.05;
/// Ticks of perturbed preferred velocity after getting stuck.
pub const PERTURB_TICKS: u64 = 8;

/// Extra clearance of planned paths beyond the robot radius; metres.
pub const PLANNING_MARGIN_M: f32 = 0.1;

/// Static knowledge shared by every brain of one map: built once per process (or once for all
/// robots of an in-process simulation).
#[derive(Debug)]
pub struct NavContext {
    /// Occupancy inflated by the robot radius, for A*.
    pub grid: PlanningGrid,
    /// Obstacle polygons for ORCA.
    pub obstacles: ObstacleSet,
    /// Distance fields of open tasks' origins, shared by the brains that use this context:
    /// one per process in `dcmrta run`, one for the whole fleet in `dcmrta sim`. A field
    /// depends on the origin alone, so sharing it changes no number.
    origin_fields: Mutex<OriginFields>,
}

/// Distance fields by origin point (`f32` bits); `None` where the grid has no free cell.
type OriginFields = BTreeMap<(u32, u32), Option<SharedField>>;

/// A distance field that brains of one process extend as they ask it.
pub type SharedField = Arc<Mutex<DistanceField>>;

fn origin_key(p: [f32; 2]) -> (u32, u32) {
    (p[0].to_bits(), p[1].to_bits())
}

impl NavContext {
    /// Builds the navigation context of `map` for robots of `radius_m`. Paths are planned with
    /// [`PLANNING_MARGIN_M`] of clearance beyond the radius where the cells allow it (never so
    /// much that a one-cell aisle closes), so that string-pulled waypoints do not sit on shelf
    /// corners where ORCA's obstacle lines would hold the robot back from them.
    pub fn new(map: &GridMap, radius_m: f32) -> Self {
        let planning_radius = (radius_m + PLANNING_MARGIN_M)
            .min(0.49 * map.cell_size)
            .max(radius_m);
        let grid = PlanningGrid::new(map, planning_radius);
        Self {
            grid,
            obstacles: ObstacleSet::from_grid_map(map),
            origin_fields: Mutex::new(BTreeMap::new()),
        }
    }

    /// The distance fields of `origins`, the open tasks' (started on first use, searched as
    /// far as asked), in their order; the fields of every other origin are dropped.
    pub fn origin_fields(
        &self,
        origins: impl IntoIterator<Item = [f32; 2]>,
    ) -> Vec<Option<SharedField>> {
        let mut cache = self.origin_fields.lock().unwrap_or_else(|e| e.into_inner());
        let mut out = Vec::new();
        let mut keys = Vec::new();
        for o in origins {
            let key = origin_key(o);
            let field = cache.entry(key).or_insert_with(|| {
                DistanceField::new(&self.grid, o).map(|f| Arc::new(Mutex::new(f)))
            });
            out.push(field.clone());
            keys.push(key);
        }
        keys.sort_unstable();
        cache.retain(|k, _| keys.binary_search(k).is_ok());
        out
    }
}

/// The path oracle of one decision ([`allocator::PathOracle`]): the shared fields of the
/// snapshot's tasks, in its order, asked from the decider's and the other robots' positions.
struct FieldPaths<'a> {
    fields: &'a [Option<SharedField>],
    grid: &'a PlanningGrid,
    me: [f32; 2],
    others: &'a [RobotView],
}

impl std::fmt::Debug for FieldPaths<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FieldPaths")
            .field("tasks", &self.fields.len())
            .field("others", &self.others.len())
            .finish_non_exhaustive()
    }
}

impl allocator::PathOracle for FieldPaths<'_> {
    fn path_m(&self, task: usize, who: Option<usize>) -> f32 {
        let Some(field) = &self.fields[task] else {
            return f32::INFINITY;
        };
        let from = who.map_or(self.me, |j| self.others[j].position);
        field
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .distance_from(self.grid, from)
    }
}

/// A robot's fixed parameters, taken from the scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct BrainConfig {
    /// Robot id.
    pub id: u32,
    /// The episode's seed (for the deterministic perturbation).
    pub seed: u64,
    /// Max speed; m/s.
    pub max_speed: f32,
    /// Perception radius; metres.
    pub sensing_radius: f32,
    /// Tick length; seconds.
    pub dt: f32,
    /// ORCA parameters.
    pub orca: OrcaParams,
    /// The separation guard after ORCA, if on (`orca.separation_guard`).
    pub separation_guard: Option<SeparationGuard>,
}

impl BrainConfig {
    /// The configuration of robot `id` in scenario `f`.
    pub fn from_scenario(f: &ScenarioFile, id: u32) -> Self {
        Self {
            id,
            seed: f.seed,
            max_speed: f.robots.max_speed_mps,
            sensing_radius: f.robots.sensing_radius_m,
            dt: f.sim.dt_s,
            orca: OrcaParams {
                neighbor_dist: f.robots.sensing_radius_m,
                max_neighbors: f.orca.max_neighbors,
                time_horizon: f.orca.time_horizon_s,
                time_horizon_obst: f.orca.time_horizon_obst_s,
                // ORCA keeps a margin beyond the true radius, so the small overlaps it allows
                // when its linear program is infeasible (LP3) rarely become contacts.
                radius: f.robots.radius_m + f.orca.safety_margin_m,
                max_speed: f.robots.max_speed_mps,
            },
            // Neighbours come with their body radius from the snapshot; only ours is grown.
            separation_guard: f.orca.separation_guard.then_some(SeparationGuard {
                radius: f.robots.radius_m,
                neighbor_shrink: 0.0,
            }),
        }
    }
}

/// A task the robot claims or works on, as it saw it in the open window.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Job {
    task: u32,
    origin: Vec2,
    destination: Vec2,
    length_m: f32,
    claim_tick: u64,
    eta_s: f32,
}

/// One robot's decision-making state.
pub struct Brain {
    cfg: BrainConfig,
    nav: Arc<NavContext>,
    policy: Box<dyn Policy>,
    planner: AStar,
    orca: Orca,
    job: Option<Job>,
    path: Option<(Vec2, GlobalPath)>,
    task_length: BTreeMap<u32, f32>,
    open_ids: Vec<u32>,
    claimed_ids: Vec<u32>,
    /// Exact pickup distances `task -> (robot cell, k)`, valid while the robot stays in that
    /// cell (idle robots decide every tick from the same spot).
    pickup_cache: BTreeMap<u32, (scenario::map::Cell, f32)>,
    exact: Vec<bool>,
    origins: Vec<Vec2>,
    best_dist: f32,
    best_tick: u64,
    perturb_until: u64,
    /// Since which tick a shelf has stood between the robot and its next waypoint.
    hidden_since: Option<u64>,
    neighbors: Vec<Neighbor>,
    /// Busy neighbours slow within the yield gap of this idle robot, and since which tick.
    blocked: Vec<(u32, u64)>,
    views: Vec<TaskView>,
    others: Vec<RobotView>,
    /// The distance fields of the snapshot's tasks, for the observation's path oracle
    /// ([`allocator::Observation::paths`]).
    reach_fields: Vec<Option<SharedField>>,
    claims_lost: u64,
}

impl Brain {
    /// A brain for robot `cfg.id` that chooses tasks with `policy`.
    pub fn new(cfg: BrainConfig, nav: Arc<NavContext>, policy: Box<dyn Policy>) -> Self {
        let guard = cfg.separation_guard;
        Self {
            open_ids: Vec::new(),
            claimed_ids: Vec::new(),
            pickup_cache: BTreeMap::new(),
            exact: Vec::new(),
            origins: Vec::new(),
            cfg,
            nav,
            policy,
            planner: AStar::new(),
            orca: {
                let mut orca = Orca::default();
                orca.separation_guard = guard;
                orca
            },
            job: None,
            path: None,
            task_length: BTreeMap::new(),
            best_dist: f32::INFINITY,
            best_tick: 0,
            perturb_until: 0,
            hidden_since: None,
            neighbors: Vec::new(),
            blocked: Vec::new(),
            views: Vec::new(),
            others: Vec::new(),
            reach_fields: Vec::new(),
            claims_lost: 0,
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

    /// Who wins `task` by the claim rule, from the claims relayed in `snap` — the same
    /// computation the world makes when it books.
    pub fn claim_winner(snap: &WorldSnapshot, task: u32) -> Option<u32> {
        resolve(snap.bodies().iter().filter_map(|b| {
            let active = BodyStatus::from_u8(b.status).is_some_and(|s| s.is_active());
            (active && b.claim_task == task && (b.task_id == NO_TASK || b.task_id == task))
                .then_some(Claim {
                    robot: b.id,
                    tick: b.claim_tick,
                    eta_s: b.claim_eta_s,
                })
        }))
        .map(|c| c.robot)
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

        self.settle_task(snap, &me, status);
        if self.job.is_none() && status == BodyStatus::Idle {
            self.decide(snap, pos);
        }

        // Goal: the job's origin until picked up, then its destination.
        let goal = self.job.map(|j| {
            if status == BodyStatus::ToDelivery {
                j.destination
            } else {
                j.origin
            }
        });
        self.neighbors.clear();
        let r2 = self.cfg.sensing_radius * self.cfg.sensing_radius;
        let bodies = snap.bodies();
        snap.for_each_near(me.position, self.cfg.sensing_radius, |other| {
            if other == id {
                return;
            }
            let Some(b) = bodies.get(other as usize) else {
                return;
            };
            let p = Vec2::from(b.position);
            if p.is_finite() && p.distance_squared(pos) <= r2 {
                self.neighbors.push(Neighbor {
                    id: b.id,
                    position: p,
                    velocity: Vec2::from(b.velocity),
                    radius: b.radius,
                });
            }
        });
        let pref = match goal {
            Some(g) => {
                self.blocked.clear();
                self.preferred_velocity(snap.tick, pos, g)
            }
            None => {
                self.path = None;
                self.make_way(snap, pos)
            }
        };

        let v = self.orca.compute_velocity(
            pos,
            Vec2::from(me.velocity),
            pref,
            &self.neighbors,
            &self.nav.obstacles,
            &self.cfg.orca,
            self.cfg.dt,
        );
        let v = if v.is_finite() {
            v.clamp_length_max(self.cfg.max_speed)
        } else {
            Vec2::ZERO
        };

        out.cmd_velocity = v.into();
        if let Some(j) = self.job {
            out.claim_task = j.task;
            out.claim_tick = j.claim_tick;
            out.claim_eta_s = j.eta_s;
            let remaining = match status {
                BodyStatus::ToDelivery => pos.distance(j.destination),
                _ => pos.distance(j.origin) + j.length_m,
            };
            out.busy_s = remaining / self.cfg.max_speed;
        }
        out.decision_us = started.elapsed().as_micros().clamp(1, u32::MAX as u128) as u32;
        out
    }

    /// Reconciles the job with the world's booking and settles a pending claim by the rule.
    fn settle_task(&mut self, snap: &WorldSnapshot, me: &Body, status: BodyStatus) {
        if me.task_id != NO_TASK {
            match self.job {
                Some(j) if j.task == me.task_id => {}
                _ => {
                    // Booked to a task we do not know (we never claimed it): release it.
                    self.job = None;
                }
            }
            return;
        }
        let Some(j) = self.job else {
            return;
        };
        if status != BodyStatus::Idle {
            return;
        }
        let open = snap.tasks().iter().any(|t| t.id == j.task);
        if open {
            // Not booked yet: the world has not seen our claim (we were late). Keep it.
            return;
        }
        // The task left the window without being booked to us: delivered by us last tick
        // (then our relayed claim is gone), or won by another robot.
        let winner = Self::claim_winner(snap, j.task);
        if winner != Some(self.cfg.id) && me.claim_task == j.task {
            self.claims_lost += 1;
        }
        self.job = None;
        self.path = None;
    }

    /// Asks the policy for a task and makes the claim.
    fn decide(&mut self, snap: &WorldSnapshot, pos: Vec2) {
        let nav = Arc::clone(&self.nav);
        let lazy = self.policy.lazy_distances();
        self.open_ids.clear();
        self.open_ids.extend(snap.tasks().iter().map(|t| t.id));
        self.open_ids.sort_unstable();
        let open = &self.open_ids;
        self.pickup_cache
            .retain(|id, _| open.binary_search(id).is_ok());
        if self.task_length.len() > 4 * ipc_schema::MAX_OPEN_TASKS {
            self.task_length
                .retain(|id, _| open.binary_search(id).is_ok());
        }
        // Tasks with a relayed claim of another robot made before now: such a claim beats any
        // claim we could make (one pass over the bodies, not one per task).
        self.claimed_ids.clear();
        for b in snap.bodies() {
            if b.id != self.cfg.id
                && b.claim_tick < snap.tick
                && self.open_ids.binary_search(&b.claim_task).is_ok()
            {
                self.claimed_ids.push(b.claim_task);
            }
        }
        self.claimed_ids.sort_unstable();
        let my_cell = nav.grid.cell_of(pos);
        self.views.clear();
        self.exact.clear();
        self.origins.clear();
        for t in snap.tasks() {
            let origin = Vec2::from(t.origin);
            let destination = Vec2::from(t.destination);
            // `k`: exact if known from this cell, else the straight line (a lower bound).
            let (k, exact) = match self.pickup_cache.get(&t.id) {
                Some(&(cell, k)) if Some(cell) == my_cell => (k, true),
                _ => (pos.distance(origin), false),
            };
            let l = if lazy {
                origin.distance(destination)
            } else {
                self.task_length_of(t.id, origin, destination)
            };
            self.views.push(TaskView {
                id: t.id,
                origin: t.origin,
                destination: t.destination,
                pickup_distance_m: k,
                length_m: l,
                claimed: self.claimed_ids.binary_search(&t.id).is_ok(),
            });
            self.exact.push(exact);
            self.origins.push(origin);
        }
        self.others.clear();
        for b in snap.bodies() {
            let active = BodyStatus::from_u8(b.status).is_some_and(|s| s.is_active());
            if active && b.id != self.cfg.id {
                self.others.push(RobotView {
                    id: b.id,
                    position: b.position,
                    busy_s: b.busy_s,
                });
            }
        }
        let along_path = self.policy.wants_paths();
        if along_path {
            self.reach_fields = nav.origin_fields(snap.tasks().iter().map(|t| t.origin));
        }
        let oracle = FieldPaths {
            fields: &self.reach_fields,
            grid: &nav.grid,
            me: pos.into(),
            others: &self.others,
        };
        let ctx = Context {
            me: RobotView::idle(self.cfg.id, pos.into()),
            max_speed: self.cfg.max_speed,
            time_s: snap.time_s,
            others: &self.others,
            paths: along_path.then_some(&oracle as &dyn allocator::PathOracle),
        };
        let (planner, cache, origins) = (&mut self.planner, &mut self.pickup_cache, &self.origins);
        // Views are in snapshot order, so task i of the views is task i of the snapshot.
        let tasks = snap.tasks();
        let choice = choose_refining(
            self.policy.as_mut(),
            ctx,
            &mut self.views,
            &mut self.exact,
            |i| {
                let k = path_distance(planner, &nav.grid, pos, origins[i]).unwrap_or(f32::INFINITY);
                if let Some(cell) = my_cell {
                    cache.insert(tasks[i].id, (cell, k));
                }
                k
            },
        );
        let Some(task) = choice else {
            return;
        };
        let Some(v) = self
            .views
            .iter()
            .zip(&self.exact)
            .find(|(v, exact)| v.id == task && **exact && v.is_available())
            .map(|(v, _)| *v)
        else {
            return; // a policy bug must not become a bad claim
        };
        let length_m = self.task_length_of(task, Vec2::from(v.origin), Vec2::from(v.destination));
        self.job = Some(Job {
            task,
            origin: Vec2::from(v.origin),
            destination: Vec2::from(v.destination),
            length_m,
            claim_tick: snap.tick,
            eta_s: v.pickup_distance_m / self.cfg.max_speed,
        });
        self.path = None;
        // A claim ends the decisions until the robot is free again: let go of the fields.
        self.reach_fields.clear();
    }

    /// Path length from a task's origin to its destination, computed once per task.
    fn task_length_of(&mut self, task: u32, origin: Vec2, destination: Vec2) -> f32 {
        if let Some(&l) = self.task_length.get(&task) {
            return l;
        }
        let l = path_distance(&mut self.planner, &self.nav.grid, origin, destination)
            .unwrap_or(f32::INFINITY);
        self.task_length.insert(task, l);
        l
    }

    /// An idle robot's preferred velocity: stand still, unless a robot close by drives toward
    /// it — then step away from it at half speed, so an idle robot never blocks a pickup or
    /// delivery point it happens to stand on (a yield rule; plain ORCA would only move it
    /// half). A busy robot that is blocked does not move, so that rule misses it: a busy
    /// neighbour that stays slower than [`YIELD_MIN_SPEED`] within the gap for [`STUCK_TICKS`]
    /// is taken as blocked by us (its goal is not in the snapshot), and we step away from it
    /// too. Robots that merely pass by never trigger it, so trajectories without such a
    /// standoff are unchanged.
    fn make_way(&mut self, snap: &WorldSnapshot, pos: Vec2) -> Vec2 {
        let bodies = snap.bodies();
        let mut blocked = Vec::new();
        let mut away = Vec2::ZERO;
        for n in &self.neighbors {
            let offset = pos - n.position;
            let gap = offset.length() - n.radius - self.cfg.orca.radius;
            if gap > YIELD_GAP_M {
                continue;
            }
            let dir = offset.normalize_or(Vec2::X);
            let urgency = 1.0 - gap.max(0.0) / YIELD_GAP_M;
            if n.velocity.length_squared() >= YIELD_MIN_SPEED.powi(2) {
                if n.velocity.dot(dir) > 0.0 {
                    // Stronger the closer it is; sideways too, so we leave its line of travel.
                    let side = n.velocity.perp().normalize_or_zero();
                    let side = if side.dot(dir) >= 0.0 { side } else { -side };
                    away += (dir + side) * urgency;
                }
                continue;
            }
            let busy = bodies
                .get(n.id as usize)
                .and_then(|b| BodyStatus::from_u8(b.status))
                .is_some_and(|s| matches!(s, BodyStatus::ToPickup | BodyStatus::ToDelivery));
            if busy {
                let since = self
                    .blocked
                    .iter()
                    .find(|b| b.0 == n.id)
                    .map_or(snap.tick, |b| b.1);
                blocked.push((n.id, since));
                if snap.tick.saturating_sub(since) >= STUCK_TICKS {
                    away += dir * urgency;
                }
            }
        }
        self.blocked = blocked;
        if away == Vec2::ZERO {
            Vec2::ZERO
        } else {
            away.normalize_or_zero() * 0.5 * self.cfg.max_speed
        }
    }

    /// Plans a fresh path from `pos` to `goal`; the new path's waypoint is in sight.
    fn plan(&mut self, pos: Vec2, goal: Vec2) {
        self.path = plan_path(&mut self.planner, &self.nav.grid, pos, goal).map(|p| (goal, p));
        self.hidden_since = None;
    }

    /// Path following with replanning on goal change and stuck recovery.
    fn preferred_velocity(&mut self, tick: u64, pos: Vec2, goal: Vec2) -> Vec2 {
        let replan = match &self.path {
            Some((g, _)) => *g != goal,
            None => true,
        };
        let dist = pos.distance(goal);
        if replan || dist < self.best_dist - PROGRESS_EPS_M {
            self.best_dist = dist;
            self.best_tick = tick;
        }
        let stuck = tick.saturating_sub(self.best_tick) >= STUCK_TICKS;
        if replan || stuck {
            self.plan(pos, goal);
            if stuck {
                self.best_tick = tick;
                self.best_dist = dist;
                self.perturb_until = tick + PERTURB_TICKS;
            }
        }
        let Some((_, path)) = &mut self.path else {
            return Vec2::ZERO;
        };
        let mut v = path.preferred_velocity(&self.nav.grid, pos, self.cfg.max_speed, self.cfg.dt);
        if sight_line_blocked(&self.nav.grid, pos, path.target()) {
            let since = *self.hidden_since.get_or_insert(tick);
            if tick.saturating_sub(since) >= STUCK_TICKS {
                self.plan(pos, goal);
                let Some((_, path)) = &mut self.path else {
                    return Vec2::ZERO;
                };
                v = path.preferred_velocity(&self.nav.grid, pos, self.cfg.max_speed, self.cfg.dt);
            }
        } else {
            self.hidden_since = None;
        }
        if tick < self.perturb_until && v != Vec2::ZERO {
            // Deterministic symmetry breaking: rotate by ±(20..60)° from (seed, id, tick).
            let h = splitmix(self.cfg.seed ^ ((self.cfg.id as u64) << 32) ^ tick);
            let sign = if h & 1 == 0 { 1.0 } else { -1.0 };
            let angle = sign * (20.0 + (h >> 1) as f32 / (u64::MAX >> 1) as f32 * 40.0);
            Vec2::from_angle(angle.to_radians()).rotate(v)
        } else {
            v
        }
    }
}

fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use scenario::{Overrides, Scenario};

    /// Robot 0 idle at an open spot of the quick scenario's map, robot 1 standing still 0.05 m
    /// (surface to surface) east of it with status `other`; both in one grid cell.
    fn standoff(other: BodyStatus, tick: u64) -> Box<WorldSnapshot> {
        let mut snap = WorldSnapshot::boxed();
        snap.tick = tick;
        snap.dt = 0.25;
        snap.n_bodies = 2;
        let at = |id: u32, status: BodyStatus, x: f32| Body {
            id,
            status: status as u8,
            position: [x, 20.25],
            radius: 0.125,
            task_id: NO_TASK,
            claim_task: NO_TASK,
            ..Body::default()
        };
        snap.bodies[0] = at(0, BodyStatus::Idle, 20.25);
        snap.bodies[1] = at(1, other, 20.25 + 0.3);
        let g = &mut snap.grid;
        g.origin = [0.0, 0.0];
        g.cell_size = 100.0;
        g.cols = 1;
        g.rows = 1;
        g.cell_start[0] = 0;
        g.cell_start[1] = 2;
        g.items[0] = 0;
        g.items[1] = 1;
        snap
    }

    fn idle_brain() -> Brain {
        brain_on("quick.toml")
    }

    /// Robot 0 of `scenarios/{scenario}`, choosing with `nearest`.
    fn brain_on(scenario: &str) -> Brain {
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios")
            .join(scenario);
        let s = Scenario::load(&file, &Overrides::default()).unwrap();
        let nav = Arc::new(NavContext::new(&s.map, s.file.robots.radius_m));
        let policy = allocator::build("nearest", None).unwrap();
        Brain::new(BrainConfig::from_scenario(&s.file, 0), nav, policy)
    }

    #[test]
    fn an_idle_robot_steps_away_from_a_busy_robot_it_blocks_but_not_at_once() {
        let mut brain = idle_brain();
        let open = standoff(BodyStatus::Idle, 0);
        assert!(
            open.bodies().iter().all(|b| brain
                .nav
                .grid
                .cell_of(Vec2::from(b.position))
                .is_some_and(|c| brain.nav.grid.is_free(c))),
            "the test spot must be free space"
        );
        for tick in 0..STUCK_TICKS + 8 {
            let v = Vec2::from(
                brain
                    .step(&standoff(BodyStatus::ToDelivery, tick))
                    .cmd_velocity,
            );
            if tick < STUCK_TICKS {
                // A busy robot that just slowed beside us: stay put.
                assert!(v.length() < 1e-3, "tick {tick}: moved {v}");
            } else {
                // Blocked for STUCK_TICKS: step away, i.e. west, away from it.
                assert!(v.x < -0.1, "tick {tick}: {v}");
            }
        }
    }

    #[test]
    fn an_idle_robot_does_not_step_away_from_an_idle_neighbour() {
        let mut brain = idle_brain();
        for tick in 0..STUCK_TICKS * 3 {
            let v = Vec2::from(brain.step(&standoff(BodyStatus::Idle, tick)).cmd_velocity);
            assert!(v.length() < 1e-3, "tick {tick}: moved {v}");
        }
    }

    /// tight-100, regret, seed 20 (before this rule): a carrier pushed 0.3 m north past the gap
    /// in a shelf row it meant to pass through pressed on the shelf toward its hidden waypoint,
    /// crept north along it fast enough to count as progress and took 335 s for a 30 m delivery.
    /// Records the answers of every observation's path oracle, every pair asked; claims nothing.
    struct PathRecorder {
        wants_paths: bool,
        seen: Arc<std::sync::Mutex<Vec<Option<Vec<f32>>>>>,
    }

    impl Policy for PathRecorder {
        fn name(&self) -> &'static str {
            "path-recorder"
        }

        fn choose(&mut self, obs: &allocator::Observation) -> Option<u32> {
            // Every pair asked, in the table's layout.
            let table = obs.paths.map(|p| {
                (0..obs.tasks.len())
                    .flat_map(|t| {
                        std::iter::once(None)
                            .chain((0..obs.others.len()).map(Some))
                            .map(move |who| p.path_m(t, who))
                    })
                    .collect()
            });
            self.seen.lock().unwrap().push(table);
            None
        }

        fn wants_paths(&self) -> bool {
            self.wants_paths
        }
    }

    #[test]
    fn a_policy_that_wants_paths_gets_every_robots_path_distance_to_every_origin() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/tight-10.toml");
        let s = Scenario::load(&file, &Overrides::default()).unwrap();
        let nav = Arc::new(NavContext::new(&s.map, s.file.robots.radius_m));
        let grid = &nav.grid;
        // Four free cells far apart: the two robots and the two origins.
        let free: Vec<Vec2> = (0..grid.height())
            .flat_map(|r| (0..grid.width()).map(move |c| (c, r)))
            .filter(|&c| grid.is_free(c))
            .map(|c| grid.cell_center(c))
            .collect();
        let pick = |f: f32| free[((free.len() - 1) as f32 * f) as usize];
        let (me, other) = (pick(0.1), pick(0.9));
        let origins = [pick(0.35), pick(0.6)];
        let mut snap = WorldSnapshot::boxed();
        snap.tick = 1;
        snap.dt = 0.25;
        snap.n_bodies = 2;
        for (id, p) in [(0u32, me), (1, other)] {
            snap.bodies[id as usize] = Body {
                id,
                status: BodyStatus::Idle as u8,
                position: p.into(),
                radius: 0.125,
                task_id: NO_TASK,
                claim_task: NO_TASK,
                ..Body::default()
            };
        }
        snap.n_tasks = 2;
        for (i, o) in origins.iter().enumerate() {
            snap.tasks[i] = ipc_schema::TaskEntry {
                id: 5 + i as u32,
                origin: (*o).into(),
                destination: me.into(),
                reserved: 0,
                release_s: 0.0,
                reserved2: 0,
            };
        }
        for want_table in [true, false] {
            let seen = Arc::new(std::sync::Mutex::new(Vec::new()));
            let policy = Box::new(PathRecorder {
                wants_paths: want_table,
                seen: Arc::clone(&seen),
            });
            let mut brain = Brain::new(
                BrainConfig::from_scenario(&s.file, 0),
                Arc::clone(&nav),
                policy,
            );
            brain.decide(&snap, me);
            brain.decide(&snap, me); // the second decision reads the kept fields
            let seen = seen.lock().unwrap();
            assert_eq!(seen.len(), 2);
            for table in seen.iter() {
                if !want_table {
                    assert!(table.is_none(), "no table wanted");
                    continue;
                }
                let table = table
                    .as_ref()
                    .expect("a table for a policy that wants paths");
                assert_eq!(table.len(), 2 * 2);
                for (i, o) in origins.iter().enumerate() {
                    let mut field = DistanceField::new(grid, (*o).into()).unwrap();
                    for (j, p) in [me, other].iter().enumerate() {
                        let d = table[i * 2 + j];
                        assert_eq!(d, field.distance_from(grid, (*p).into()));
                        assert!(d.is_finite() && d >= o.distance(*p) - 1e-4);
                    }
                }
            }
        }
    }

    #[test]
    fn a_robot_whose_waypoint_went_behind_a_shelf_replans() {
        let mut brain = brain_on("tight-10.toml");
        let goal = Vec2::new(1.25, 29.25);
        // Planned from the east, through the gap (shelf cells x 3..4 m, gap y 15..16.5 m), and
        // followed to the gap's mouth ...
        brain.preferred_velocity(0, Vec2::new(14.82, 8.82), goal);
        for _ in 0..4 {
            brain.preferred_velocity(0, Vec2::new(4.3, 15.3), goal);
        }
        let grid = &brain.nav.grid;
        let waypoint = brain.path.as_ref().unwrap().1.target();
        assert!(
            waypoint.x < 3.0,
            "the plan goes west through the gap: {waypoint}"
        );
        // ... then pressed north beside the shelf, creeping on: progress, but no sight.
        let creep = |tick: u64| Vec2::new(4.175, 16.8 + 0.004 * tick as f32);
        assert!(sight_line_blocked(grid, creep(1), waypoint));
        for tick in 1..=STUCK_TICKS + 2 {
            let pref = brain.preferred_velocity(tick, creep(tick), goal);
            let target = brain.path.as_ref().unwrap().1.target();
            let blocked = sight_line_blocked(&brain.nav.grid, creep(tick), target);
            // The creep counts as progress: the stuck rule never fires.
            assert_eq!(brain.perturb_until, 0, "tick {tick}");
            if tick < 1 + STUCK_TICKS {
                assert_eq!(target, waypoint, "tick {tick}: replanned too early");
                assert!(blocked);
            } else {
                assert!(
                    !blocked,
                    "tick {tick}: still heading into the shelf for {target}"
                );
                let to = (target - creep(tick)).normalize();
                assert!(
                    pref.normalize().dot(to) > 0.99,
                    "tick {tick}: {pref} not toward {target}"
                );
            }
        }
    }
}
