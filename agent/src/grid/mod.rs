//! Grid navigation (`[navigation] mode = "grid"`): a decentralized coordination layer between
//! the goal and ORCA for narrow, crowded maps, where free ORCA jams at doors, in corridors and
//! in dead ends.
//!
//! Every robot on the protocol publishes, in its state, the cell it **holds** (the one it stands
//! on or drives to), its **priority** (0 while idle; a busy robot's grows with the ticks since
//! its goal was set, as in PIBT) and its **preference over the five moves** from the held cell
//! (by breadth-first distance to its goal; an idle robot's, toward the nearest parking cell, one
//! with at least three free sides, so idle robots leave corridors and dead ends). The world
//! relays these unchanged.
//!
//! Each tick, a robot that has arrived on its held cell (a *mover*) takes the group of movers
//! linked to it by cells at most two moves apart (robots farther apart cannot compete for a
//! cell in one step), read from the snapshot's index around each member
//! ([`READ_RADIUS_CELLS`]), and evaluates one step of PIBT with
//! its rule for dead ends ([`pibt`]) over that group from the snapshot: every member gets
//! the same answer, so no two robots take one cell, and none swaps with another. Robots still
//! driving to their cell are not movers: their cell and the one they stand on are blocked. The
//! robot then holds its new cell and drives straight to its centre at up to its max speed.
//!
//! Moving cell to cell on a 4-connected grid without vertex or swap conflicts keeps two robot
//! centres at least `cell/√2` apart; the scenario check (`navigation.mode`) requires that to
//! exceed the two radii, so the protocol alone keeps bodies apart. ORCA stays on as the safety
//! layer with a one-tick horizon against neighbours closer than that, which consistent grid
//! motion never produces (a late or stalled robot can).

pub mod fields;
pub mod graph;
pub mod ids;
pub mod pibt;
pub mod pockets;
mod step_cache;

use allocator::rng::mix;
use glam::Vec2;
use ipc_schema::{BODY_PAUSED, BODY_STALE, Body, BodyStatus, NO_CELL, WorldSnapshot};

pub use fields::{CellField, FieldCache, SharedCellField};
pub use graph::{CellGraph, MOVES, Move, pack_moves, unpack_moves};
pub use step_cache::{READ_RADIUS_CELLS, StepCache};

/// A robot within this fraction of a cell of its held cell's centre has arrived there.
pub const SETTLE_FRACTION: f32 = 0.05;

/// A body within this fraction of a cell of a cell's centre stands in it (`someone_at`).
pub const OCCUPIED_FRACTION: f32 = 0.35;

/// What a robot publishes about its next move (the wire fields of
/// [`ipc_schema::AgentState`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Intent {
    /// The cell it holds; [`NO_CELL`] if none.
    pub hold_cell: u32,
    /// Its priority.
    pub priority: u32,
    /// Its packed move preference.
    pub moves: u64,
}

impl Default for Intent {
    fn default() -> Self {
        Self {
            hold_cell: NO_CELL,
            priority: 0,
            moves: 0,
        }
    }
}

/// What the robots of one process share in the grid protocol (one process per robot in
/// `dcmrta run`, the whole fleet in `dcmrta sim`): the tick's group steps and the goal fields.
#[derive(Debug, Default)]
pub struct GridShare {
    /// Each group's step of this tick, solved once ([`StepCache`]).
    pub steps: StepCache,
    /// Goal fields by goal cell ([`FieldCache`]).
    pub fields: FieldCache,
}

/// One robot's side of the grid protocol: its goal's distance field and its intent.
#[derive(Debug, Default)]
pub struct GridNav {
    /// The goal cell and its field (shared with the robots of this process heading there).
    field: Option<(u32, SharedCellField)>,
    goal_since: u64,
    intent: Intent,
}

/// The tie-breaker of robot `id` in episode `seed` (every robot computes everyone's).
fn tie(seed: u64, id: u32) -> u64 {
    mix(seed ^ mix(id as u64 + 1))
}

impl GridNav {
    /// The intent answered last.
    pub fn intent(&self) -> Intent {
        self.intent
    }

