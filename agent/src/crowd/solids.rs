//! The solid obstacles as the crowd measures them: how deep a body reaches into one.

use glam::Vec2;

use super::Ctx;
use crate::orca::obstacles::dist_sq_point_segment;

/// A solid polygon with its bounding box, for penetration checks.
#[derive(Clone, Debug)]
pub(super) struct Solid {
    points: Vec<Vec2>,
    lo: Vec2,
    hi: Vec2,
}

impl Solid {
    /// `points` with its bounding box.
    pub(super) fn new(points: &[Vec2]) -> Self {
        Self {
            lo: points.iter().fold(Vec2::INFINITY, |a, b| a.min(*b)),
            hi: points.iter().fold(Vec2::NEG_INFINITY, |a, b| a.max(*b)),
            points: points.to_vec(),
        }
    }
}

impl Ctx<'_> {
    /// How deep the disc at `p` reaches into a solid obstacle; metres.
    pub(super) fn penetration(&self, p: Vec2) -> f32 {
        let r = self.cfg.orca.radius;
        let mut deepest = 0.0f32;
        for s in self.solids {
            if (p + r).cmplt(s.lo).any() || (p - r).cmpgt(s.hi).any() {
                continue;
            }
            let n = s.points.len();
            let mut inside = false;
            let mut d_sq = f32::INFINITY;
            for k in 0..n {
                let (a, b) = (s.points[k], s.points[(k + 1) % n]);
                d_sq = d_sq.min(dist_sq_point_segment(a, b, p));
                if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x)
                {
                    inside = !inside;
                }
            }
            let d = d_sq.sqrt();
            deepest = deepest.max(if inside { r + d } else { r - d });
        }
        deepest
    }
}
