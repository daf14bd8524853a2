//! The tick's group steps of one process ([`StepCache`]): the movers and blocked cells read
//! from the snapshot's index around each group asked about, and each group's PIBT step solved
//! once, whichever of the process's robots asks first.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use allocator::rng::mix;
use glam::Vec2;
use ipc_schema::{BODY_PAUSED, BODY_STALE, BodyStatus, WorldSnapshot};

use super::graph::{CellGraph, unpack_moves};
use super::ids::{CellSet, IdMap, IdSet};
use super::pibt::{Mover, Step};
use super::{SETTLE_FRACTION, tie};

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
/// digest `key`, read from the snapshot's grid index around the groups asked about: a robot's
/// group and every body that can matter to its step lie within [`READ_RADIUS_CELLS`] of its
/// members, so an agent process reads its neighbourhood, not the whole fleet. The tables are
/// dense and kept from tick to tick.
#[derive(Debug, Default)]
struct Solved {
    key: u64,
    /// The robots that can move now read so far (distinct cells).
    movers: Vec<Candidate>,
    /// Per map cell: 1 + the index in `movers` of the robot on it, 0 for none.
    on: Vec<u32>,
    /// Per robot id: 1 + its index in `movers`, 0 if it cannot move now or was not read.
    index_of: Vec<u32>,
    /// Cells no mover may enter: those of every other body read so far. Steps hold it; a
    /// read after a step was made copies it first, so each step keeps what it was made with.
    blocked: Arc<CellSet>,
    /// Per cell of the snapshot's index: the `epoch` in which it was read.
    read: Vec<u32>,
    epoch: u32,
    /// Scratch: the index cells of one read, the ids of one index cell.
    cells: Vec<usize>,
    ids: Vec<u32>,
    /// The step of every group asked about so far.
    groups: Vec<Step>,
    /// Robot id → (its group in `groups`, its index there).
    member: IdMap<(usize, usize)>,
}

/// How far around a group member its step reads the snapshot, in cells: the robots it is
/// linked to stand within two moves (2√2 cells between centres), and a body that blocks a cell
/// beside it stands on that cell or drives to it from the next (at most 2√2 cells away).
pub const READ_RADIUS_CELLS: f32 = 3.5;

impl Solved {
    /// Forgets the last tick's snapshot.
    fn begin(&mut self, graph: &CellGraph, snap: &WorldSnapshot) {
        for m in &self.movers {
            self.on[m.cell as usize] = 0;
            self.index_of[m.id as usize] = 0;
        }
        self.movers.clear();
        self.groups.clear();
        self.member.clear();
        self.on.resize(graph.len(), 0);
        self.index_of.resize(snap.bodies().len(), 0);
        match Arc::get_mut(&mut self.blocked) {
            Some(b) => b.clear(),
            None => self.blocked = Arc::default(),
        }
        self.read.resize(snap.index_cell_count(), 0);
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.read.fill(0);
            self.epoch = 1;
        }
    }

    /// Reads every cell of the snapshot's index within [`READ_RADIUS_CELLS`] of `p` not read
    /// yet this tick: each body there is a mover (settled on the cell it holds, which no robot
    /// of lower id in the same list holds) or blocks the cells it is on and drives to.
    fn read_near(&mut self, graph: &CellGraph, snap: &WorldSnapshot, p: Vec2, settle: f32) {
        let mut cells = std::mem::take(&mut self.cells);
        cells.clear();
        snap.index_cells_near(p.into(), READ_RADIUS_CELLS * graph.cell_size(), |c| {
            cells.push(c)
        });
        let bodies = snap.bodies();
        let mut ids = std::mem::take(&mut self.ids);
        for &c in &cells {
            match self.read.get_mut(c) {
                Some(r) if *r != self.epoch => *r = self.epoch,
                _ => continue,
            }
            ids.clear();
            snap.for_each_in_index_cell(c, |id| ids.push(id));
            for b in ids.iter().filter_map(|&id| bodies.get(id as usize)) {
                let p = Vec2::from(b.position);
                if !p.is_finite() {
                    continue;
                }
                let active = BodyStatus::from_u8(b.status).is_some_and(|s| s.is_active());
                // A robot whose agent missed its answer did not publish an intent for this
                // step; a paused one will not carry out what it published.
                let settled = active
                    && b.flags & (BODY_STALE | BODY_PAUSED) == 0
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
                    let blocked = Arc::make_mut(&mut self.blocked);
                    if active && b.flags & (BODY_STALE | BODY_PAUSED) == 0 {
                        // In transit as the protocol granted: its cell and the one it drives to.
                        blocked.extend(graph.cell_at(p));
                    } else {
                        // Not carrying out an intent (paused, late, failed, not joined): it may
                        // stand anywhere, across a cell edge too, so every cell its disc
                        // touches is taken (the disc is less than a cell wide on the grid).
                        let r = b.radius.clamp(0.0, graph.cell_size());
                        for dx in [-r, 0.0, r] {
                            for dy in [-r, 0.0, r] {
                                blocked.extend(graph.cell_at(p + Vec2::new(dx, dy)));
                            }
                        }
                    }
                    if active && graph.is_free(b.hold_cell) {
                        blocked.insert(b.hold_cell);
                    }
                }
            }
        }
        self.cells = cells;
        self.ids = ids;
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
pub struct StepCache {
    solved: Mutex<Solved>,
    /// Every snapshot this cache sees comes from one world, one a tick (an agent process): a
    /// snapshot is then known by its tick and world's pid instead of a digest of all its bodies,
    /// which cost every agent O(fleet) a tick.
    one_world: AtomicBool,
}

