//! Static obstacles for ORCA: closed polygons in the representation of the RVO2 library (van den
//! Berg, Guy, Snape, Lin, Manocha, RVO2 `Obstacle.h`, `RVOSimulator::addObstacle`), and a uniform
//! bucket grid to find the edges near a robot.
//!
//! Orientation. Each vertex starts a directed edge to the next vertex, and the free side of every
//! edge is on its **right**: `det(direction, p − start) < 0` for a free point `p`, where
//! `det(a, b) = a.x·b.y − a.y·b.x`. Everything is stated with `det` alone, so it holds in our frame
//! (`y` grows with the map row, which looks "downward" on a printout) exactly as in RVO2's: a solid
//! obstacle's vertices run with positive shoelace area (counter-clockwise in the `(x, y)` plane,
//! clockwise as drawn on a printout), and a bounding polygon (the map border, a room) runs with
//! negative area. A vertex is convex when `left_of(prev, this, next) >= 0`, i.e. its corner
//! juts into free space; a two-vertex polygon is a thin segment with both sides free and both
//! vertices convex.
//!
//! From a grid map the polygons are the boundaries between blocked and free cells, the outside of
//! the map counting as blocked; collinear unit edges are merged. Where two blocked cells touch only
//! at a corner, the boundary turns left, so each polygon holds edge-connected cells only and never
//! touches itself.

use glam::Vec2;
use scenario::map::GridMap;

use super::lines::det;

/// Buckets of a grid map's obstacle index span this many cells.
pub const GRID_BUCKET_CELLS: f32 = 4.0;

/// Sets of at most this many edges are queried by testing every edge.
pub const LINEAR_SCAN_EDGES: usize = 64;

/// Explicit polygons get about this many buckets along the longer side of their bounding box.
pub const POLYGON_BUCKETS_PER_SIDE: f32 = 32.0;

/// RVO2's `leftOf(a, b, c)`: positive when `c` lies to the left of the line from `a` to `b`.
pub fn left_of(a: Vec2, b: Vec2, c: Vec2) -> f32 {
    det(a - c, b - a)
}

/// Shoelace signed area of a closed polygon; square metres. Positive: solid-obstacle orientation.
pub fn signed_area(polygon: &[Vec2]) -> f32 {
    let n = polygon.len();
    (0..n)
        .map(|i| det(polygon[i], polygon[(i + 1) % n]))
        .sum::<f32>()
        * 0.5
}

/// Squared distance from `p` to the segment `a`–`b`; square metres.
pub fn dist_sq_point_segment(a: Vec2, b: Vec2, p: Vec2) -> f32 {
    let ab = b - a;
    let r = (p - a).dot(ab) / ab.length_squared();
    if r < 0.0 {
        p.distance_squared(a)
    } else if r > 1.0 {
        p.distance_squared(b)
    } else {
        p.distance_squared(a + r * ab)
    }
}

/// One obstacle vertex, which starts the edge to `next`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleVertex {
    /// Position; metres, world frame.
    pub point: Vec2,
    /// Unit vector from this vertex to the next one.
    pub unit_dir: Vec2,
    /// True when the corner juts into free space (see the module doc).
    pub is_convex: bool,
    /// Index of the next vertex of the same polygon.
    pub next: u32,
    /// Index of the previous vertex of the same polygon.
    pub prev: u32,
}

/// An obstacle edge near a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleNeighbor {
    /// Squared distance from the query point to the edge; square metres.
    pub dist_sq: f32,
    /// The edge, named by its start vertex.
    pub edge: u32,
}

