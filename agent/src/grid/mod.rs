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
//! Each tick, a robot that has arrived on its held cell (a *mover*) takes the movers within its
//! sensing radius, keeps the group linked to it by cells at most two moves apart (robots
//! farther apart cannot compete for a cell in one step), and evaluates one step of PIBT with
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

use std::sync::{Arc, Mutex};

use allocator::rng::mix;
use glam::Vec2;
use ipc_schema::{BODY_STALE, Body, BodyStatus, NO_CELL, WorldSnapshot};

pub use fields::{CellField, FieldCache, SharedCellField};
pub use graph::{CellGraph, MOVES, Move, pack_moves, unpack_moves};
use ids::{CellSet, IdMap, IdSet};
use pibt::{Mover, Step};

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
                        Some(c) if c != hold && !someone_at(graph, snap, me.id, c) => c,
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
            && b.flags & BODY_STALE == 0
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

/// A robot that can move now, as the snapshot has it (its moves still packed: only the members
/// of a group that is solved need them unpacked).
#[derive(Clone, Copy, Debug)]
struct Candidate {
    id: u32,
    cell: u32,
    moves: u64,
    priority: u32,
}

/// One tick's movers, blocked cells and the steps of their groups, for the snapshot with
/// digest `key`. The per-cell and per-robot tables are dense and kept from tick to tick: every
/// agent process reads every body each tick, so that work is a few array writes per body.
#[derive(Debug, Default)]
struct Solved {
    key: u64,
    /// Every robot that can move now (distinct cells), ascending by id.
    movers: Vec<Candidate>,
    /// Per map cell: 1 + the index in `movers` of the robot on it, 0 for none.
    on: Vec<u32>,
    /// Per robot id: 1 + its index in `movers`, 0 if it cannot move now.
    index_of: Vec<u32>,
    /// Cells no mover may enter: those of every other body.
    blocked: Arc<CellSet>,
    /// Per robot id: it is in the snapshot's index (scratch of [`Solved::gather`]).
    present: Vec<u64>,
    /// The step of every group asked about so far.
    groups: Vec<Step>,
    /// Robot id → (its group in `groups`, its index there).
    member: IdMap<(usize, usize)>,
}

impl Solved {
    /// Reads every robot that can move now and the cells blocked by every other body from
    /// `snap`, replacing the last tick's. All of the snapshot is read, not just the sensing
    /// radius: a robot's group (see [`linked`]) may reach beyond it, and every member must see
    /// all of it to get the same answer.
    fn gather(&mut self, graph: &CellGraph, snap: &WorldSnapshot, settle: f32) {
        for m in &self.movers {
            self.on[m.cell as usize] = 0;
            self.index_of[m.id as usize] = 0;
        }
        self.movers.clear();
        self.groups.clear();
        self.member.clear();
        let bodies = snap.bodies();
        self.on.resize(graph.len(), 0);
        self.index_of.resize(bodies.len(), 0);
        // The steps of the last tick are gone, so the set is this one's alone again.
        match Arc::get_mut(&mut self.blocked) {
            Some(b) => b.clear(),
            None => self.blocked = Arc::default(),
        }
        let blocked = Arc::get_mut(&mut self.blocked).expect("just made unique");
        // The bodies of the snapshot's index: the active ones and the dead bodies left as
        // obstacles; taken in ascending id.
        self.present.clear();
        self.present.resize(bodies.len().div_ceil(64), 0);
        let present = &mut self.present;
        snap.for_each_near([0.0, 0.0], f32::INFINITY, |id| {
            if let Some(w) = present.get_mut(id as usize / 64) {
                *w |= 1 << (id % 64);
            }
        });
        for (w, &word) in self.present.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let id = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let Some(b) = bodies.get(id) else { continue };
                let p = Vec2::from(b.position);
                if !p.is_finite() {
                    continue;
                }
                let active = BodyStatus::from_u8(b.status).is_some_and(|s| s.is_active());
                // A robot whose agent missed its answer did not publish an intent for this
                // step.
                let settled = active
                    && b.flags & BODY_STALE == 0
                    && graph.is_free(b.hold_cell)
                    && p.distance(graph.center(b.hold_cell)) <= settle
                    && self.on[b.hold_cell as usize] == 0;
                if settled {
                    self.movers.push(Candidate {
                        id: b.id,
                        cell: b.hold_cell,
                        moves: b.moves,
                        priority: b.nav_priority,
                    });
                    let k = self.movers.len() as u32;
                    self.on[b.hold_cell as usize] = k;
                    if let Some(slot) = self.index_of.get_mut(b.id as usize) {
                        *slot = k;
                    }
                } else {
                    blocked.extend(graph.cell_at(p));
                    if active && graph.is_free(b.hold_cell) {
                        blocked.insert(b.hold_cell);
                    }
                }
            }
        }
    }

    /// The mover on `cell`, if any.
    fn on(&self, cell: u32) -> Option<usize> {
        match self.on.get(cell as usize) {
            Some(&k) if k > 0 => Some(k as usize - 1),
            _ => None,
        }
    }
}

