//! The brain's motion on the grid protocol (`navigation.mode = "grid"`, see [`crate::grid`]):
//! the protocol gives the cell to hold, the robot drives straight to its centre, and a safety
//! layer against abnormally close neighbours slows it down (never turns it) so that it touches
//! none of them within the tick.

use glam::Vec2;
use ipc_schema::{AgentState, Body, WorldSnapshot};

use super::Brain;
use crate::orca::Neighbor;

impl Brain {
    /// The commanded velocity of robot `me` heading for `goal` (none while idle) on the grid
    /// protocol; the neighbours must have been sensed.
    pub(super) fn grid_command(
        &mut self,
        snap: &WorldSnapshot,
        me: &Body,
        goal: Option<Vec2>,
    ) -> Vec2 {
        let pos = Vec2::from(me.position);
        let target = self.grid.step(
            &self.nav.cells,
            snap,
            me,
            goal,
            self.cfg.seed,
            &self.nav.grid_share,
        );
        let dt = self.cfg.dt;
        let want = ((target - pos) / dt).clamp_length_max(self.cfg.max_speed);
        // Safety layer: neighbours closer than the protocol ever lets two robots come
        // (`cell/√2` between centres). It only slows the robot down along the move the protocol
        // gave it, never turns it: a robot pushed off its line would drive into cells granted
        // to others.
        let close = self.nav.cells.cell_size() * std::f32::consts::FRAC_1_SQRT_2 * 0.95;
        let near: Vec<Neighbor> = self
            .neighbors
            .iter()
            .filter(|n| n.position.distance(pos) < close)
            .copied()
            .collect();
        if near.is_empty() {
            return want;
        }
        want * safe_fraction(pos, want, me.radius, &near, dt)
    }

    /// Writes the grid protocol's intent into the answer (nothing in free navigation).
    pub(super) fn answer_grid(&self, out: &mut AgentState) {
        if self.cfg.grid {
            let i = self.grid.intent();
            out.hold_cell = i.hold_cell;
            out.nav_priority = i.priority;
            out.moves = i.moves;
        }
    }
}

/// The largest of 1, 3/4, 1/2, 1/4 of `velocity` with which a disc of `radius` at `pos` touches
/// none of `near` within the next `dt` seconds, each going on at its own velocity; 0 when none
/// does. Discs that already touch may only move apart.
pub fn safe_fraction(pos: Vec2, velocity: Vec2, radius: f32, near: &[Neighbor], dt: f32) -> f32 {
    let clear = |v: Vec2| {
        near.iter().all(|n| {
            let p0 = n.position - pos;
            let w = n.velocity - v;
            let reach = radius + n.radius;
            if p0.length_squared() < reach * reach {
                // Touching already: the gap must not shrink.
                return p0.dot(w) >= 0.0;
            }
            let t = if w.length_squared() > 0.0 {
                (-p0.dot(w) / w.length_squared()).clamp(0.0, dt)
            } else {
                0.0
            };
            (p0 + w * t).length_squared() >= reach * reach
        })
    };
    [1.0, 0.75, 0.5, 0.25]
        .into_iter()
        .find(|&s| clear(velocity * s))
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn n(x: f32, y: f32, vx: f32, vy: f32) -> Neighbor {
        Neighbor {
            id: 1,
            position: Vec2::new(x, y),
            velocity: Vec2::new(vx, vy),
            radius: 0.125,
        }
    }

    #[test]
    fn the_safety_layer_slows_down_before_a_standing_robot_and_never_turns() {
        let v = Vec2::new(1.0, 0.0);
        // Standing 0.4 m ahead, a gap of 0.15 m: full speed (0.25 m a tick) and 3/4 touch it,
        // half speed does not.
        assert_eq!(
            safe_fraction(Vec2::ZERO, v, 0.125, &[n(0.4, 0.0, 0.0, 0.0)], 0.25),
            0.5
        );
        // Touching it already: no step toward it at all, but backing off is fine.
        assert_eq!(
            safe_fraction(Vec2::ZERO, v, 0.125, &[n(0.25, 0.0, 0.0, 0.0)], 0.25),
            0.0
        );
        assert_eq!(
            safe_fraction(Vec2::ZERO, -v, 0.125, &[n(0.25, 0.0, 0.0, 0.0)], 0.25),
            1.0
        );
        // One driving away as fast: full speed.
        assert_eq!(
            safe_fraction(Vec2::ZERO, v, 0.125, &[n(0.3, 0.0, 1.0, 0.0)], 0.25),
            1.0
        );
        // Beside the line of travel, clear of it: full speed.
        assert_eq!(
            safe_fraction(Vec2::ZERO, v, 0.125, &[n(0.2, 0.3, 0.0, 0.0)], 0.25),
            1.0
        );
    }
}
