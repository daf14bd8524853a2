//! Writing the world's state into a snapshot (a [`SnapshotHeader`] and one [`Body`] per robot),
//! including the uniform-grid index of bodies that lets each agent read only the cells its
//! sensing radius overlaps.

use ipc_schema::{
    Body, EpisodeState, MAX_GRID_CELLS, MAX_OPEN_TASKS, NO_TASK, SCHEMA_VERSION, SnapshotHeader,
    TaskEntry,
};

use crate::referee::World;
use scenario::DeadBody;

/// Grid geometry for a map of `size` metres and agents sensing `sensing_radius` metres: cells at
/// least one sensing radius wide (so a query touches at most 3×3 cells), at most
/// `MAX_GRID_CELLS` of them.
pub fn grid_shape(size: glam::Vec2, sensing_radius: f32) -> (f32, u32, u32) {
    let side = (MAX_GRID_CELLS as f32).sqrt();
    let cell = sensing_radius
        .max(size.x / side)
        .max(size.y / side)
        .max(1e-3);
    let cols = ((size.x / cell).ceil() as u32).clamp(1, side as u32);
    let rows = ((size.y / cell).ceil() as u32).clamp(1, side as u32);
    (cell, cols, rows)
}

impl World {
    /// Fills `out` and `bodies` (one slot per robot of the scenario; extra slots are left as
    /// they are) with the state of the current tick; `episode` tells agents whether to go on.
    pub fn write_snapshot(
        &self,
        episode: EpisodeState,
        out: &mut SnapshotHeader,
        bodies: &mut [Body],
    ) {
        let f = &self.scenario().file;
        out.schema_version = SCHEMA_VERSION;
        out.episode = episode as u8;
        out.reserved = [0; 3];
        out.tick = self.tick();
        out.time_s = self.time_s();
        out.dt = f.sim.dt_s;
        out.world_pid = std::process::id();
        out.scenario_digest = self.scenario_digest();
        let robots = self.robots();
        let robots = &robots[..robots.len().min(bodies.len())];
        out.n_bodies = robots.len() as u32;
        for (id, (r, b)) in robots.iter().zip(bodies.iter_mut()).enumerate() {
            let (claim_task, claim_tick, claim_eta_s) = match r.claim {
                Some((t, c)) => (t, c.tick, c.eta_s),
                None => (NO_TASK, 0, 0.0),
            };
            *b = Body {
                id: id as u32,
                status: r.status as u8,
                flags: if r.stale { ipc_schema::BODY_STALE } else { 0 }
                    | if r.pause_s > 0.0 {
                        ipc_schema::BODY_PAUSED
                    } else {
                        0
                    },
                reserved: [0; 2],
                position: r.position.into(),
                velocity: r.velocity.into(),
                radius: r.radius,
                task_id: r.task,
                claim_task,
                claim_eta_s,
                claim_tick,
                busy_s: r.busy_s,
                hold_cell: r.intent.hold_cell,
                nav_priority: r.intent.priority,
                moves: r.intent.moves,
                next_in_cell: 0,
            };
        }
        let open = self.book().open();
        let n = open.len().min(MAX_OPEN_TASKS);
        out.n_tasks = n as u32;
        for (&id, e) in open[..n].iter().zip(out.tasks.iter_mut()) {
            let rec = self.book().get(id).expect("open ids are in the book");
            *e = TaskEntry {
                id,
                reserved: 0,
                origin: rec.spec.origin.into(),
                destination: rec.spec.destination.into(),
                release_s: rec.release_s.unwrap_or(0.0) as f32,
                reserved2: 0,
            };
        }
        // Grid index: a list per cell, ids ascending (pushed in descending order).
        let keep_dead = f.failure.dead_body == DeadBody::Obstacle;
        let (cell, cols, rows) =
            grid_shape(self.scenario().map.size_m(), f.robots.sensing_radius_m);
        let g = &mut out.grid;
        g.origin = [0.0, 0.0];
        g.cell_size = cell;
        g.cols = cols;
        g.rows = rows;
        g.reserved = 0;
        let ncell = (cols * rows) as usize;
        let cell_of = |p: glam::Vec2| -> usize {
            let c = ((p.x / cell).floor().max(0.0) as u32).min(cols - 1);
            let r = ((p.y / cell).floor().max(0.0) as u32).min(rows - 1);
            (r * cols + c) as usize
        };
        let present = |r: &crate::referee::RobotSlot| {
            r.status.is_active() || (keep_dead && r.status == ipc_schema::BodyStatus::Failed)
        };
        g.cell_head[..ncell].fill(0);
        for (id, r) in robots.iter().enumerate().rev().filter(|(_, r)| present(r)) {
            let c = cell_of(r.position);
            bodies[id].next_in_cell = g.cell_head[c];
            g.cell_head[c] = id as u32 + 1;
        }
    }
}
