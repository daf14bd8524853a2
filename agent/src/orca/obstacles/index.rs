//! The bucket grid over an [`ObstacleSet`]'s edges, and the obstacle-neighbour query it answers
//! (RVO2's, with a uniform bucket grid in place of its obstacle k-d tree).

use glam::Vec2;

use super::{ObstacleNeighbor, ObstacleSet, dist_sq_point_segment, left_of};

/// Sets of at most this many edges are queried by testing every edge.
pub const LINEAR_SCAN_EDGES: usize = 64;

/// Explicit polygons get about this many buckets along the longer side of their bounding box.
pub const POLYGON_BUCKETS_PER_SIDE: f32 = 32.0;

impl ObstacleSet {
    /// Bucket coordinates of `p`, clamped to the grid.
    fn bucket_of(&self, p: Vec2) -> [u32; 2] {
        let q = ((p - self.origin) / self.bucket_size).floor();
        let clamp = |v: f32, n: usize| v.clamp(0.0, (n - 1) as f32) as u32;
        [clamp(q.x, self.cols), clamp(q.y, self.rows)]
    }

    /// Fills the bucket grid: each edge is listed in every bucket its bounding box overlaps.
    pub(super) fn build_index(&mut self, bucket_size_m: f32) {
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
