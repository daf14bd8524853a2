//! The brain's motion on the grid protocol (`navigation.mode = "grid"`, see [`crate::grid`]):
//! the protocol gives the cell to hold, the robot drives straight to its centre, and ORCA with a
//! one-tick horizon against abnormally close neighbours stays on as the safety layer.

use glam::Vec2;
use ipc_schema::{AgentState, Body, WorldSnapshot};

use super::Brain;
use crate::orca::{Neighbor, OrcaParams};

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
        // Safety layer: only neighbours closer than the protocol ever lets two robots come
        // (`cell/√2` between centres), with a one-tick horizon.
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
        let params = OrcaParams {
            time_horizon: dt,
            time_horizon_obst: dt,
            ..self.cfg.orca
        };
        let v = self.orca.compute_velocity(
            pos,
            Vec2::from(me.velocity),
            want,
            &near,
            &self.nav.obstacles,
            &params,
            dt,
        );
        if v.is_finite() {
            v.clamp_length_max(self.cfg.max_speed)
        } else {
            Vec2::ZERO
        }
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
