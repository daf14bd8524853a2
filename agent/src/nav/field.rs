//! Distance fields: the grid path distance from every cell to one goal, by Dijkstra over the
//! planning grid with the moves and costs of the robots' A* (8-connected, no corner cutting).
//!
//! One field answers "how far is this goal from anywhere" in one lookup, so a robot can estimate
//! the path distance of *every* robot it hears about to a task's origin, not only its own. The
//! figures are those of the unsmoothed grid path: at most a few per cent longer than the
//! smoothed path A* gives ([`super::path_distance`]), and the same for every robot.

use super::PlanningGrid;

/// Grid path distances from every free cell to one goal point; metres.
pub struct DistanceField {
    dist: Vec<f32>,
}

impl std::fmt::Debug for DistanceField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DistanceField")
            .field("cells", &self.dist.len())
            .finish_non_exhaustive()
    }
}

impl DistanceField {
    /// The field of `goal` on `grid` (Dijkstra from the free cell nearest the goal); `None`
    /// when the grid has no free cell.
    pub fn new(grid: &PlanningGrid, goal: [f32; 2]) -> Option<Self> {
        use std::cmp::Reverse;
        let (w, h) = (grid.width(), grid.height());
        let s = grid.cell_size();
        let goal_v = goal.into();
        let start = grid.nearest_free(goal_v)?;
        let mut dist = vec![f32::INFINITY; w * h];
        let start_idx = start.1 * w + start.0;
        dist[start_idx] = grid.cell_center(start).distance(goal_v);
        // Min-heap on (distance bits, index): non-negative f32 order equals their bit order.
        let mut heap = std::collections::BinaryHeap::new();
        heap.push(Reverse((dist[start_idx].to_bits(), start_idx)));
        let diag = std::f32::consts::SQRT_2 * s;
        while let Some(Reverse((bits, i))) = heap.pop() {
            let d = f32::from_bits(bits);
            if d > dist[i] {
                continue;
            }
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
                if nd < dist[j] {
                    dist[j] = nd;
                    heap.push(Reverse((nd.to_bits(), j)));
                }
            }
        }
        Some(Self { dist })
    }

    /// Path distance from `p` to the goal: the field at the free cell nearest `p` plus the
    /// straight line from `p` to that cell's centre (+inf when no path joins them).
    pub fn distance_from(&self, grid: &PlanningGrid, p: [f32; 2]) -> f32 {
        let p = p.into();
        match grid.nearest_free(p) {
            Some(cell) => {
                self.dist[cell.1 * grid.width() + cell.0] + p.distance(grid.cell_center(cell))
            }
            None => f32::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::{AStar, path_distance};
    use glam::Vec2;
    use world::map::GridMap;

    fn grid(rows: &[&str]) -> PlanningGrid {
        PlanningGrid::new(&GridMap::from_rows(rows, 1.0).unwrap(), 0.3)
    }

    #[test]
    fn the_field_goes_around_a_wall_and_bounds_the_smoothed_path_from_above() {
        let g = grid(&[
            "........", "........", "@@@@@@..", "........", "........", "........",
        ]);
        let goal = [0.5, 0.5];
        let f = DistanceField::new(&g, goal).unwrap();
        assert!(f.distance_from(&g, goal) < 1e-6);
        let mut astar = AStar::new();
        for from in [[0.5, 4.5], [3.5, 5.5], [7.5, 0.5]] {
            let field = f.distance_from(&g, from);
            let smoothed =
                path_distance(&mut astar, &g, Vec2::from(from), Vec2::from(goal)).unwrap();
            let straight = Vec2::from(from).distance(Vec2::from(goal));
            assert!(
                field >= smoothed - 1e-4,
                "{from:?}: field {field} < A* {smoothed}"
            );
            assert!(
                field <= 1.09 * smoothed,
                "{from:?}: field {field} vs A* {smoothed}"
            );
            assert!(field >= straight - 1e-4);
        }
        // Below the wall the path detours through the gap on the right.
        assert!(f.distance_from(&g, [0.5, 4.5]) > 9.0);
    }

    #[test]
    fn a_walled_off_region_is_infinitely_far() {
        let g = grid(&["...@...", "...@...", "...@..."]);
        let f = DistanceField::new(&g, [0.5, 1.5]).unwrap();
        assert!(f.distance_from(&g, [1.5, 0.5]).is_finite());
        assert_eq!(f.distance_from(&g, [5.5, 1.5]), f32::INFINITY);
    }
}
