//! Optimal Reciprocal Collision Avoidance (van den Berg, Guy, Lin, Manocha, "Reciprocal n-Body
//! Collision Avoidance", ISRR 2011), the algorithm of the RVO2 library, for one robot.
//!
//! Each tick a robot turns its preferred velocity (from [`crate::nav`]) into a velocity that is
//! collision-free for the agent time horizon with respect to the neighbours it senses and for
//! the obstacle time horizon with respect to the static obstacles:
//!
//! 1. the obstacle edges within `time_horizon_obst · max_speed + radius` are taken nearest first
//!    and give hard half-planes ([`lines::obstacle_lines`]);
//! 2. the `max_neighbors` nearest neighbours closer than `neighbor_dist` (ties by id) each give a
//!    half-plane taking half the responsibility ([`lines::agent_line`]);
//! 3. [`lp::linear_program_2`] finds the permitted velocity nearest the preferred one inside the
//!    max-speed disc; when the half-planes have no common point, [`lp::linear_program_3`] keeps
//!    the obstacle lines and minimises the largest violation of the agent lines.
//!
//! The result depends only on the inputs, not on the order of `candidates` (they are sorted by
//! distance, then id), and nothing is allocated once the buffers of [`Orca`] have grown. The
//! paper's authors gave no obstacles to ORCA; RVO2 and we do.
//!
//! Failure path: non-finite own state, preferred velocity, time step or parameters give a zero
//! velocity; non-finite neighbours are ignored; a non-finite LP result gives zero.

pub mod lines;
pub mod lp;
pub mod obstacles;

use glam::Vec2;

pub use lines::Line;
pub use obstacles::{ObstacleNeighbor, ObstacleSet, ObstacleVertex};

use lines::{agent_line, obstacle_lines};
use lp::{linear_program_2, linear_program_3};

/// ORCA parameters of one robot (RVO2's per-agent settings).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrcaParams {
    /// Neighbours at least this far (centre to centre) are ignored; metres, >= 0.
    pub neighbor_dist: f32,
    /// At most this many nearest neighbours are considered.
    pub max_neighbors: usize,
    /// Horizon over which velocities are safe with respect to other agents; seconds, > 0.
    pub time_horizon: f32,
    /// Horizon over which velocities are safe with respect to obstacles; seconds, > 0 (and at
    /// least the time step, or the robot can reach a wall within one step).
    pub time_horizon_obst: f32,
    /// Own radius; metres, >= 0.
    pub radius: f32,
    /// Top speed; m/s, >= 0.
    pub max_speed: f32,
}

impl Default for OrcaParams {
    /// Example values for a 0.25 m robot at 1 m/s (RVO2's examples use similar ratios).
    fn default() -> Self {
        Self {
            neighbor_dist: 3.0,
            max_neighbors: 10,
            time_horizon: 2.0,
            time_horizon_obst: 1.0,
            radius: 0.25,
            max_speed: 1.0,
        }
    }
}

impl OrcaParams {
    /// True when every field lies in its documented range.
    pub fn is_valid(&self) -> bool {
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        let positive = |x: f32| x.is_finite() && x > 0.0;
        non_negative(self.neighbor_dist)
            && positive(self.time_horizon)
            && positive(self.time_horizon_obst)
            && non_negative(self.radius)
            && non_negative(self.max_speed)
    }
}

/// The bodies the separation guard keeps apart ([`Orca::separation_guard`]): ORCA may see
/// radii grown by a safety margin, the guard measures gaps between the true bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeparationGuard {
    /// This robot's body radius; metres, >= 0.
    pub radius: f32,
    /// Subtracted from every neighbour's radius to get its body (the margin when neighbours
    /// are given with grown radii, else 0); metres, >= 0.
    pub neighbor_shrink: f32,
}

/// Another robot as this robot senses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbor {
    /// Robot id; breaks distance ties when choosing the nearest neighbours.
    pub id: u32,
    /// Position; metres, world frame.
    pub position: Vec2,
    /// Velocity; m/s, world frame.
    pub velocity: Vec2,
    /// Radius; metres, >= 0.
    pub radius: f32,
}

