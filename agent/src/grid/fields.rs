//! Goal fields: [`CellField`], the cost from every cell to one goal cell, searched lazily; and
//! [`FieldCache`], the goal fields of the robots of one process, shared by goal cell.
//!
//! A robot's [`CellField`] is map-sized, and in a crowd goals change often: every claim a robot
//! makes gives it a goal, every claim it loses takes it away, and on a large map building a field
//! costs far more than the rest of a tick. The field of a goal is the same whoever asks (its
//! distances are exact), so the brains of a process share one per goal cell while any of them
//! holds it: one robot per process in `dcmrta run`, the whole fleet in `dcmrta sim`. A field
//! lives as long as a robot holds it and not longer.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::sync::{Arc, Mutex, MutexGuard, Weak};

use super::graph::{CellGraph, DIAGONAL_COST, Move, SIDE_COST};

/// The cost of the cheapest moves from every cell to one goal cell over a [`CellGraph`],
/// searched lazily from the goal, only as far as the cells asked for. [`CellField::toward`]
/// aims the search at the robot (a resumable backwards A*, Silver's RRA*, "Cooperative
/// Pathfinding", AIIDE 2005): every cell it settles has its exact cost, as a Dijkstra's would,
/// but on a large map it settles a band around the robot's way instead of a disc around the
/// goal. The distances, and so every move, are the same either way.
#[derive(Clone, Debug)]
pub struct CellField {
    goal: u32,
    /// Cost + 1 per cell; 0 for a cell not reached yet (all-zero memory: nothing reached).
    dist: Vec<u32>,
    /// One bit per cell.
    settled: Vec<u64>,
    /// `(cost + lower bound to the aim, cell)`.
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    /// The cell the search heads for ([`CellField::toward`]); `None`: a plain Dijkstra.
    aim: Option<u32>,
}

impl CellField {
    /// The field of `goal` ([`ipc_schema::NO_CELL`] or a wall: every cell unreachable): Dijkstra over the
    /// nine moves with costs [`SIDE_COST`] and [`DIAGONAL_COST`].
    pub fn new(graph: &CellGraph, goal: u32) -> Self {
        Self::aimed(graph, goal, None)
    }

    /// The field of `goal`, searched first toward cell `from` (where the robot stands): the
    /// same distances as [`CellField::new`], for less search when asked about cells near
    /// `from`.
    pub fn toward(graph: &CellGraph, goal: u32, from: u32) -> Self {
        Self::aimed(graph, goal, graph.is_free(from).then_some(from))
    }

    fn aimed(graph: &CellGraph, goal: u32, aim: Option<u32>) -> Self {
        let mut f = Self {
            goal,
            dist: vec![0; graph.len()],
            settled: vec![0; graph.len().div_ceil(64)],
            heap: BinaryHeap::new(),
            aim,
        };
        if graph.is_free(goal) {
            f.dist[goal as usize] = 1;
            f.heap.push(Reverse((f.bound(graph, goal), goal)));
        }
        f
    }

    /// The lower bound of the cost from `cell` to the aim (0 without one).
    fn bound(&self, graph: &CellGraph, cell: u32) -> u32 {
        self.aim.map_or(0, |a| graph.octile(cell, a))
    }

    /// The goal cell.
    pub fn goal(&self) -> u32 {
        self.goal
    }

    /// Cost from `cell` to the goal ([`SIDE_COST`] a side move); [`u32::MAX`] where
    /// unreachable. Searches on until `cell` is settled.
    pub fn distance(&mut self, graph: &CellGraph, cell: u32) -> u32 {
        let i = cell as usize;
        if i >= self.dist.len() {
            return u32::MAX;
        }
        while !self.is_settled(i) {
            let Some(Reverse((_, c))) = self.heap.pop() else {
                break;
            };
            if self.is_settled(c as usize) {
                continue;
            }
            // The bound is consistent (no move costs less than the octile difference it
            // makes), so the first time a cell comes off the heap its cost is final.
            let d = self.dist[c as usize] - 1;
            self.settled[c as usize / 64] |= 1 << (c % 64);
            for m in &Move::ALL[1..] {
                // Moves are symmetric: the reverse of a move from `c` is a move into it.
                let Some(n) = graph.step(c, *m) else {
                    continue;
                };
                let nd = d + if m.is_diagonal() {
                    DIAGONAL_COST
                } else {
                    SIDE_COST
                };
                // 0 (not reached) reads as u32::MAX.
                if nd < self.dist[n as usize].wrapping_sub(1) {
                    self.dist[n as usize] = nd + 1;
                    self.heap.push(Reverse((nd + self.bound(graph, n), n)));
                }
            }
        }
        self.dist[i].wrapping_sub(1)
    }