/// Obstacle polygons with a bucket index over their edges.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObstacleSet {
    /// All vertices; polygon `k` occupies a contiguous range.
    vertices: Vec<ObstacleVertex>,
    /// Number of polygons.
    polygon_count: usize,
    /// Lower corner of the bucket grid; metres.
    origin: Vec2,
    /// Edge length of one bucket; metres, > 0.
    bucket_size: f32,
    /// Bucket grid columns.
    cols: usize,
    /// Bucket grid rows.
    rows: usize,
    /// Per bucket `b` (row-major), its edges are `bucket_edges[bucket_start[b]..bucket_start[b+1]]`.
    bucket_start: Vec<u32>,
    /// Edge ids, grouped by bucket, ascending within a bucket.
    bucket_edges: Vec<u32>,
    /// Per edge, the lowest bucket `(col, row)` its bounding box overlaps (for de-duplication).
    edge_bucket_lo: Vec<[u32; 2]>,
    /// Per polygon: bounding box (lower, upper corner) and its vertex range; used by the
    /// linear scan of small sets.
    polygon_bounds: Vec<(Vec2, Vec2, u32, u32)>,
}

impl ObstacleSet {
    /// No obstacles.
    pub fn empty() -> Self {
        Self::default()
    }

    /// Builds the set from polygons already in RVO2 orientation (see the module doc), indexing
    /// the edges in square buckets of `bucket_size_m` metres (non-positive: chosen from the extent).
    /// Repeated consecutive vertices (and a closing copy of the first) are dropped; polygons left
    /// with fewer than two vertices are ignored.
    pub fn new(polygons: &[Vec<Vec2>], bucket_size_m: f32) -> Self {
        let mut vertices = Vec::new();
        let mut polygon_count = 0;
        let mut polygon_bounds = Vec::new();
        let mut clean = Vec::new();
        for polygon in polygons {
            clean.clear();
            clean.extend(polygon.iter().copied().filter(|p| p.is_finite()));
            clean.dedup();
            while clean.len() > 1 && clean.first() == clean.last() {
                clean.pop();
            }
            let n = clean.len();
            if n < 2 {
                continue;
            }
            let base = vertices.len();
            for i in 0..n {
                let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
                vertices.push(ObstacleVertex {
                    point: clean[i],
                    unit_dir: (clean[next] - clean[i]).normalize(),
                    is_convex: n == 2 || left_of(clean[prev], clean[i], clean[next]) >= 0.0,
                    next: (base + next) as u32,
                    prev: (base + prev) as u32,
                });
            }
            let lo = clean.iter().fold(Vec2::INFINITY, |a, b| a.min(*b));
            let hi = clean.iter().fold(Vec2::NEG_INFINITY, |a, b| a.max(*b));
            polygon_bounds.push((lo, hi, base as u32, (base + n) as u32));
            polygon_count += 1;
        }
        let mut set = Self {
            vertices,
            polygon_count,
            polygon_bounds,
            ..Self::default()
        };
        set.build_index(bucket_size_m);
        set
    }

    /// Solid `obstacles` (any orientation; each is turned to positive area) and an optional
    /// bounding polygon that the robots stay inside (turned to negative area). Two-vertex
    /// polygons are thin walls and keep their order.
    pub fn from_polygons(obstacles: &[Vec<Vec2>], boundary: Option<&[Vec2]>) -> Self {
        let oriented = |poly: &[Vec2], solid: bool| {
            let mut p = poly.to_vec();
            if p.len() > 2 && (signed_area(&p) > 0.0) != solid {
                p.reverse();
            }
            p
        };
        let mut polygons: Vec<Vec<Vec2>> = obstacles.iter().map(|p| oriented(p, true)).collect();
        if let Some(b) = boundary {
            polygons.push(oriented(b, false));
        }
        Self::new(&polygons, 0.0)
    }

    /// Traces the boundaries between blocked and free cells of `map` (the outside counting as
    /// blocked) into polygons; see the module doc.
    pub fn from_grid_map(map: &GridMap) -> Self {
        Self::new(&trace_grid(map), GRID_BUCKET_CELLS * map.cell_size)
    }

    /// All vertices; vertex `i` starts edge `i`.
    pub fn vertices(&self) -> &[ObstacleVertex] {
        &self.vertices
    }

    /// Number of vertices (= number of edges).
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// True when there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Number of polygons.
    pub fn polygon_count(&self) -> usize {
        self.polygon_count
    }

    /// Endpoints of edge `edge`; metres.
    pub fn edge(&self, edge: u32) -> (Vec2, Vec2) {
        let v = &self.vertices[edge as usize];
        (v.point, self.vertices[v.next as usize].point)
    }

