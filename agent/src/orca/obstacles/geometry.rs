//! The plane geometry of obstacle edges, in RVO2's terms: which side of an edge a point is on,
//! the orientation of a polygon, and the distance to a segment.

use glam::Vec2;

use crate::orca::lines::det;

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
