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

mod geometry;
mod index;
#[cfg(test)]
mod tests;
mod trace;

use glam::Vec2;
use scenario::map::GridMap;

pub use geometry::{dist_sq_point_segment, left_of, signed_area};
pub use index::{LINEAR_SCAN_EDGES, POLYGON_BUCKETS_PER_SIDE};

use trace::trace_grid;

/// Buckets of a grid map's obstacle index span this many cells.
pub const GRID_BUCKET_CELLS: f32 = 4.0;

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
}