/// One robot's ORCA solver, holding reusable buffers.
#[derive(Clone, Debug, Default)]
pub struct Orca {
    /// Chosen neighbours: (squared distance m², id, index into `candidates`), nearest first.
    agent_neighbors: Vec<(f32, u32, usize)>,
    /// Obstacle edges in range, nearest first.
    obstacle_neighbors: Vec<ObstacleNeighbor>,
    /// ORCA lines of the last call: obstacle lines, then agent lines.
    lines: Vec<Line>,
    /// Scratch for [`linear_program_3`].
    proj_lines: Vec<Line>,
    /// Number of obstacle lines at the front of `lines`.
    num_obst_lines: usize,
    /// True when the last call needed the LP3 fallback.
    used_lp3: bool,
    /// Set by [`Orca::compute_velocity_selected`] for one call: the neighbours are the first
    /// this many candidates.
    preselected: Option<usize>,
    /// Half-planes of the separation guard of the last call.
    guard_lines: Vec<Line>,
    /// The separation guard: `Some(g)` limits the ORCA velocity so that this robot closes no
    /// gap to a neighbour by more than half of it within the step, gaps measured between the
    /// bodies (see [`SeparationGuard`]). Neighbours doing the same never overlap at the end of a
    /// step. `None`: off (RVO2).
    pub separation_guard: Option<SeparationGuard>,
}

impl Orca {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// The ORCA lines of the last call: the obstacle lines, then the agent lines.
    pub fn lines(&self) -> &[Line] {
        &self.lines
    }

    /// Number of obstacle lines at the front of [`Orca::lines`].
    pub fn num_obstacle_lines(&self) -> usize {
        self.num_obst_lines
    }

    /// True when the last call found the ORCA half-planes infeasible and used LP3.
    pub fn used_lp3(&self) -> bool {
        self.used_lp3
    }

    /// The new velocity (m/s, `|v| <= max_speed`) of a robot at `position` (metres) moving with
    /// `velocity` (m/s) that would like `pref_velocity` (m/s), among `candidates` (the robots it
    /// senses, itself excluded) and `obstacles`, for a simulation step of `dt` seconds (> 0; used
    /// when discs already overlap).
    #[allow(clippy::too_many_arguments)]
    pub fn compute_velocity(
        &mut self,
        position: Vec2,
        velocity: Vec2,
        pref_velocity: Vec2,
        candidates: &[Neighbor],
        obstacles: &ObstacleSet,
        params: &OrcaParams,
        dt: f32,
    ) -> Vec2 {
        self.lines.clear();
        self.agent_neighbors.clear();
        self.obstacle_neighbors.clear();
        self.num_obst_lines = 0;
        self.used_lp3 = false;
        let finite_input = position.is_finite()
            && velocity.is_finite()
            && pref_velocity.is_finite()
            && dt.is_finite()
            && dt > 0.0;
        if !finite_input || !params.is_valid() {
            return Vec2::ZERO;
        }

        // Obstacle lines (hard constraints) first.
        let obstacle_range = params.time_horizon_obst * params.max_speed + params.radius;
        obstacles.query(position, obstacle_range, &mut self.obstacle_neighbors);
        obstacle_lines(
            obstacles,
            &self.obstacle_neighbors,
            position,
            velocity,
            params.radius,
            1.0 / params.time_horizon_obst,
            &mut self.lines,
        );
        self.num_obst_lines = self.lines.len();

        // Agent lines, nearest neighbour first.
        match self.preselected.take() {
            Some(nearest) => {
                let nearest = nearest.min(candidates.len()).min(params.max_neighbors);
                self.agent_neighbors.extend(
                    candidates[..nearest]
                        .iter()
                        .enumerate()
                        .map(|(k, c)| (position.distance_squared(c.position), c.id, k)),
                );
                debug_assert!(self.agent_neighbors.is_sorted_by_key(|&(d, id, _)| (d, id)));
            }
            None => self.select_neighbors(position, candidates, params),
        }
        let inv_time_horizon = 1.0 / params.time_horizon;
        let inv_time_step = 1.0 / dt;
        // Coincident agents with equal velocities: push towards where this robot wants to go.
        let fallback = pref_velocity.try_normalize().unwrap_or(Vec2::X);
        for &(_, _, k) in &self.agent_neighbors {
            let other = &candidates[k];
            self.lines.push(agent_line(
                other.position - position,
                velocity - other.velocity,
                velocity,
                params.radius + other.radius,
                inv_time_horizon,
                inv_time_step,
                fallback,
            ));
        }

        let mut result = Vec2::ZERO;
        let line_fail = linear_program_2(
            &self.lines,
            params.max_speed,
            pref_velocity,
            false,
            &mut result,
        );
        if line_fail < self.lines.len() {
            self.used_lp3 = true;
            linear_program_3(
                &self.lines,
                self.num_obst_lines,
                line_fail,
                params.max_speed,
                &mut result,
                &mut self.proj_lines,
            );
        }
        if !result.is_finite() {
            return Vec2::ZERO;
        }
        let result = result.clamp_length_max(params.max_speed);
        match self.separation_guard {
            Some(g) => self.guard(position, result, candidates, params, g, dt),
            None => result,
        }
    }