    /// The polygons as vertex lists, in storage order.
    pub fn polygons(&self) -> Vec<Vec<Vec2>> {
        let mut out = Vec::with_capacity(self.polygon_count);
        let mut i = 0;
        while i < self.vertices.len() {
            let start = i;
            let mut poly = vec![self.vertices[i].point];
            while self.vertices[i].next as usize != start {
                i = self.vertices[i].next as usize;
                poly.push(self.vertices[i].point);
            }
            out.push(poly);
            i += 1;
        }
        out
    }

    /// Bucket coordinates of `p`, clamped to the grid.
    fn bucket_of(&self, p: Vec2) -> [u32; 2] {
        let q = ((p - self.origin) / self.bucket_size).floor();
        let clamp = |v: f32, n: usize| v.clamp(0.0, (n - 1) as f32) as u32;
        [clamp(q.x, self.cols), clamp(q.y, self.rows)]
    }

    /// Fills the bucket grid: each edge is listed in every bucket its bounding box overlaps.
    fn build_index(&mut self, bucket_size_m: f32) {
        if self.vertices.is_empty() {
            return;
        }
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for v in &self.vertices {
            lo = lo.min(v.point);
            hi = hi.max(v.point);
        }
        let extent = (hi - lo).max_element();
        self.bucket_size = if bucket_size_m.is_finite() && bucket_size_m > 0.0 {
            bucket_size_m
        } else {
            (extent / POLYGON_BUCKETS_PER_SIDE).max(1e-3)
        };
        self.origin = lo;
        let cells = ((hi - lo) / self.bucket_size).floor();
        self.cols = cells.x as usize + 1;
        self.rows = cells.y as usize + 1;
        let ranges: Vec<([u32; 2], [u32; 2])> = (0..self.vertices.len() as u32)
            .map(|e| {
                let (a, b) = self.edge(e);
                (self.bucket_of(a.min(b)), self.bucket_of(a.max(b)))
            })
            .collect();
        let mut counts = vec![0u32; self.cols * self.rows + 1];
        for (l, h) in &ranges {
            for r in l[1]..=h[1] {
                for c in l[0]..=h[0] {
                    counts[r as usize * self.cols + c as usize + 1] += 1;
                }
            }
        }
        for b in 1..counts.len() {
            counts[b] += counts[b - 1];
        }
        let mut fill = counts.clone();
        self.bucket_edges = vec![0; counts[counts.len() - 1] as usize];
        for (e, (l, h)) in ranges.iter().enumerate() {
            for r in l[1]..=h[1] {
                for c in l[0]..=h[0] {
                    let b = r as usize * self.cols + c as usize;
                    self.bucket_edges[fill[b] as usize] = e as u32;
                    fill[b] += 1;
                }
            }
        }
        self.bucket_start = counts;
        self.edge_bucket_lo = ranges.into_iter().map(|(l, _)| l).collect();
    }