    /// One tick for robot `me` heading for `goal` (none while idle): returns the point to drive
    /// to (the held cell's centre) and updates the intent to publish.
    pub fn step(
        &mut self,
        graph: &CellGraph,
        snap: &WorldSnapshot,
        me: &Body,
        goal: Option<Vec2>,
        seed: u64,
        share: &GridShare,
    ) -> Vec2 {
        let (cache, fields) = (&share.steps, &share.fields);
        let pos = Vec2::from(me.position);
        let goal_cell = goal.and_then(|g| graph.cell_at(g));
        if self.field.as_ref().map(|f| f.0) != goal_cell {
            let from = match me.hold_cell {
                c if graph.is_free(c) => c,
                _ => graph.cell_at(pos).unwrap_or(NO_CELL),
            };
            self.field = goal_cell.map(|g| (g, fields.field(graph, g, from)));
            self.goal_since = snap.tick;
        }
        let mut stop = false;
        let hold = match cache.next_cell(graph, snap, me.id, seed) {
            Some(next) => next,
            None => {
                let hold = match me.hold_cell {
                    c if graph.is_free(c) => c,
                    _ => graph.cell_at(pos).unwrap_or(NO_CELL),
                };
                // A robot standing in the cell we drive to did not do its part of the step
                // (its agent stalled, or it was stopped): back to the cell we are in if that
                // is clear, else stop where we are.
                if hold != NO_CELL && someone_at(graph, snap, me.id, hold) {
                    match graph.cell_at(pos) {
                        Some(c) if c != hold && clear_to_back_into(graph, snap, me.id, c) => c,
                        _ => {
                            stop = true;
                            hold
                        }
                    }
                } else {
                    hold
                }
            }
        };
        let priority = match goal_cell {
            Some(g) if g != hold => {
                1 + snap
                    .tick
                    .saturating_sub(self.goal_since)
                    .min(u32::MAX as u64 - 2) as u32
            }
            _ => 0,
        };
        let mut field = self.field.as_ref().map(|(_, f)| fields::lock(f));
        let mut moves = preference(
            graph,
            hold,
            field.as_deref_mut(),
            mix(tie(seed, me.id) ^ mix(snap.tick)),
        );
        drop(field);
        if goal_cell.is_none() {
            make_way_out(graph, snap, me.id, hold, &mut moves);
        }
        self.intent = Intent {
            hold_cell: hold,
            priority,
            moves: pack_moves(&moves),
        };
        if hold == NO_CELL || stop {
            pos
        } else {
            graph.center(hold)
        }
    }
}

/// The moves from `cell`, best first: by distance to the goal of `field`, or for an idle robot
/// (`None`) by distance to the nearest parking cell, staying first on one; ties broken by the
/// hash `h`.
pub fn preference(
    graph: &CellGraph,
    cell: u32,
    mut field: Option<&mut CellField>,
    h: u64,
) -> [Move; MOVES] {
    if cell == NO_CELL {
        return Move::ALL;
    }
    let mut keyed = Move::ALL.map(|m| {
        let (d, blind) = match graph.step(cell, m) {
            None => (u32::MAX, true),
            Some(c) => match field.as_deref_mut() {
                Some(f) => (f.distance(graph, c), false),
                // An idle robot pushed off its spot would rather not go down a dead end,
                // where it blocks whoever comes next.
                None => (
                    graph.parking_distance(c),
                    c != cell && graph.is_dead_end(cell, c),
                ),
            },
        };
        // Staying wins a tie, then side moves over diagonals (they keep more room).
        (
            (
                d,
                blind,
                m != Move::Stay,
                m.is_diagonal(),
                mix(h ^ m as u64),
            ),
            m,
        )
    });
    keyed.sort_unstable();
    keyed.map(|(_, m)| m)
}

