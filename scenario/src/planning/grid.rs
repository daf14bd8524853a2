//! The planning grid: the static map's occupancy inflated by the robot radius (configuration-space
//! obstacles, Lozano-Pérez, "Spatial Planning: A Configuration Space Approach", IEEE Trans.
//! Computers 1983), so that a disc robot can be planned as a point on cell centres.
//!
//! A cell is blocked when the map blocks it, or when any blocked map cell — or the outside of the
//! map — lies closer than the robot radius to the cell's centre, measured from the centre to the
//! blocked cell's square. The comparison is strict: a centre exactly `radius` metres from a wall is
//! free, so a robot whose diameter equals the cell size still fits a one-cell corridor.

use crate::map::{Cell, GridMap};
use glam::Vec2;

/// Slack for the planner's clearance comparisons, as a fraction of the cell size. Exact geometry
/// (a centre exactly `radius` from a wall) is free; rounding of `f32` coordinates must not flip
/// that, so line-of-sight tests accept a segment whose clearance is short by at most this fraction
/// of a cell.
pub const GEOMETRY_EPSILON: f32 = 1e-4;

/// Occupancy of the static map inflated by the robot radius.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanningGrid {
    /// Number of columns (x direction).
    width: usize,
    /// Number of rows (y direction).
    height: usize,
    /// Edge length of one cell; metres, > 0.
    cell_size: f32,
    /// Robot radius used for the inflation; metres, >= 0.
    radius: f32,
    /// Row-major inflated occupancy, `blocked[row * width + col]`.
    blocked: Vec<bool>,
    /// Row-major occupancy of the map itself (not inflated), for exact clearance tests.
    map_blocked: Vec<bool>,
    /// Row-major, per cell, the moves of [`NEIGHBOURS_8`] a path may take from it: bit `k` set
    /// when move `k` ends on a free cell and, if diagonal, both cells beside it are free (no
    /// corner cutting). A* reads one byte per expansion instead of testing up to 16 cells.
    moves: Vec<u8>,
}

impl PlanningGrid {
    /// Inflates `map` by `radius_m` (metres; negative or NaN is treated as 0).
    pub fn new(map: &GridMap, radius_m: f32) -> Self {
        let radius = if radius_m.is_finite() && radius_m > 0.0 {
            radius_m
        } else {
            0.0
        };
        let (width, height, s) = (map.width, map.height, map.cell_size);
        // Offsets (dc, dr) whose square is closer than `radius` to the centre of cell (0, 0):
        // per axis the gap is max(0, (|k| - 1/2)·s).
        let reach = (radius / s + 0.5).ceil() as isize;
        let radius_sq = radius * radius;
        let mut offsets = Vec::new();
        for dr in -reach..=reach {
            for dc in -reach..=reach {
                let gap = |k: isize| ((k.unsigned_abs() as f32 - 0.5) * s).max(0.0);
                let (gx, gy) = (gap(dc), gap(dr));
                if gx * gx + gy * gy < radius_sq {
                    offsets.push((dc, dr));
                }
            }
        }
        let mut map_blocked = Vec::with_capacity(width * height);
        let mut blocked = Vec::with_capacity(width * height);
        for row in 0..height as isize {
            for col in 0..width as isize {
                map_blocked.push(map.is_blocked(col, row));
                let inflated = map.is_blocked(col, row)
                    || offsets
                        .iter()
                        .any(|&(dc, dr)| map.is_blocked(col + dc, row + dr));
                blocked.push(inflated);
            }
        }
        let mut grid = Self {
            width,
            height,
            cell_size: s,
            radius,
            blocked,
            map_blocked,
            moves: Vec::new(),
        };
        let moves = (0..height as isize)
            .flat_map(|r| (0..width as isize).map(move |c| (c, r)))
            .map(|(c, r)| {
                let mut mask = 0u8;
                for (k, (dc, dr)) in NEIGHBOURS_8.into_iter().enumerate() {
                    let (nc, nr) = (c + dc, r + dr);
                    let diagonal = dc != 0 && dr != 0;
                    let open = grid.is_free_at(nc, nr)
                        && (!diagonal || grid.is_free_at(nc, r) && grid.is_free_at(c, nr));
                    mask |= u8::from(open) << k;
                }
                mask
            })
            .collect();
        grid.moves = moves;
        grid
    }

    /// The moves a path may take from the cell with row-major index `index`: bit `k` stands for
    /// `NEIGHBOURS_8[k]` (see the `moves` field).
    pub fn moves_from(&self, index: usize) -> u8 {
        self.moves[index]
    }

    /// Number of columns (x direction).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows (y direction).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Edge length of one cell; metres.
    pub fn cell_size(&self) -> f32 {
        self.cell_size
    }

    /// The inflation radius; metres.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// Row-major index of `cell`, or `None` outside the grid.
    pub fn index(&self, cell: Cell) -> Option<usize> {
        (cell.0 < self.width && cell.1 < self.height).then(|| cell.1 * self.width + cell.0)
    }