    /// Edges closer than `range` (metres) to `point` that have `point` on their free (right)
    /// side, as RVO2's obstacle-neighbour query, written to `out` sorted by squared distance, ties
    /// by edge id. `out` is cleared first; no allocation once it has grown.
    pub fn query(&self, point: Vec2, range: f32, out: &mut Vec<ObstacleNeighbor>) {
        out.clear();
        if self.vertices.is_empty() || !point.is_finite() || range.is_nan() || range <= 0.0 {
            return;
        }
        let far = self.origin + Vec2::new(self.cols as f32, self.rows as f32) * self.bucket_size;
        if (point + range).cmplt(self.origin).any() || (point - range).cmpgt(far).any() {
            return;
        }
        let range_sq = range * range;
        if self.vertices.len() <= LINEAR_SCAN_EDGES {
            // A handful of edges: testing each (of the polygons whose box is in range) beats
            // walking the buckets of a large range.
            for &(lo, hi, first, end) in &self.polygon_bounds {
                if (point + range).cmplt(lo).any() || (point - range).cmpgt(hi).any() {
                    continue;
                }
                for e in first..end {
                    let v = &self.vertices[e as usize];
                    let b = self.vertices[v.next as usize].point;
                    if left_of(v.point, b, point) >= 0.0 {
                        continue;
                    }
                    let dist_sq = dist_sq_point_segment(v.point, b, point);
                    if dist_sq < range_sq {
                        out.push(ObstacleNeighbor { dist_sq, edge: e });
                    }
                }
            }
            out.sort_unstable_by(|x, y| x.dist_sq.total_cmp(&y.dist_sq).then(x.edge.cmp(&y.edge)));
            return;
        }
        let [c0, r0] = self.bucket_of(point - range);
        let [c1, r1] = self.bucket_of(point + range);
        for r in r0..=r1 {
            for c in c0..=c1 {
                let b = r as usize * self.cols + c as usize;
                let edges = &self.bucket_edges
                    [self.bucket_start[b] as usize..self.bucket_start[b + 1] as usize];
                for &e in edges {
                    // Report an edge only from the first bucket shared by it and the query.
                    let [ec, er] = self.edge_bucket_lo[e as usize];
                    if ec.max(c0) != c || er.max(r0) != r {
                        continue;
                    }
                    let (a, b) = self.edge(e);
                    // Try the edge only if the point is on its right (free) side.
                    if left_of(a, b, point) >= 0.0 {
                        continue;
                    }
                    let dist_sq = dist_sq_point_segment(a, b, point);
                    if dist_sq < range_sq {
                        out.push(ObstacleNeighbor { dist_sq, edge: e });
                    }
                }
            }
        }
        out.sort_unstable_by(|x, y| x.dist_sq.total_cmp(&y.dist_sq).then(x.edge.cmp(&y.edge)));
    }
}

/// No edge.
const NONE: u32 = u32::MAX;

