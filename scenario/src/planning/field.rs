//! Distance fields: the grid path distance from every cell to one goal, by Dijkstra over the
//! planning grid with the moves and costs of the robots' A* (8-connected, no corner cutting).
//!
//! One field answers "how far is this goal from anywhere", so a robot can estimate the path
//! distance of *every* robot it hears about to a task's origin, not only its own. The figures
//! are those of the unsmoothed grid path: at most a few per cent longer than the smoothed path
//! A* gives (`agent::nav::path::path_distance`), and the same for every robot.
//!
//! The search runs only as far as the questions asked of it: a query settles cells in order of
//! distance until the queried cell is settled, and the next query resumes there. Dijkstra's
//! settled distances are final, and a resumed search makes the same steps as an uninterrupted
//! one, so every answer equals that of the whole field, however the queries are ordered. Near
//! questions (a crowd of robots around an origin) cost a small disc of the grid, not all of it.
//!
//! A field can also be a complete one the world wrote for the run ([`super::shared`]), mapped
//! read-only: then every answer is one lookup, equal to the searched field's.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::PlanningGrid;
use super::shared::MappedField;

/// Grid path distances to one goal point, computed on demand; metres.
pub struct DistanceField {
    /// Best distance so far per cell; final where `settled`.
    dist: Vec<f32>,
    /// One bit per cell: its distance is final.
    settled: Vec<u64>,
    /// The search frontier: (distance bits, cell index); non-negative `f32`s order as their bits.
    frontier: BinaryHeap<Reverse<(u32, usize)>>,
    /// A complete field mapped from the run's shared files; then `dist` is empty and nothing
    /// is searched.
    mapped: Option<MappedField>,
}

impl std::fmt::Debug for DistanceField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DistanceField")
            .field("cells", &self.dist.len())
            .field("frontier", &self.frontier.len())
            .field("mapped", &self.mapped.is_some())
            .finish_non_exhaustive()
    }
}

impl DistanceField {
    /// The field of `goal` on `grid`, searched from the free cell nearest the goal; `None`
    /// when the grid has no free cell. Nothing beyond that cell is searched yet.
    pub fn new(grid: &PlanningGrid, goal: [f32; 2]) -> Option<Self> {
        let n = grid.width() * grid.height();
        let goal_v = goal.into();
        let start = grid.nearest_free(goal_v)?;
        let mut dist = vec![f32::INFINITY; n];
        let start_idx = start.1 * grid.width() + start.0;
        dist[start_idx] = grid.cell_center(start).distance(goal_v);
        let mut frontier = BinaryHeap::new();
        frontier.push(Reverse((dist[start_idx].to_bits(), start_idx)));
        Some(Self {
            dist,
            settled: vec![0; n.div_ceil(64)],
            frontier,
            mapped: None,
        })
    }

    /// A complete field mapped from a shared file ([`MappedField::open`] checked it against
    /// the grid and origin).
    pub fn shared(mapped: MappedField) -> Self {
        Self {
            dist: Vec::new(),
            settled: Vec::new(),
            frontier: BinaryHeap::new(),
            mapped: Some(mapped),
        }
    }

    /// Whether this field is mapped from a shared file.
    pub fn is_shared(&self) -> bool {
        self.mapped.is_some()
    }

    /// The distance of every cell, row-major (+inf where unreached): complete after
    /// [`Self::complete`]. Empty for a shared field.
    pub fn values(&self) -> &[f32] {
        &self.dist
    }

    fn is_settled(&self, i: usize) -> bool {
        self.settled[i / 64] >> (i % 64) & 1 == 1
    }