    /// True when `cell` is inside the grid and free after inflation.
    pub fn is_free(&self, cell: Cell) -> bool {
        self.index(cell).is_some_and(|i| !self.blocked[i])
    }

    /// True when `(col, row)` is inside the grid and free after inflation.
    pub fn is_free_at(&self, col: isize, row: isize) -> bool {
        col >= 0 && row >= 0 && self.is_free((col as usize, row as usize))
    }

    /// True when the *map* (not inflated) blocks `(col, row)`; the outside of the map is blocked.
    pub fn is_map_blocked(&self, col: isize, row: isize) -> bool {
        if col < 0 || row < 0 || col as usize >= self.width || row as usize >= self.height {
            return true;
        }
        self.map_blocked[row as usize * self.width + col as usize]
    }

    /// Centre of `cell`; metres, world frame (the map's cell geometry, [`crate::map::cell_center`]).
    pub fn cell_center(&self, cell: Cell) -> Vec2 {
        crate::map::cell_center(self.cell_size, cell)
    }

    /// The cell containing point `p` (metres), or `None` outside the grid or for NaN.
    pub fn cell_of(&self, p: Vec2) -> Option<Cell> {
        crate::map::cell_of(self.cell_size, self.width, self.height, p)
    }

    /// The free cell nearest to `p` (metres), for a robot that stands in an inflated cell.
    ///
    /// Breadth-first search (8-connected, no corner cutting) from the cell containing `p` (a point
    /// outside the map starts from the nearest map cell) through cells the map leaves free, so the
    /// answer lies on the robot's side of a wall; the first BFS layer holding a free cell wins, and
    /// within it the centre nearest to `p` (ties: lower row, then lower column). When that search
    /// finds nothing — `p` inside a wall, or in a pocket with no free cell — the free cell with the
    /// nearest centre anywhere is returned. `None` for NaN input or a grid with no free cell.
    pub fn nearest_free(&self, p: Vec2) -> Option<Cell> {
        if !p.is_finite() {
            return None;
        }
        let size = Vec2::new(
            self.width as f32 * self.cell_size,
            self.height as f32 * self.cell_size,
        );
        let q = p.clamp(Vec2::ZERO, size);
        let seed = (
            ((q.x / self.cell_size) as usize).min(self.width - 1),
            ((q.y / self.cell_size) as usize).min(self.height - 1),
        );
        if self.is_free(seed) {
            return Some(seed);
        }
        self.nearest_free_bfs(q, seed)
            .or_else(|| self.nearest_free_anywhere(q, seed))
    }

    /// Ordering key of a candidate cell for [`PlanningGrid::nearest_free`].
    fn candidate_key(&self, q: Vec2, cell: Cell) -> (f32, usize, usize) {
        (self.cell_center(cell).distance_squared(q), cell.1, cell.0)
    }

    /// Keeps the better of `best` and `cell` under [`PlanningGrid::candidate_key`].
    fn better(&self, q: Vec2, best: Option<Cell>, cell: Cell) -> Option<Cell> {
        match best {
            Some(b) if self.candidate_key(q, b) <= self.candidate_key(q, cell) => Some(b),
            _ => Some(cell),
        }
    }

    /// Layered BFS through map-free cells; see [`PlanningGrid::nearest_free`].
    fn nearest_free_bfs(&self, q: Vec2, seed: Cell) -> Option<Cell> {
        let mut seen = vec![false; self.width * self.height];
        let mut layer = vec![seed];
        let mut next = Vec::new();
        seen[seed.1 * self.width + seed.0] = true;
        while !layer.is_empty() {
            let mut best = None;
            for &cell in &layer {
                if self.is_free(cell) {
                    best = self.better(q, best, cell);
                }
            }
            if best.is_some() {
                return best;
            }
            next.clear();
            for &(c, r) in &layer {
                let (c, r) = (c as isize, r as isize);
                for (dc, dr) in NEIGHBOURS_8 {
                    let (nc, nr) = (c + dc, r + dr);
                    let passable = !self.is_map_blocked(nc, nr)
                        && !self.is_map_blocked(nc, r)
                        && !self.is_map_blocked(c, nr);
                    if !passable {
                        continue;
                    }
                    let i = nr as usize * self.width + nc as usize;
                    if !seen[i] {
                        seen[i] = true;
                        next.push((nc as usize, nr as usize));
                    }
                }
            }
            std::mem::swap(&mut layer, &mut next);
        }
        None
    }

    /// Nearest free centre to `q` by Euclidean distance, ignoring walls: square rings around
    /// `seed`, stopping once a ring cannot hold anything nearer than the best so far.
    fn nearest_free_anywhere(&self, q: Vec2, seed: Cell) -> Option<Cell> {
        let (c0, r0) = (seed.0 as isize, seed.1 as isize);
        let mut best: Option<Cell> = None;
        for k in 0..=self.width.max(self.height) as isize {
            if let Some(b) = best {
                // Every centre in ring k is at least (k - 1/2) cells from a point in the seed cell.
                let bound = (k as f32 - 0.5) * self.cell_size;
                if bound * bound > self.candidate_key(q, b).0 {
                    break;
                }
            }
            for r in r0 - k..=r0 + k {
                let on_edge_row = r == r0 - k || r == r0 + k;
                let step = if on_edge_row { 1 } else { (2 * k).max(1) };
                let mut c = c0 - k;
                while c <= c0 + k {
                    if self.is_free_at(c, r) {
                        best = self.better(q, best, (c as usize, r as usize));
                    }
                    c += step;
                }
            }
        }
        best
    }
}

