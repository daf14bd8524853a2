//! Distance fields: Dijkstra from one goal cell over the whole planning grid (8-connected, no
//! corner cutting, the same moves and costs as A*), so that the path distance from *any* robot
//! position to that goal is one lookup.
//!
//! Task policies need the path distance `k` from the deciding robot to every open task's
//! origin, and an idle robot decides every tick while it has no task. With one field per open
//! task, computed once when the task appears and dropped when it leaves the window, a decision
//! costs a few lookups instead of one A* per task per tick. Fields cost 4 bytes per cell, so
//! [`FieldCache`] is used only on maps up to [`MAX_FIELD_CELLS`]; larger maps fall back to A*.

use std::cmp::Ordering;
use std::collections::{BTreeMap, BinaryHeap};

use glam::Vec2;

use super::grid::PlanningGrid;
use world::map::Cell;

/// Largest map (in cells) for which distance fields are kept.
pub const MAX_FIELD_CELLS: usize = 1 << 16;

/// Path distances from every cell to one goal cell; metres (+inf where unreachable).
#[derive(Clone, Debug)]
pub struct DistanceField {
    goal: Vec2,
    dist: Vec<f32>,
}

#[derive(Clone, Copy, PartialEq)]
struct Entry {
    d: f32,
    idx: usize,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on distance, ties by index (deterministic).
        other
            .d
            .total_cmp(&self.d)
            .then_with(|| other.idx.cmp(&self.idx))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl DistanceField {
    /// The field of `goal` (metres, snapped to its nearest free cell) on `grid`; `None` when the
    /// grid has no free cell near the goal.
    pub fn new(grid: &PlanningGrid, goal: Vec2) -> Option<Self> {
        let (w, h) = (grid.width(), grid.height());
        let s = grid.cell_size();
        let start = grid.nearest_free(goal)?;
        let mut dist = vec![f32::INFINITY; w * h];
        let mut heap = BinaryHeap::new();
        let start_idx = start.1 * w + start.0;
        // Distance from the exact goal point to the centre of its snapped cell.
        dist[start_idx] = goal.distance(grid.cell_center(start));
        heap.push(Entry {
            d: dist[start_idx],
            idx: start_idx,
        });
        let diag = std::f32::consts::SQRT_2 * s;
        while let Some(Entry { d, idx }) = heap.pop() {
            if d > dist[idx] {
                continue;
            }
            let (c, r) = ((idx % w) as isize, (idx / w) as isize);
            for (dc, dr) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (nc, nr) = (c + dc, r + dr);
                if !grid.is_free_at(nc, nr) {
                    continue;
                }
                let step = if dc != 0 && dr != 0 {
                    // No corner cutting: both orthogonal neighbours must be free.
                    if !grid.is_free_at(c + dc, r) || !grid.is_free_at(c, r + dr) {
                        continue;
                    }
                    diag
                } else {
                    s
                };
                let j = nr as usize * w + nc as usize;
                let nd = d + step;
                if nd < dist[j] {
                    dist[j] = nd;
                    heap.push(Entry { d: nd, idx: j });
                }
            }
        }
        Some(Self { goal, dist })
    }

    /// The goal point; metres.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// Path distance from point `p` to the goal; metres, +inf when unreachable.
    pub fn distance_from(&self, grid: &PlanningGrid, p: Vec2) -> f32 {
        let Some(cell): Option<Cell> = grid.nearest_free(p) else {
            return f32::INFINITY;
        };
        let d = self.dist[cell.1 * grid.width() + cell.0];
        d + p.distance(grid.cell_center(cell))
    }
}

/// Distance fields of the currently open tasks, keyed by task id.
#[derive(Clone, Debug, Default)]
pub struct FieldCache {
    fields: BTreeMap<u32, DistanceField>,
}

impl FieldCache {
    /// True when fields are worth keeping on `grid`.
    pub fn usable(grid: &PlanningGrid) -> bool {
        grid.width() * grid.height() <= MAX_FIELD_CELLS
    }

    /// Path distance from `from` to the origin `origin` of task `task`, building its field on
    /// first use.
    pub fn distance(&mut self, grid: &PlanningGrid, task: u32, origin: Vec2, from: Vec2) -> f32 {
        let field = self.fields.entry(task).or_insert_with(|| {
            DistanceField::new(grid, origin).unwrap_or(DistanceField {
                goal: origin,
                dist: vec![f32::INFINITY; grid.width() * grid.height()],
            })
        });
        field.distance_from(grid, from)
    }

    /// Drops the fields of tasks not in `open` (ascending ids).
    pub fn retain_open(&mut self, open: &[u32]) {
        self.fields.retain(|id, _| open.binary_search(id).is_ok());
    }

    /// Keeps at most `max` fields: when over, drops fields of tasks not in `open` (ascending
    /// ids), lowest ids (the oldest tasks) first. For a cache shared by many robots that see the
    /// same window.
    pub fn trim(&mut self, open: &[u32], max: usize) {
        while self.fields.len() > max {
            let Some(&victim) = self
                .fields
                .keys()
                .find(|id| open.binary_search(id).is_err())
            else {
                break;
            };
            self.fields.remove(&victim);
        }
    }

    /// Number of cached fields.
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// True when no field is cached.
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::astar::{AStar, path_cost};
    use world::map::GridMap;

    #[test]
    fn field_matches_astar_cell_costs() {
        let map = GridMap::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/tight_64.map"),
            0.5,
        )
        .unwrap();
        let grid = PlanningGrid::new(&map, 0.125);
        let goal_cell = (40, 30);
        let goal = grid.cell_center(goal_cell);
        let field = DistanceField::new(&grid, goal).unwrap();
        let mut astar = AStar::new();
        let mut checked = 0;
        for (i, start) in [(1, 1), (10, 50), (63, 0), (30, 30), (5, 33)]
            .into_iter()
            .enumerate()
        {
            if !grid.is_free(start) {
                continue;
            }
            let path = astar.plan(&grid, start, goal_cell).expect("connected");
            let want = path_cost(&path) * grid.cell_size();
            let got = field.distance_from(&grid, grid.cell_center(start));
            assert!(
                (got - want).abs() < 1e-3,
                "start {i}: field {got} vs A* {want}"
            );
            checked += 1;
        }
        assert!(checked >= 3);
    }

    #[test]
    fn walled_off_goal_is_unreachable_and_cache_evicts() {
        let map = GridMap::from_rows(&["..@..", "..@..", "..@.."], 1.0).unwrap();
        let grid = PlanningGrid::new(&map, 0.0);
        let f = DistanceField::new(&grid, grid.cell_center((4, 1))).unwrap();
        assert!(
            f.distance_from(&grid, grid.cell_center((0, 0)))
                .is_infinite()
        );
        assert!((f.distance_from(&grid, grid.cell_center((3, 1))) - 1.0).abs() < 1e-5);
        let mut cache = FieldCache::default();
        cache.distance(&grid, 7, grid.cell_center((4, 1)), grid.cell_center((3, 1)));
        cache.distance(&grid, 9, grid.cell_center((0, 1)), grid.cell_center((3, 1)));
        assert_eq!(cache.len(), 2);
        cache.retain_open(&[9]);
        assert_eq!(cache.len(), 1);
    }
}