impl StepCache {
    /// Declares that every snapshot this cache will see comes from one world, one snapshot a
    /// tick (as an agent process receives them), so that a snapshot is known by its tick.
    /// Where snapshots of the same tick may differ (several episodes sharing a context, tests
    /// building snapshots by hand) the cache digests the bodies instead, as by default.
    pub fn one_snapshot_a_tick(&self) {
        self.one_world.store(true, Ordering::Relaxed);
    }

    /// Robot `id`'s next cell from `snap` if it is a mover (solving its group as far as needed,
    /// from where another robot of this process left it), `None` if it cannot move now.
    pub(super) fn next_cell(
        &self,
        graph: &CellGraph,
        snap: &WorldSnapshot,
        id: u32,
        seed: u64,
    ) -> Option<u32> {
        let key = if self.one_world.load(Ordering::Relaxed) {
            mix(seed ^ mix(snap.tick ^ (snap.world_pid as u64) << 40))
        } else {
            snapshot_key(snap, seed)
        };
        let settle = SETTLE_FRACTION * graph.cell_size();
        let mut solved = self.solved.lock().unwrap_or_else(|e| e.into_inner());
        if solved.key != key || solved.on.is_empty() {
            solved.begin(graph, snap);
            solved.key = key;
        }
        let (g, at) = match solved.member.get(&id) {
            Some(&found) => found,
            None => {
                let me = snap.bodies().get(id as usize)?;
                solved.read_near(graph, snap, Vec2::from(me.position), settle);
                let k = match solved.index_of.get(id as usize) {
                    Some(&k) if k > 0 => k as usize - 1,
                    _ => return None,
                };
                let group = linked(graph, snap, &mut solved, k, settle);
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

/// The movers linked to mover `k` of `solved` through cells at most two moves apart, `k`
/// included, in the order a breadth-first walk meets them; reads the snapshot around each
/// member before looking at its neighbours.
fn linked(
    graph: &CellGraph,
    snap: &WorldSnapshot,
    solved: &mut Solved,
    k: usize,
    settle: f32,
) -> Vec<usize> {
    let mut seen = IdSet::default();
    let mut group = vec![k];
    seen.insert(k as u32);
    let mut at = 0;
    while at < group.len() {
        let cell = solved.movers[group[at]].cell;
        at += 1;
        solved.read_near(graph, snap, graph.center(cell), settle);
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
