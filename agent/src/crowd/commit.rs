//! Phase 2 of a step: adopt the planned velocities, integrate, fold the figures, run the stuck
//! detector (veer right, a seeded half backing off), rebuild the grid.

use glam::Vec2;

use super::hash::mix;
use super::{CrowdStats, Ctx, GRID_CELL_FRACTION, Planned, Snapshot};

impl Ctx<'_> {
    /// Phase 2: adopt the planned velocities, integrate, fold the figures, update the stuck
    /// detector, rebuild the grid.
    pub(super) fn commit(&self, snap: &mut Snapshot, parts: &[&[Planned]], stats: &mut CrowdStats) {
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
        if cfg.stuck_recovery && snap.step.is_multiple_of(cfg.stuck_window as u64) {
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