    /// The velocity nearest `velocity` that closes the gap to every neighbour by at most half
    /// within `dt` (see [`Orca::separation_guard`]). Any two robots that both keep to it end
    /// the step no closer than their radii allow: the new centre distance is at least the old
    /// one minus the two projected displacements, each at most half the gap. Zero velocity
    /// satisfies every such half-plane while the bodies do not overlap, so the guard is always
    /// feasible then.
    fn guard(
        &mut self,
        position: Vec2,
        velocity: Vec2,
        candidates: &[Neighbor],
        params: &OrcaParams,
        g: SeparationGuard,
        dt: f32,
    ) -> Vec2 {
        let reach = 2.0 * params.max_speed * dt;
        let own = g.radius;
        let shrink = g.neighbor_shrink;
        // The obstacle lines stay hard, then one half-plane per neighbour within reach.
        self.guard_lines.clear();
        self.guard_lines
            .extend_from_slice(&self.lines[..self.num_obst_lines]);
        let mut binding = false;
        for other in candidates {
            let rel = other.position - position;
            let far = own + (other.radius - shrink) + reach;
            if rel.length_squared() >= far * far {
                continue;
            }
            let d = rel.length();
            let gap = d - own - (other.radius - shrink);
            if !(gap.is_finite() && gap < reach && d > 0.0) {
                continue;
            }
            let u = rel / d;
            let limit = 0.5 * gap / dt;
            binding |= velocity.dot(u) > limit;
            // Permitted: v·u <= limit (the left of this line).
            self.guard_lines.push(Line {
                point: limit * u,
                direction: u.perp(),
            });
        }
        if !binding {
            return velocity;
        }
        let mut guarded = velocity;
        linear_program_2(
            &self.guard_lines,
            params.max_speed,
            velocity,
            false,
            &mut guarded,
        );
        if !guarded.is_finite() {
            guarded = velocity;
        }
        let guarded = guarded.clamp_length_max(params.max_speed);
        // LP2 can give up on nearly parallel, opposed lines (a robot squeezed between two
        // others): then slow down along the chosen direction until every line holds, which
        // zero velocity does whenever no bodies overlap (obstacle lines admit it too).
        let mut scale = 1.0f32;
        for line in &self.guard_lines {
            let u = -line.direction.perp();
            let limit = line.point.dot(u);
            let along = guarded.dot(u);
            if along > limit + 1e-6 {
                scale = scale.min((limit / along).max(0.0));
            }
        }
        guarded * scale
    }

    /// [`Orca::compute_velocity`] for a caller that already selected the neighbours (the crowd
    /// stepper, whose grid scan finds them nearest first): `candidates[..nearest]` must be the
    /// `max_neighbors` nearest finite candidates closer than `neighbor_dist`, in (squared
    /// distance, id) order, exactly as `compute_velocity` would choose them; the candidates
    /// after them are seen by the separation guard only. Saves the selection pass.
    #[allow(clippy::too_many_arguments)]
    pub fn compute_velocity_selected(
        &mut self,
        position: Vec2,
        velocity: Vec2,
        pref_velocity: Vec2,
        candidates: &[Neighbor],
        nearest: usize,
        obstacles: &ObstacleSet,
        params: &OrcaParams,
        dt: f32,
    ) -> Vec2 {
        self.preselected = Some(nearest);
        let v = self.compute_velocity(
            position,
            velocity,
            pref_velocity,
            candidates,
            obstacles,
            params,
            dt,
        );
        self.preselected = None;
        v
    }

    /// Keeps the `max_neighbors` candidates nearest to `position` and closer than
    /// `neighbor_dist`, ordered by (squared distance, id).
    fn select_neighbors(&mut self, position: Vec2, candidates: &[Neighbor], params: &OrcaParams) {
        let max = params.max_neighbors;
        if max == 0 {
            return;
        }
        let range_sq = params.neighbor_dist * params.neighbor_dist;
        for (k, other) in candidates.iter().enumerate() {
            let valid = other.position.is_finite()
                && other.velocity.is_finite()
                && other.radius.is_finite()
                && other.radius >= 0.0;
            if !valid {
                continue;
            }
            let dist_sq = position.distance_squared(other.position);
            if dist_sq >= range_sq {
                continue;
            }
            let key = (dist_sq, other.id);
            if self.agent_neighbors.len() == max {
                let (last_dist_sq, last_id, _) = self.agent_neighbors[max - 1];
                if (last_dist_sq, last_id) <= key {
                    continue;
                }
                self.agent_neighbors.pop();
            }
            let at = self
                .agent_neighbors
                .partition_point(|&(d, id, _)| (d, id) < key);
            self.agent_neighbors.insert(at, (dist_sq, other.id, k));
        }
    }
}

#[cfg(test)]
mod tests;