/// An idle robot on `cell` in a pocket ([`CellGraph::is_dead_end`]) that a busy robot beside it
/// wants to enter (its first wish, in `snap`, is `cell`) wishes first to step out toward that
/// robot: head-on, the pocket's rule lets it go first ([`pibt::must_leave_dead_end`]) and it
/// backs the busy robot out until it can step aside. Pushing it deeper would fail where the
/// pocket is full (idle robots that delivered there), and the busy robot would wait forever.
fn make_way_out(
    graph: &CellGraph,
    snap: &WorldSnapshot,
    me: u32,
    cell: u32,
    moves: &mut [Move; MOVES],
) {
    if !graph.is_free(cell) {
        return;
    }
    let bodies = snap.bodies();
    let mut wanting: Option<u32> = None;
    snap.for_each_near(graph.center(cell).into(), 1.5 * graph.cell_size(), |id| {
        let Some(b) = bodies.get(id as usize).filter(|b| b.id != me) else {
            return;
        };
        let wants_in = b.nav_priority > 0
            && b.flags & (BODY_STALE | BODY_PAUSED) == 0
            && graph.step(b.hold_cell, unpack_moves(b.moves)[0]) == Some(cell)
            && graph.is_dead_end(b.hold_cell, cell);
        if wants_in {
            // The lowest id, so that the answer does not depend on the index's order.
            wanting = Some(wanting.map_or(b.hold_cell, |w| w.min(b.hold_cell)));
        }
    });
    let Some(toward) = wanting else {
        return;
    };
    if let Some(k) = moves
        .iter()
        .position(|&m| graph.step(cell, m) == Some(toward))
    {
        moves[..=k].rotate_right(1);
    }
}

/// Whether a body other than robot `me` stands in `cell`: its centre within
/// [`OCCUPIED_FRACTION`] of a cell of the cell's centre (a robot leaving the cell in step is
/// half a cell out by the next tick).
fn someone_at(graph: &CellGraph, snap: &WorldSnapshot, me: u32, cell: u32) -> bool {
    let c = graph.center(cell);
    let r = OCCUPIED_FRACTION * graph.cell_size();
    let bodies = snap.bodies();
    let mut found = false;
    snap.for_each_near(c.into(), r, |id| {
        found |= id != me
            && bodies
                .get(id as usize)
                .is_some_and(|b| Vec2::from(b.position).distance(c) <= r);
    });
    found
}

