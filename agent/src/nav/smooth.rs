//! Line of sight with clearance and string-pulling path smoothing (the greedy "string pulling" /
//! post-smoothing of grid paths, Botea, Müller, Schaeffer, "Near Optimal Hierarchical
//! Path-Finding", JGD 2004; Daniel, Nash, Koenig, Felner, "Theta*: Any-Angle Path Planning on
//! Grids", JAIR 2010, §3).
//!
//! Line of sight is exact, not sampled: a segment is clear when a disc of the planning radius
//! swept along it (a capsule) overlaps no blocked map cell and stays inside the map, i.e. the
//! distance from the segment to every blocked cell's square is at least the radius (less
//! [`GEOMETRY_EPSILON`] of a cell). Only the cells whose squares can come within the radius of the
//! segment are tested: per column, the rows the segment spans over that column widened by the
//! radius. Consecutive cells of an A* path without corner cutting on the inflated grid always pass
//! this test, so smoothing never breaks a path that A* found.

use glam::Vec2;
use scenario::map::Cell;

use super::grid::{GEOMETRY_EPSILON, PlanningGrid};

/// Squared distance from `p` to the axis-aligned box `[lo, hi]`; zero inside.
fn point_box_dist_sq(p: Vec2, lo: Vec2, hi: Vec2) -> f32 {
    let d = (lo - p).max(p - hi).max(Vec2::ZERO);
    d.length_squared()
}