/// Boundary polygons between blocked and free cells (outside blocked), free side on the right,
/// collinear edges merged; metres.
fn trace_grid(map: &GridMap) -> Vec<Vec<Vec2>> {
    let (w, h) = (map.width, map.height);
    let vw = w + 1;
    let vertex = |i: usize, j: usize| (j * vw + i) as u32;
    // Unit edges (from, to, direction), emitted per free cell in row-major order. Directions are
    // numbered counter-clockwise, `0: +x, 1: +y, 2: −x, 3: −y`, so a left turn is `+1 mod 4`.
    let mut edges: Vec<(u32, u32, u8)> = Vec::new();
    for row in 0..h {
        for col in 0..w {
            let (c, r) = (col as isize, row as isize);
            if map.is_blocked(c, r) {
                continue;
            }
            // Each edge keeps the free cell (col, row) on its right.
            if map.is_blocked(c, r - 1) {
                edges.push((vertex(col + 1, row), vertex(col, row), 2));
            }
            if map.is_blocked(c, r + 1) {
                edges.push((vertex(col, row + 1), vertex(col + 1, row + 1), 0));
            }
            if map.is_blocked(c - 1, r) {
                edges.push((vertex(col, row), vertex(col, row + 1), 1));
            }
            if map.is_blocked(c + 1, r) {
                edges.push((vertex(col + 1, row + 1), vertex(col + 1, row), 3));
            }
        }
    }
    let mut outgoing = vec![[NONE; 2]; vw * (h + 1)];
    for (e, &(from, _, _)) in edges.iter().enumerate() {
        let slot = &mut outgoing[from as usize];
        let k = usize::from(slot[0] != NONE);
        slot[k] = e as u32;
    }
    let s = map.cell_size;
    let point = |v: u32| Vec2::new((v as usize % vw) as f32 * s, (v as usize / vw) as f32 * s);
    let mut used = vec![false; edges.len()];
    let mut polygons = Vec::new();
    let mut loop_edges = Vec::new();
    for first in 0..edges.len() {
        if used[first] {
            continue;
        }
        loop_edges.clear();
        let mut e = first;
        while !used[e] {
            used[e] = true;
            loop_edges.push(e);
            let (_, to, dir) = edges[e];
            let [a, b] = outgoing[to as usize];
            // Where blocked cells touch at a corner (two ways out), turn left.
            e = if b == NONE || edges[a as usize].2 == (dir + 1) % 4 {
                a as usize
            } else {
                b as usize
            };
        }
        debug_assert_eq!(e, first, "boundary loop did not close");
        let n = loop_edges.len();
        let polygon: Vec<Vec2> = (0..n)
            .filter(|&k| edges[loop_edges[k]].2 != edges[loop_edges[(k + n - 1) % n]].2)
            .map(|k| point(edges[loop_edges[k]].0))
            .collect();
        polygons.push(polygon);
    }
    polygons
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::path::Path;

    fn map(rows: &[&str]) -> GridMap {
        GridMap::from_rows(rows, 1.0).unwrap()
    }

    /// Every edge has a free cell just right of its midpoint and a blocked cell just left.
    fn assert_free_on_the_right(m: &GridMap, set: &ObstacleSet) {
        for e in 0..set.len() as u32 {
            let (a, b) = set.edge(e);
            let d = (b - a).normalize();
            let right = Vec2::new(d.y, -d.x) * 0.25 * m.cell_size;
            // Probe next to every unit cell along the edge.
            let steps = ((b - a).length() / m.cell_size).round() as usize;
            for k in 0..steps {
                let mid = a + d * (k as f32 + 0.5) * m.cell_size;
                let cell = |p: Vec2| {
                    let q = (p / m.cell_size).floor();
                    (q.x as isize, q.y as isize)
                };
                let (fc, fr) = cell(mid + right);
                let (bc, br) = cell(mid - right);
                assert!(
                    !m.is_blocked(fc, fr),
                    "edge {e} {a}->{b}: right side blocked"
                );
                assert!(m.is_blocked(bc, br), "edge {e} {a}->{b}: left side free");
            }
        }
    }

    #[test]
    fn single_block_is_a_positive_convex_square_inside_a_negative_border() {
        let m = map(&["...", ".@.", "..."]);
        let set = ObstacleSet::from_grid_map(&m);
        let polys = set.polygons();
        assert_eq!(polys.len(), 2);
        let areas: Vec<f32> = polys.iter().map(|p| signed_area(p)).collect();
        let (border, block) = if areas[0] < 0.0 { (0, 1) } else { (1, 0) };
        assert_eq!(areas[border], -9.0);
        assert_eq!(areas[block], 1.0);
        assert_eq!((polys[border].len(), polys[block].len()), (4, 4));
        for v in set.vertices() {
            let in_block = v.point.x > 0.5 && v.point.x < 2.5 && v.point.y > 0.5 && v.point.y < 2.5;
            assert_eq!(v.is_convex, in_block, "{v:?}");
        }
        assert_free_on_the_right(&m, &set);
    }

    #[test]
    fn collinear_edges_are_merged() {
        let set = ObstacleSet::from_grid_map(&map(&["......", ".@@@@.", "......"]));
        let polys = set.polygons();
        assert_eq!(polys.iter().map(Vec::len).collect::<Vec<_>>(), vec![4, 4]);
    }

    #[test]
    fn corner_touching_blocks_are_separate_polygons() {
        let m = map(&["....", ".@..", "..@.", "...."]);
        let set = ObstacleSet::from_grid_map(&m);
        assert_eq!(set.polygon_count(), 3);
        assert!(set.polygons().iter().all(|p| p.len() == 4));
        assert_free_on_the_right(&m, &set);
        // Concave L-shape: one non-convex vertex.
        let m = map(&["....", ".@@.", ".@..", "...."]);
        let set = ObstacleSet::from_grid_map(&m);
        let reflex = set
            .vertices()
            .iter()
            .filter(|v| !v.is_convex && v.point.x > 0.5 && v.point.x < 3.5)
            .count();
        assert_eq!(reflex, 1);
        assert_free_on_the_right(&m, &set);
    }

    #[test]
    fn border_touching_obstacles_join_the_border() {
        let m = map(&["..@..", ".....", "....."]);
        let set = ObstacleSet::from_grid_map(&m);
        assert_eq!(set.polygon_count(), 1);
        assert_eq!(set.len(), 8);
        assert_free_on_the_right(&m, &set);
    }

    #[test]
    fn shared_maps_trace_with_free_space_on_the_right() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../maps"));
        for name in ["open_64.map", "tight_64.map"] {
            let m = GridMap::load(&dir.join(name), 0.5).unwrap();
            let set = ObstacleSet::from_grid_map(&m);
            assert_free_on_the_right(&m, &set);
            // Total boundary length equals the number of blocked/free cell faces.
            let mut faces = 0;
            for r in 0..m.height as isize {
                for c in 0..m.width as isize {
                    if !m.is_blocked(c, r) {
                        faces += [(1, 0), (-1, 0), (0, 1), (0, -1)]
                            .iter()
                            .filter(|(dc, dr)| m.is_blocked(c + dc, r + dr))
                            .count();
                    }
                }
            }
            let total: f32 = (0..set.len() as u32)
                .map(|e| {
                    let (a, b) = set.edge(e);
                    a.distance(b)
                })
                .sum();
            assert!((total - faces as f32 * 0.5).abs() < 1e-2, "{name}");
        }
    }

    #[test]
    fn from_polygons_orients_obstacles_and_boundary() {
        let square = vec![
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 2.0),
            Vec2::new(2.0, 2.0),
            Vec2::new(2.0, 1.0),
        ];
        let room = vec![
            Vec2::ZERO,
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 4.0),
            Vec2::new(0.0, 4.0),
        ];
        let set = ObstacleSet::from_polygons(&[square], Some(&room));
        let polys = set.polygons();
        assert!(signed_area(&polys[0]) > 0.0 && signed_area(&polys[1]) < 0.0);
        assert!(set.vertices()[..4].iter().all(|v| v.is_convex));
        assert!(set.vertices()[4..].iter().all(|v| !v.is_convex));
        // Degenerate input: duplicates, a closing copy, a single point, a thin wall.
        let set = ObstacleSet::from_polygons(
            &[
                vec![Vec2::ZERO, Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::ZERO],
                vec![Vec2::NAN],
                vec![Vec2::new(5.0, 5.0), Vec2::new(6.0, 5.0)],
            ],
            None,
        );
        assert_eq!(set.polygon_count(), 2);
        assert_eq!(set.len(), 5);
        assert!(set.vertices()[3].is_convex && set.vertices()[4].is_convex);
    }

    #[test]
    fn query_matches_brute_force_and_is_sorted() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut squares = Vec::new();
        for _ in 0..40 {
            let c = Vec2::new(rng.random_range(0.0..30.0), rng.random_range(0.0..30.0));
            let h = rng.random_range(0.1..1.5);
            squares.push(vec![
                c + Vec2::new(-h, -h),
                c + Vec2::new(h, -h),
                c + Vec2::new(h, h),
                c + Vec2::new(-h, h),
            ]);
        }
        let set = ObstacleSet::from_polygons(&squares, None);
        let mut out = Vec::new();
        for _ in 0..300 {
            let p = Vec2::new(rng.random_range(-3.0..33.0), rng.random_range(-3.0..33.0));
            let range = rng.random_range(0.1..6.0);
            set.query(p, range, &mut out);
            let mut brute: Vec<ObstacleNeighbor> = (0..set.len() as u32)
                .filter_map(|e| {
                    let (a, b) = set.edge(e);
                    let dist_sq = dist_sq_point_segment(a, b, p);
                    (left_of(a, b, p) < 0.0 && dist_sq < range * range)
                        .then_some(ObstacleNeighbor { dist_sq, edge: e })
                })
                .collect();
            brute.sort_by(|x, y| x.dist_sq.total_cmp(&y.dist_sq).then(x.edge.cmp(&y.edge)));
            assert_eq!(out, brute, "{p} {range}");
        }
        ObstacleSet::empty().query(Vec2::ZERO, 1.0, &mut out);
        assert!(out.is_empty());
        set.query(Vec2::NAN, 1.0, &mut out);
        assert!(out.is_empty());
    }
}