    fn is_settled(&self, i: usize) -> bool {
        self.settled[i / 64] >> (i % 64) & 1 == 1
    }
}

/// A goal field that robots of one process share and extend as they ask it.
pub type SharedCellField = Arc<Mutex<CellField>>;

/// The fields of the goals robots of one process hold (see the module docs).
#[derive(Debug, Default)]
pub struct FieldCache {
    inner: Mutex<Entries>,
}

#[derive(Debug, Default)]
struct Entries {
    by_goal: HashMap<u32, Weak<Mutex<CellField>>>,
    /// Entries beyond which the ones no robot holds any more are dropped.
    sweep_at: usize,
}

impl FieldCache {
    /// The field of `goal`: the one a robot of this process holds, or a new one searched
    /// toward `from` (the asking robot's cell).
    pub fn field(&self, graph: &CellGraph, goal: u32, from: u32) -> SharedCellField {
        let mut e = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(f) = e.by_goal.get(&goal).and_then(Weak::upgrade) {
            return f;
        }
        let f = Arc::new(Mutex::new(CellField::toward(graph, goal, from)));
        e.by_goal.insert(goal, Arc::downgrade(&f));
        if e.by_goal.len() > e.sweep_at {
            e.by_goal.retain(|_, w| w.strong_count() > 0);
            e.sweep_at = 2 * e.by_goal.len().max(32);
        }
        f
    }

    /// Goal fields some robot of this process holds.
    pub fn live(&self) -> usize {
        let e = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        e.by_goal.values().filter(|w| w.strong_count() > 0).count()
    }
}

/// The field behind a [`SharedCellField`] (a poisoned lock still holds a consistent field: a
/// search step settles one cell at a time).
pub fn lock(field: &SharedCellField) -> MutexGuard<'_, CellField> {
    field.lock().unwrap_or_else(|p| p.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::map::GridMap;

    fn graph(rows: &[&str]) -> CellGraph {
        CellGraph::new(&GridMap::from_rows(rows, 0.5).unwrap())
    }

    #[test]
    fn robots_with_one_goal_share_its_field_until_none_holds_it() {
        let g = CellGraph::new(&GridMap::from_rows(&["....", "....", "...."], 0.5).unwrap());
        let cache = FieldCache::default();
        let a = cache.field(&g, 5, 0);
        let b = cache.field(&g, 5, 11);
        assert!(Arc::ptr_eq(&a, &b), "one field per goal");
        let d = lock(&a).distance(&g, 11);
        assert_eq!(d, CellField::new(&g, 5).distance(&g, 11));
        let other = cache.field(&g, 6, 0);
        assert!(!Arc::ptr_eq(&a, &other));
        assert_eq!(cache.live(), 2);
        drop((a, b));
        assert_eq!(cache.live(), 1, "a field lives only while a robot holds it");
        let again = cache.field(&g, 5, 0);
        assert_eq!(lock(&again).distance(&g, 5), 0);
    }

    #[test]
    fn the_aimed_field_gives_the_dijkstra_distances_on_random_maps() {
        // xorshift64*, seeded: the maps are the same every run.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            state.wrapping_mul(0x2545_F491_4F6C_DD1D)
        };
        for _ in 0..20 {
            let (w, h) = (5 + next() as usize % 30, 5 + next() as usize % 30);
            let rows: Vec<String> = (0..h)
                .map(|_| {
                    (0..w)
                        .map(|_| if next() % 100 < 30 { '@' } else { '.' })
                        .collect()
                })
                .collect();
            let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
            let g = graph(&rows);
            let n = g.len() as u32;
            let goal = (next() % n as u64) as u32;
            let mut dijkstra = CellField::new(&g, goal);
            let want: Vec<u32> = (0..n).map(|c| dijkstra.distance(&g, c)).collect();
            for _ in 0..5 {
                let aim = (next() % n as u64) as u32;
                let mut aimed = CellField::toward(&g, goal, aim);
                // Near the aim first, as a robot asks, then everywhere in a scrambled order.
                let near: Vec<u32> = g.neighbours(aim).chain([aim]).collect();
                let mut order: Vec<u32> = (0..n).collect();
                for k in (1..order.len()).rev() {
                    order.swap(k, (next() % (k as u64 + 1)) as usize);
                }
                for c in near.into_iter().chain(order) {
                    assert_eq!(
                        aimed.distance(&g, c),
                        want[c as usize],
                        "cell {c}, aim {aim}"
                    );
                }
            }
        }
    }
}