/// Squared distance from `p` to the segment `a`–`b`.
fn point_segment_dist_sq(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let len_sq = ab.length_squared();
    let t = if len_sq > 0.0 {
        ((p - a).dot(ab) / len_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance_squared(a + t * ab)
}

/// True when the segment `a`–`b` meets the closed box `[lo, hi]` (slab clipping, Liang–Barsky).
fn segment_meets_box(a: Vec2, b: Vec2, lo: Vec2, hi: Vec2) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for axis in 0..2 {
        let (p, dp, l, h) = (a[axis], d[axis], lo[axis], hi[axis]);
        if dp == 0.0 {
            if p < l || p > h {
                return false;
            }
            continue;
        }
        let (mut ta, mut tb) = ((l - p) / dp, (h - p) / dp);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Squared distance between the segment `a`–`b` and the box `[lo, hi]`. For disjoint convex
/// sets in the plane the minimum is attained at a vertex of one of them.
fn segment_box_dist_sq(a: Vec2, b: Vec2, lo: Vec2, hi: Vec2) -> f32 {
    if segment_meets_box(a, b, lo, hi) {
        return 0.0;
    }
    let corners = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
    corners
        .iter()
        .map(|&c| point_segment_dist_sq(c, a, b))
        .fold(
            point_box_dist_sq(a, lo, hi).min(point_box_dist_sq(b, lo, hi)),
            f32::min,
        )
}

/// True when a disc of the grid's radius can travel straight from `a` to `b` (metres) without
/// overlapping a blocked map cell or leaving the map. False for NaN or points outside the map.
pub fn line_of_sight(grid: &PlanningGrid, a: Vec2, b: Vec2) -> bool {
    capsule_clear(grid, a, b, grid.radius())
}

/// True when the bare segment `a`–`b` (metres) crosses or grazes a blocked map cell, or an
/// endpoint lies outside the map: what a robot hugging a wall needs to know about its next
/// waypoint, where [`line_of_sight`] with the planning radius fails for any target.
pub fn sight_line_blocked(grid: &PlanningGrid, a: Vec2, b: Vec2) -> bool {
    !capsule_clear(grid, a, b, 0.0)
}

/// True when a disc of radius `r` (metres, ≥ 0) travels from `a` to `b` without overlapping a
/// blocked map cell (less [`GEOMETRY_EPSILON`] of a cell of slack) and both ends are in the map.
fn capsule_clear(grid: &PlanningGrid, a: Vec2, b: Vec2, r: f32) -> bool {
    let s = grid.cell_size();
    let size = Vec2::new(grid.width() as f32 * s, grid.height() as f32 * s);
    let inside = |p: Vec2| p.is_finite() && p.cmpge(Vec2::ZERO).all() && p.cmple(size).all();
    if !inside(a) || !inside(b) {
        return false;
    }
    // Required clearance; never below the slack itself, so a point robot cannot graze a corner.
    let clearance = (r - GEOMETRY_EPSILON * s).max(GEOMETRY_EPSILON * s);
    let clearance_sq = clearance * clearance;
    let r = r.max(clearance);
    let (lo, hi) = (a.min(b), a.max(b));
    let d = b - a;
    let last_col = grid.width() as isize;
    let last_row = grid.height() as isize;
    let col_lo = (((lo.x - r) / s).floor() as isize).max(-1);
    let col_hi = (((hi.x + r) / s).floor() as isize).min(last_col);
    for col in col_lo..=col_hi {
        // The part of the segment whose x lies within r of this column.
        let x0 = (col as f32 * s - r).max(lo.x);
        let x1 = ((col + 1) as f32 * s + r).min(hi.x);
        if x0 > x1 {
            continue;
        }
        let (y0, y1) = if d.x == 0.0 {
            (lo.y, hi.y)
        } else {
            let y_at = |x: f32| a.y + ((x - a.x) / d.x).clamp(0.0, 1.0) * d.y;
            let (ya, yb) = (y_at(x0), y_at(x1));
            (ya.min(yb), ya.max(yb))
        };
        let row_lo = (((y0 - r) / s).floor() as isize).max(-1);
        let row_hi = (((y1 + r) / s).floor() as isize).min(last_row);
        for row in row_lo..=row_hi {
            if !grid.is_map_blocked(col, row) {
                continue;
            }
            let cell_lo = Vec2::new(col as f32 * s, row as f32 * s);
            let cell_hi = cell_lo + Vec2::splat(s);
            if segment_box_dist_sq(a, b, cell_lo, cell_hi) < clearance_sq {
                return false;
            }
        }
    }
    true
}

/// Turns an A* cell path into waypoints by string pulling: the points `start`, the centres of
/// `cells`, `goal` are visited in order, and each waypoint is joined directly to the farthest
/// following point it can see ([`line_of_sight`]); a point that cannot see its successor is
/// still joined to it (the robot's own position may lie closer to a wall than the radius).
/// The result starts with `start` and ends with `goal`; consecutive duplicates are removed.
pub fn smooth_path(grid: &PlanningGrid, start: Vec2, cells: &[Cell], goal: Vec2) -> Vec<Vec2> {
    let mut points = Vec::with_capacity(cells.len() + 2);
    points.push(start);
    points.extend(cells.iter().map(|&c| grid.cell_center(c)));
    points.push(goal);
    points.dedup();
    let mut out = vec![points[0]];
    let mut anchor = 0;
    let mut visible = 1; // farthest point known to be joined to `anchor`
    while visible + 1 < points.len() {
        if line_of_sight(grid, points[anchor], points[visible + 1]) {
            visible += 1;
        } else {
            out.push(points[visible]);
            anchor = visible;
            visible = anchor + 1;
        }
    }
    if points.len() > 1 {
        out.push(points[points.len() - 1]);
    }
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::astar::AStar;
    use scenario::map::GridMap;

    fn grid(rows: &[&str], r: f32) -> PlanningGrid {
        PlanningGrid::new(&GridMap::from_rows(rows, 1.0).unwrap(), r)
    }

    #[test]
    fn segment_box_distance() {
        let (lo, hi) = (Vec2::ZERO, Vec2::ONE);
        let d = |a: Vec2, b: Vec2| segment_box_dist_sq(a, b, lo, hi).sqrt();
        assert_eq!(d(Vec2::new(-1.0, 0.5), Vec2::new(2.0, 0.5)), 0.0);
        assert!((d(Vec2::new(-1.0, 2.0), Vec2::new(2.0, 2.0)) - 1.0).abs() < 1e-6);
        // Passing a corner diagonally: the corner is the nearest point.
        let dd = d(Vec2::new(3.0, 0.0), Vec2::new(0.0, 3.0));
        assert!((dd - 0.5f32.sqrt()).abs() < 1e-6, "{dd}");
        // Degenerate segment (a point).
        assert!((d(Vec2::new(3.0, 0.5), Vec2::new(3.0, 0.5)) - 2.0).abs() < 1e-6);
    }

    #[test]
    fn open_map_is_visible_and_walls_block() {
        let g = grid(&[".....", ".....", "..@..", ".....", "....."], 0.3);
        let c = |col: usize, row: usize| g.cell_center((col, row));
        assert!(line_of_sight(&g, c(1, 1), c(3, 1)));
        assert!(!line_of_sight(&g, c(1, 2), c(3, 2)));
        // The diagonal x + y = 5 touches the obstacle's corners (2,3) and (3,2).
        assert!(!line_of_sight(&g, c(1, 3), c(3, 1)));
        // Grazing: the segment y = 1.5 passes 0.5 from the obstacle, more than 0.3.
        assert!(line_of_sight(&g, Vec2::new(0.5, 1.5), Vec2::new(4.5, 1.5)));
    }

    #[test]
    fn clearance_is_respected() {
        let rows = [".....", ".....", "..@..", ".....", "....."];
        // Segment at y = 1.75 runs 0.25 from the obstacle's top face (y = 2).
        let (a, b) = (Vec2::new(0.8, 1.75), Vec2::new(4.2, 1.75));
        assert!(line_of_sight(&grid(&rows, 0.2), a, b));
        assert!(!line_of_sight(&grid(&rows, 0.3), a, b));
        // The map border counts as a wall.
        let (a, b) = (Vec2::new(0.1, 2.5), Vec2::new(4.9, 2.5));
        assert!(!line_of_sight(&grid(&["....."; 5], 0.2), a, b));
        assert!(line_of_sight(&grid(&["....."; 5], 0.05), a, b));
    }

    #[test]
    fn a_bare_sight_line_ignores_clearance_but_not_walls() {
        let rows = [".....", ".....", "..@..", ".....", "....."];
        let g = grid(&rows, 0.3);
        // 0.05 m from the obstacle's top face: too close for the planning radius, still in sight.
        let (a, b) = (Vec2::new(0.8, 1.95), Vec2::new(4.2, 1.95));
        assert!(!line_of_sight(&g, a, b));
        assert!(!sight_line_blocked(&g, a, b));
        // Through the obstacle, or out of the map: blocked.
        assert!(sight_line_blocked(
            &g,
            Vec2::new(0.8, 2.5),
            Vec2::new(4.2, 2.5)
        ));
        assert!(sight_line_blocked(&g, a, Vec2::new(-0.5, 1.0)));
        assert!(sight_line_blocked(&g, a, Vec2::NAN));
    }

    #[test]
    fn degenerate_segments() {
        let g = grid(&["...", "...", "..."], 0.2);
        let p = Vec2::new(1.5, 1.5);
        assert!(line_of_sight(&g, p, p));
        assert!(!line_of_sight(&g, p, Vec2::NAN));
        assert!(!line_of_sight(&g, p, Vec2::new(-1.0, 1.5)));
        // Zero radius still refuses to pass through a blocked cell.
        let g = grid(&[".@."], 0.0);
        assert!(!line_of_sight(&g, Vec2::new(0.5, 0.5), Vec2::new(2.5, 0.5)));
    }

    #[test]
    fn consecutive_astar_cells_always_see_each_other() {
        // Radius exactly half a cell is the tightest clearance a free centre can have.
        for r in [0.0, 0.3, 0.5] {
            let g = grid(&["......", ".@@@..", "....@.", "@@..@.", "......"], r);
            let Some(path) = AStar::new().plan(&g, (0, 0), (5, 4)) else {
                continue;
            };
            for w in path.windows(2) {
                let (a, b) = (g.cell_center(w[0]), g.cell_center(w[1]));
                assert!(line_of_sight(&g, a, b), "r {r}: {w:?}");
            }
        }
    }

    #[test]
    fn smoothing_pulls_the_string_around_a_corner() {
        let g = grid(&["......", "......", "@@@@..", "......"], 0.25);
        let cells = AStar::new().plan(&g, (0, 3), (0, 0)).unwrap();
        let (start, goal) = (Vec2::new(0.5, 3.5), Vec2::new(0.3, 0.4));
        let wp = smooth_path(&g, start, &cells, goal);
        assert_eq!((wp[0], *wp.last().unwrap()), (start, goal));
        assert!(wp.len() <= 4 && wp.len() < cells.len(), "{wp:?}");
        for w in wp.windows(2) {
            assert!(line_of_sight(&g, w[0], w[1]), "{wp:?}");
        }
        let length: f32 = wp.windows(2).map(|w| w[0].distance(w[1])).sum();
        let cell_length = crate::nav::astar::path_cost(&cells);
        assert!(length < cell_length, "{length} vs {cell_length}");
    }

    #[test]
    fn smoothing_of_a_single_cell() {
        let g = grid(&["..", ".."], 0.2);
        let (a, b) = (Vec2::new(0.3, 0.3), Vec2::new(0.7, 0.6));
        assert_eq!(smooth_path(&g, a, &[(0, 0)], b), vec![a, b]);
        assert_eq!(smooth_path(&g, a, &[(0, 0)], a), vec![a]);
    }
}