    /// Settles the next cell of the frontier; false when the search is complete.
    fn settle_next(&mut self, grid: &PlanningGrid) -> bool {
        let w = grid.width();
        let s = grid.cell_size();
        let diag = std::f32::consts::SQRT_2 * s;
        while let Some(Reverse((bits, i))) = self.frontier.pop() {
            let d = f32::from_bits(bits);
            if d > self.dist[i] {
                continue;
            }
            self.settled[i / 64] |= 1 << (i % 64);
            let (c, r) = ((i % w) as isize, (i / w) as isize);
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
                    if !grid.is_free_at(c + dc, r) || !grid.is_free_at(c, r + dr) {
                        continue;
                    }
                    diag
                } else {
                    s
                };
                let j = nr as usize * w + nc as usize;
                let nd = d + step;
                if nd < self.dist[j] {
                    self.dist[j] = nd;
                    self.frontier.push(Reverse((nd.to_bits(), j)));
                }
            }
            return true;
        }
        false
    }

    /// Path distance from `p` to the goal: the field at the free cell nearest `p` plus the
    /// straight line from `p` to that cell's centre (+inf when no path joins them). Never
    /// below the straight line from `p` to the goal. `grid` must be the field's grid.
    pub fn distance_from(&mut self, grid: &PlanningGrid, p: [f32; 2]) -> f32 {
        let p = p.into();
        let Some(cell) = grid.nearest_free(p) else {
            return f32::INFINITY;
        };
        let i = cell.1 * grid.width() + cell.0;
        if let Some(m) = &self.mapped {
            return m.get(i) + p.distance(grid.cell_center(cell));
        }
        while !self.is_settled(i) {
            if !self.settle_next(grid) {
                return f32::INFINITY;
            }
        }
        self.dist[i] + p.distance(grid.cell_center(cell))
    }

    /// Settles every reachable cell (the whole field at once).
    pub fn complete(&mut self, grid: &PlanningGrid) {
        if self.mapped.is_some() {
            return;
        }
        while self.settle_next(grid) {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::GridMap;

    fn grid(rows: &[&str]) -> PlanningGrid {
        PlanningGrid::new(&GridMap::from_rows(rows, 1.0).unwrap(), 0.3)
    }

    #[test]
    fn a_walled_off_region_is_infinitely_far() {
        let g = grid(&["...@...", "...@...", "...@..."]);
        let mut f = DistanceField::new(&g, [0.5, 1.5]).unwrap();
        assert!(f.distance_from(&g, [1.5, 0.5]).is_finite());
        assert_eq!(f.distance_from(&g, [5.5, 1.5]), f32::INFINITY);
    }

    #[test]
    fn a_resumed_search_answers_exactly_as_the_whole_field_in_any_order() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../maps/warehouse-10-20-10-2-1.map");
        let map = GridMap::load(&path, 0.5).unwrap();
        let g = PlanningGrid::new(&map, 0.2);
        let free: Vec<[f32; 2]> = (0..g.height())
            .flat_map(|r| (0..g.width()).map(move |c| (c, r)))
            .filter(|&c| g.is_free(c))
            .map(|c| g.cell_center(c).into())
            .collect();
        let goal = free[free.len() / 3];
        let mut whole = DistanceField::new(&g, goal).unwrap();
        whole.complete(&g);
        let mut lazy = DistanceField::new(&g, goal).unwrap();
        // Queries near and far, out of distance order, some off the cell centres.
        let mut k = 7usize;
        for _ in 0..200 {
            k = (k * 7919 + 13) % free.len();
            let p = [free[k][0] + 0.07, free[k][1] - 0.05];
            assert_eq!(
                lazy.distance_from(&g, p),
                whole.distance_from(&g, p),
                "{p:?}"
            );
        }
        // A near query settles a small part of the grid.
        let mut near = DistanceField::new(&g, goal).unwrap();
        near.distance_from(&g, [goal[0] + 0.3, goal[1]]);
        let settled: u32 = near.settled.iter().map(|w| w.count_ones()).sum();
        assert!(
            (settled as usize) < free.len() / 4,
            "{settled} of {}",
            free.len()
        );
    }
}