/// The 8 neighbour offsets `(dc, dr)`: orthogonal first, then diagonal; fixed order.
pub const NEIGHBOURS_8: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str], s: f32, r: f32) -> PlanningGrid {
        PlanningGrid::new(&GridMap::from_rows(rows, s).unwrap(), r)
    }

    #[test]
    fn moves_are_the_free_steps_without_corner_cutting() {
        // From (1, 1): right, left and down are open, up is the wall at (1, 0); of the
        // diagonals only down-left, to (0, 2), has both cells beside it free.
        let g = grid(&[".@..", "....", "..@.", "...."], 1.0, 0.0);
        let at = |c: usize, r: usize| g.moves_from(r * g.width() + c);
        let bits = |dirs: &[(isize, isize)]| {
            dirs.iter().fold(0u8, |m, d| {
                m | 1 << NEIGHBOURS_8.iter().position(|n| n == d).unwrap()
            })
        };
        // Rows grow downwards in the map text, so (0, -1) is the row above.
        assert_eq!(at(1, 1), bits(&[(1, 0), (-1, 0), (0, 1), (-1, 1)]));
        assert_eq!(at(0, 0) & bits(&[(1, 0)]), 0, "into the wall at (1, 0)");
        // A corner of the grid: nothing leads outside, and the diagonal ends on the wall at
        // (2, 2).
        assert_eq!(at(3, 3), bits(&[(-1, 0), (0, -1)]));
    }

    #[test]
    fn zero_radius_keeps_the_map() {
        let g = grid(&["..@", "...", "@.."], 1.0, 0.0);
        for row in 0..3 {
            for col in 0..3 {
                let map_free = !matches!((col, row), (2, 0) | (0, 2));
                assert_eq!(g.is_free((col, row)), map_free, "{col},{row}");
            }
        }
    }

    #[test]
    fn radius_of_half_a_cell_does_not_inflate() {
        // Centre exactly 0.5 cells from each neighbouring wall: free (strict comparison).
        let g = grid(&["...", "...", "..."], 1.0, 0.5);
        assert!((0..3).all(|r| (0..3).all(|c| g.is_free((c, r)))));
    }

    #[test]
    fn inflation_blocks_cells_within_the_radius_including_the_border() {
        let g = grid(&[".....", ".....", "..@..", ".....", "....."], 1.0, 0.6);
        // Border: every edge cell is within 0.5 of the outside.
        assert!(!g.is_free((0, 2)) && !g.is_free((4, 4)) && !g.is_free((2, 0)));
        // Orthogonal neighbours of the obstacle are 0.5 away: blocked.
        assert!(!g.is_free((1, 2)) && !g.is_free((2, 1)));
        // Diagonal neighbour is sqrt(0.5) ~ 0.707 away: free.
        assert!(g.is_free((1, 1)) && g.is_free((3, 3)));
    }

    #[test]
    fn nearest_free_stays_on_the_robots_side_of_a_wall() {
        // Inflated: columns 1 and 3 next to the wall are blocked; the robot stands in column 3.
        let g = grid(&[".....", ".....", "..@..", ".....", "....."], 1.0, 0.6);
        // (3, 1) and (3, 3) are equally near: the lower row wins.
        assert_eq!(g.nearest_free(Vec2::new(3.5, 2.5)), Some((3, 1)));
        assert_eq!(g.nearest_free(Vec2::new(3.5, 2.6)), Some((3, 3)));
        assert_eq!(g.nearest_free(Vec2::new(1.1, 1.2)), Some((1, 1)));
        assert_eq!(g.nearest_free(Vec2::new(2.5, 2.5)), Some((1, 1)));
        assert_eq!(g.nearest_free(Vec2::new(-5.0, 1.2)), Some((1, 1)));
        assert_eq!(g.nearest_free(Vec2::NAN), None);
    }

    #[test]
    fn nearest_free_of_a_fully_blocked_grid_is_none() {
        let g = grid(&["..", ".."], 1.0, 1.0);
        assert_eq!(g.nearest_free(Vec2::new(1.0, 1.0)), None);
    }

    #[test]
    fn cell_of_inverts_cell_center() {
        let g = grid(&["....", "...."], 0.5, 0.0);
        assert_eq!(g.cell_of(g.cell_center((3, 1))), Some((3, 1)));
        assert_eq!(g.cell_of(Vec2::new(2.0, 0.1)), None);
        assert_eq!(g.cell_of(Vec2::new(0.1, -0.1)), None);
        assert_eq!(g.cell_of(Vec2::NAN), None);
    }
}