/// Whether a robot may turn back into `cell`: no other body's disc reaches into it and no other
/// active robot holds it (a follower granted the cell we are leaving drives into it now).
fn clear_to_back_into(graph: &CellGraph, snap: &WorldSnapshot, me: u32, cell: u32) -> bool {
    let c = graph.center(cell);
    let half = 0.5 * graph.cell_size();
    let bodies = snap.bodies();
    let mut clear = true;
    snap.for_each_near(c.into(), graph.cell_size(), |id| {
        let Some(b) = bodies.get(id as usize).filter(|b| b.id != me) else {
            return;
        };
        let d = (Vec2::from(b.position) - c).abs();
        let overlaps = d.x < half + b.radius && d.y < half + b.radius;
        let active = BodyStatus::from_u8(b.status).is_some_and(|s| s.is_active());
        let entering = active && b.hold_cell == cell;
        clear &= !(overlaps || entering);
    });
    clear
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_schema::{BodyStatus, SnapshotBuffer};
    use scenario::map::GridMap;

    /// A snapshot of `robots` (id, position, hold cell, packed moves, priority) indexed in
    /// square index cells of `index_cell` metres.
    fn snapshot(
        robots: &[(u32, Vec2, u32, u64, u32)],
        index_cell: f32,
        size: Vec2,
    ) -> SnapshotBuffer {
        let mut snap = SnapshotBuffer::new(robots.len());
        snap.header.tick = 7;
        snap.header.n_bodies = robots.len() as u32;
        for &(id, p, hold, moves, priority) in robots {
            snap.bodies[id as usize] = Body {
                id,
                status: BodyStatus::ToPickup as u8,
                position: p.into(),
                radius: 0.125,
                hold_cell: hold,
                moves,
                nav_priority: priority,
                ..Body::default()
            };
        }
        let cols = (size.x / index_cell).ceil() as u32;
        let rows = (size.y / index_cell).ceil() as u32;
        let g = &mut snap.header.grid;
        g.origin = [0.0, 0.0];
        g.cell_size = index_cell;
        g.cols = cols;
        g.rows = rows;
        // Lists ascending by id: push in descending order.
        for &(id, p, ..) in robots.iter().rev() {
            let c = ((p.x / index_cell) as u32).min(cols - 1);
            let r = ((p.y / index_cell) as u32).min(rows - 1);
            let cell = (r * cols + c) as usize;
            snap.bodies[id as usize].next_in_cell = g.cell_head[cell];
            g.cell_head[cell] = id + 1;
        }
        snap
    }

    #[test]
    fn reading_the_snapshot_around_a_group_answers_as_reading_all_of_it_and_as_one_process() {
        let rows = [
            "........................", //
            "..@@@.....@@@@....@@....", //
            "..@@@.....@@@@....@@....", //
            "........................", //
            "....@@@@@.......@@@@@...", //
            "........................", //
            "..@@......@@@@......@@..", //
            "........................",
        ];
        let map = GridMap::from_rows(&rows, 0.5).unwrap();
        let graph = CellGraph::new(&map);
        let size = Vec2::new(12.0, 4.0);
        let free: Vec<u32> = (0..graph.len() as u32)
            .filter(|&c| graph.is_free(c))
            .collect();
        let mut state = 0x5eed_u64;
        let mut draw = |n: usize| {
            state = mix(state);
            (state % n as u64) as usize
        };
        for round in 0..30 {
            // Robots on distinct cells: most settled on them, some half-way to a neighbour.
            let mut cells = free.clone();
            let n = 20 + draw(40);
            let mut robots = Vec::new();
            for id in 0..n as u32 {
                let k = draw(cells.len());
                let cell = cells.swap_remove(k);
                let goal = free[draw(free.len())];
                let mut field = CellField::new(&graph, goal);
                let moves = pack_moves(&preference(&graph, cell, Some(&mut field), id as u64));
                let mut p = graph.center(cell);
                if draw(5) == 0 {
                    p += Vec2::new(0.2, 0.0);
                }
                robots.push((id, p, cell, moves, 1 + draw(50) as u32));
            }
            let local = snapshot(&robots, 2.0, size);
            let whole = snapshot(&robots, 100.0, size);
            let shared = StepCache::default();
            let by_tick = StepCache::default();
            by_tick.one_snapshot_a_tick();
            let mut answers = Vec::new();
            for &(id, ..) in &robots {
                let one = shared.next_cell(&graph, &local.view(), id, round);
                let known_by_tick = by_tick.next_cell(&graph, &local.view(), id, round);
                assert_eq!(
                    one, known_by_tick,
                    "round {round}, robot {id}: keyed by tick"
                );
                let alone = StepCache::default().next_cell(&graph, &local.view(), id, round);
                let all = StepCache::default().next_cell(&graph, &whole.view(), id, round);
                assert_eq!(
                    one, alone,
                    "round {round}, robot {id}: one process vs its own"
                );
                assert_eq!(
                    one, all,
                    "round {round}, robot {id}: around the group vs all"
                );
                answers.extend(one.map(|c| (id, c)));
            }
            // No two robots take one cell, and none takes the cell of a robot that cannot move.
            let mut taken: Vec<u32> = answers.iter().map(|a| a.1).collect();
            taken.sort_unstable();
            let before = taken.len();
            taken.dedup();
            assert_eq!(taken.len(), before, "round {round}: two robots on one cell");
            assert!(
                answers.len() > n / 2,
                "round {round}: most robots are movers"
            );
        }
    }

    #[test]
    fn a_paused_robot_across_a_cell_edge_takes_both_cells_from_the_movers() {
        // One row of cells: robot 0 settled on cell 1 wants +x into cell 2; robot 1 paused on the
        // edge between cells 2 and 3 (its centre in cell 3, its disc over cell 2 as well).
        let map = GridMap::from_rows(&["........"], 0.5).unwrap();
        let graph = CellGraph::new(&map);
        let size = Vec2::new(4.0, 0.5);
        let mut order = Move::ALL;
        order.swap(0, 1); // +x first, then stay, ...
        let plus_x = pack_moves(&order);
        let robots = [
            (0, graph.center(1), 1, plus_x, 5),
            (1, Vec2::new(1.5, 0.25), 3, plus_x, 5),
        ];
        let next = |paused: bool| {
            let mut snap = snapshot(&robots, 2.0, size);
            if paused {
                snap.bodies[1].flags = ipc_schema::BODY_PAUSED;
            }
            StepCache::default().next_cell(&graph, &snap.view(), 0, 1)
        };
        // In transit as granted (not paused) it only holds cell 3: robot 0 may follow into 2.
        assert_eq!(next(false), Some(2));
        // Paused, it stands over cell 2 too: robot 0 stays.
        assert_ne!(next(true), Some(2));
    }
}