/// What the robots of one process share within a tick: the snapshot's movers and the answers
/// of the groups solved so far. In `dcmrta sim` every robot shares one, so each group is
/// solved once a tick instead of once per member; an agent process holds one robot, solves
/// its own group and gains nothing. Either way a robot's answer is the same: a group's
/// solution does not depend on who asks.
#[derive(Debug, Default)]
pub struct StepCache(Mutex<Solved>);

impl StepCache {
    /// Robot `id`'s next cell from `snap` if it is a mover (solving its group as far as needed,
    /// from where another robot of this process left it), `None` if it cannot move now.
    fn next_cell(
        &self,
        graph: &CellGraph,
        snap: &WorldSnapshot,
        id: u32,
        seed: u64,
    ) -> Option<u32> {
        let key = snapshot_key(snap, seed);
        let mut solved = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if solved.key != key || solved.on.is_empty() {
            solved.gather(graph, snap, SETTLE_FRACTION * graph.cell_size());
            solved.key = key;
        }
        let (g, at) = match solved.member.get(&id) {
            Some(&found) => found,
            None => {
                let k = match solved.index_of.get(id as usize) {
                    Some(&k) if k > 0 => k as usize - 1,
                    _ => return None,
                };
                let group = linked(graph, &solved, k);
                let g = solved.groups.len();
                let local: Vec<Mover> = group
                    .iter()
                    .map(|&i| {
                        let c = solved.movers[i];
                        Mover {
                            id: c.id,
                            cell: c.cell,
                            moves: unpack_moves(c.moves),
                            priority: c.priority,
                            tie: tie(seed, c.id),
                        }
                    })
                    .collect();
                for (at, m) in local.iter().enumerate() {
                    solved.member.insert(m.id, (g, at));
                }
                let blocked = Arc::clone(&solved.blocked);
                solved.groups.push(Step::new(graph, local, blocked));
                solved.member[&id]
            }
        };
        let step = &mut solved.groups[g];
        let stay = step.movers()[at].cell;
        Some(step.solve_until(graph, Some(at)).unwrap_or(stay))
    }
}

/// A digest of everything in `snap` the protocol reads (and the seed), to tell one tick's
/// snapshot from another's.
fn snapshot_key(snap: &WorldSnapshot, seed: u64) -> u64 {
    let mut h = mix(seed ^ snap.tick.rotate_left(17) ^ (snap.n_bodies as u64) << 40);
    for b in snap.bodies() {
        let p = (b.position[0].to_bits() as u64) << 32 | b.position[1].to_bits() as u64;
        let g = (b.hold_cell as u64) << 32 | b.nav_priority as u64;
        h = mix(h ^ p);
        h = mix(h ^ g ^ (b.status as u64) << 56 ^ (b.flags as u64) << 48);
        h = mix(h ^ b.moves);
    }
    h
}

/// The movers of `solved` linked to mover `k` through cells at most two moves apart, `k`
/// included, in the order a breadth-first walk meets them.
fn linked(graph: &CellGraph, solved: &Solved, k: usize) -> Vec<usize> {
    let mut seen = IdSet::default();
    let mut group = vec![k];
    seen.insert(k as u32);
    let mut at = 0;
    while at < group.len() {
        let cell = solved.movers[group[at]].cell;
        at += 1;
        for c in graph.within_two(cell) {
            if let Some(i) = solved.on(c)
                && seen.insert(i as u32)
            {
                group.push(i);
            }
        }
    }
    group
}
