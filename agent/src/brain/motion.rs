//! The brain's motion side: the goal's path and the preferred velocity along it (replanning on
//! a new goal, the stuck rule with its seeded perturbation, the hidden-waypoint rule), the yield
//! rule of an idle robot, and ORCA over the sensed neighbours turning it into the command.

use allocator::rng::SplitMix64;
use glam::Vec2;
use ipc_schema::{Body, BodyStatus, WorldSnapshot};

use super::Brain;
use crate::nav::path::plan_path;
use crate::nav::smooth::sight_line_blocked;
use crate::orca::Neighbor;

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

impl Brain {
    /// The commanded velocity of an active robot `me` in status `status`: toward the job's goal
    /// along its path, or out of the way when it has none, made safe by ORCA against the
    /// neighbours in the sensing radius and the obstacle edges, at most the max speed.
    pub(super) fn command(&mut self, snap: &WorldSnapshot, me: &Body, status: BodyStatus) -> Vec2 {
        let pos = Vec2::from(me.position);
        let goal = self.job.map(|j| j.goal(status));
        self.sense_neighbors(snap, me);
        if self.cfg.grid {
            return self.grid_command(snap, me, goal);
        }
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
        if v.is_finite() {
            v.clamp_length_max(self.cfg.max_speed)
        } else {
            Vec2::ZERO
        }
    }

    /// The bodies within the sensing radius of `me`, read from the snapshot's grid index.
    fn sense_neighbors(&mut self, snap: &WorldSnapshot, me: &Body) {
        let id = self.cfg.id;
        let pos = Vec2::from(me.position);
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
        self.path =
            plan_path(&mut self.nav.planner(), &self.nav.grid, pos, goal).map(|p| (goal, p));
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
            let h = SplitMix64::new(self.cfg.seed ^ ((self.cfg.id as u64) << 32) ^ tick).next_u64();
            let sign = if h & 1 == 0 { 1.0 } else { -1.0 };
            let angle = sign * (20.0 + (h >> 1) as f32 / (u64::MAX >> 1) as f32 * 40.0);
            Vec2::from_angle(angle.to_radians()).rotate(v)
        } else {
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;

    use super::*;
    use crate::brain::{BrainConfig, NavContext};
    use ipc_schema::{NO_TASK, SnapshotBuffer};
    use scenario::{Overrides, Scenario};

    /// Robot 0 idle at an open spot of the quick scenario's map, robot 1 standing still 0.05 m
    /// (surface to surface) east of it with status `other`; both in one grid cell.
    fn standoff(other: BodyStatus, tick: u64) -> SnapshotBuffer {
        let mut snap = SnapshotBuffer::new(2);
        snap.header.tick = tick;
        snap.header.dt = 0.25;
        snap.header.n_bodies = 2;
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
        snap.bodies[0].next_in_cell = 2;
        let g = &mut snap.header.grid;
        g.origin = [0.0, 0.0];
        g.cell_size = 100.0;
        g.cols = 1;
        g.rows = 1;
        g.cell_head[0] = 1;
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
        let policy = allocator::by_name("nearest").unwrap();
        Brain::new(BrainConfig::from_scenario(&s.file, 0), nav, policy)
    }

    #[test]
    fn an_idle_robot_steps_away_from_a_busy_robot_it_blocks_but_not_at_once() {
        let mut brain = idle_brain();
        let open = standoff(BodyStatus::Idle, 0);
        assert!(
            open.view().bodies().iter().all(|b| brain
                .nav
                .grid
                .cell_of(Vec2::from(b.position))
                .is_some_and(|c| brain.nav.grid.is_free(c))),
            "the test spot must be free space"
        );
        for tick in 0..STUCK_TICKS + 8 {
            let v = Vec2::from(
                brain
                    .step(&standoff(BodyStatus::ToDelivery, tick).view())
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
            let v = Vec2::from(
                brain
                    .step(&standoff(BodyStatus::Idle, tick).view())
                    .cmd_velocity,
            );
            assert!(v.length() < 1e-3, "tick {tick}: moved {v}");
        }
    }

    /// tight-100, regret, seed 20 (before this rule): a carrier pushed 0.3 m north past the gap
    /// in a shelf row it meant to pass through pressed on the shelf toward its hidden waypoint,
    /// crept north along it fast enough to count as progress and took 335 s for a 30 m delivery.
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
