//! Contact detection: robots are discs, static obstacles are the map's blocked cells (and the
//! outside of the map), both as parry2d shapes.
//!
//! A contact is an overlap deeper than [`CONTACT_EPS`]; a **collision** is counted once per
//! contact episode — for a pair of robots, or for a robot against the static map — from the tick
//! the overlap starts until the tick it ends. Broad phase: a uniform grid of robots with cells
//! at least one robot diameter wide, so the cost is O(N) for bounded density; the static check
//! only looks at map cells under the robot's disc. The [`ContactReport`] of a tick names the
//! episodes that began in it (robot pairs and robots against the map), which is what the
//! trajectory log records as collision events.

use std::collections::BTreeSet;

use glam::Vec2;
use parry2d::math::Pose;
use parry2d::query;
use parry2d::shape::{Ball, Cuboid};

use scenario::map::GridMap;

/// Overlap below this depth is not a contact; metres.
pub const CONTACT_EPS: f32 = 1e-4;

/// One disc to check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Robot id.
    pub id: u32,
    /// Centre; metres.
    pub center: Vec2,
    /// Radius; metres.
    pub radius: f32,
}

/// What one tick's contact check found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactReport {
    /// The robot pairs `(a, b)`, `a < b`, whose collision started this tick, ascending: one
    /// entry per new contact episode.
    pub new_pairs: Vec<(u32, u32)>,
    /// The robots whose collision with the static map started this tick, ascending.
    pub new_walls: Vec<u32>,
    /// Smallest centre distance between any two discs this tick; metres (+inf for < 2 discs).
    pub min_separation_m: f32,
    /// Deepest overlap of a disc with the static map this tick; metres (0 when none).
    pub max_obstacle_penetration_m: f32,
}

impl ContactReport {
    /// Collisions that started this tick between robots (`new_pairs.len()`).
    pub fn new_agent_agent(&self) -> u32 {
        self.new_pairs.len() as u32
    }

    /// Collisions that started this tick against the static map (`new_walls.len()`).
    pub fn new_agent_obstacle(&self) -> u32 {
        self.new_walls.len() as u32
    }
}

/// Contact episodes in progress, carried from tick to tick.
#[derive(Clone, Debug, Default)]
pub struct ContactTracker {
    pairs: BTreeSet<(u32, u32)>,
    walls: BTreeSet<u32>,
    cell_buf: Vec<(u32, u32)>,
}

impl ContactTracker {
    /// Checks all `discs` against each other and against `map`; discs must be sorted by id.
    pub fn check(&mut self, discs: &[Disc], map: &GridMap) -> ContactReport {
        let mut report = ContactReport {
            min_separation_m: f32::INFINITY,
            ..ContactReport::default()
        };
        // --- robot–robot, uniform-grid broad phase ---
        let max_r = discs.iter().map(|d| d.radius).fold(0.0f32, f32::max);
        let cell = (2.0 * max_r).max(map.cell_size);
        let size = map.size_m();
        let cols = ((size.x / cell).ceil() as usize).max(1) + 2;
        let rows = ((size.y / cell).ceil() as usize).max(1) + 2;
        let key = |p: Vec2| -> (usize, usize) {
            let c = ((p.x / cell).floor() + 1.0).clamp(0.0, (cols - 1) as f32) as usize;
            let r = ((p.y / cell).floor() + 1.0).clamp(0.0, (rows - 1) as f32) as usize;
            (c, r)
        };
        self.cell_buf.clear();
        for (i, d) in discs.iter().enumerate() {
            let (c, r) = key(d.center);
            self.cell_buf.push(((r * cols + c) as u32, i as u32));
        }
        self.cell_buf.sort_unstable();
        let mut now_pairs = BTreeSet::new();
        let starts = |buf: &[(u32, u32)], k: u32| buf.partition_point(|&(c, _)| c < k);
        for (i, a) in discs.iter().enumerate() {
            let (c, r) = key(a.center);
            for nr in r.saturating_sub(1)..=(r + 1).min(rows - 1) {
                for nc in c.saturating_sub(1)..=(c + 1).min(cols - 1) {
                    let k = (nr * cols + nc) as u32;
                    let mut idx = starts(&self.cell_buf, k);
                    while idx < self.cell_buf.len() && self.cell_buf[idx].0 == k {
                        let j = self.cell_buf[idx].1 as usize;
                        idx += 1;
                        if j <= i {
                            continue;
                        }
                        let b = &discs[j];
                        let dist = a.center.distance(b.center);
                        report.min_separation_m = report.min_separation_m.min(dist);
                        if discs_overlap(a, b) {
                            now_pairs.insert((a.id.min(b.id), a.id.max(b.id)));
                        }
                    }
                }
            }
        }
        report.new_pairs = now_pairs.difference(&self.pairs).copied().collect();
        self.pairs = now_pairs;

        // --- robot–map ---
        let mut now_walls = BTreeSet::new();
        for d in discs {
            let depth = obstacle_penetration(map, d.center, d.radius);
            if depth > CONTACT_EPS {
                now_walls.insert(d.id);
                report.max_obstacle_penetration_m = report.max_obstacle_penetration_m.max(depth);
            }
        }
        report.new_walls = now_walls.difference(&self.walls).copied().collect();
        self.walls = now_walls;
        report
    }

    /// Forgets every episode of robot `id` (it failed or left).
    pub fn forget(&mut self, id: u32) {
        self.pairs.retain(|&(a, b)| a != id && b != id);
        self.walls.remove(&id);
    }
}

fn pose(p: Vec2) -> Pose {
    Pose::from_translation(p)
}

/// True when two discs overlap by more than [`CONTACT_EPS`] (parry2d ball–ball contact).
pub fn discs_overlap(a: &Disc, b: &Disc) -> bool {
    match query::contact(
        &pose(a.center),
        &Ball::new(a.radius),
        &pose(b.center),
        &Ball::new(b.radius),
        0.0,
    ) {
        Ok(Some(c)) => c.dist < -CONTACT_EPS,
        // Coincident centres have no contact normal in some versions; they overlap fully.
        Ok(None) | Err(_) => a.center.distance_squared(b.center) < (a.radius + b.radius).powi(2),
    }
}

/// How deep the disc `(center, radius)` reaches into the static map (blocked cells and the
/// outside of the map); metres, 0 when it is clear.
pub fn obstacle_penetration(map: &GridMap, center: Vec2, radius: f32) -> f32 {
    if !center.is_finite() {
        return 0.0;
    }
    let s = map.cell_size;
    let c0 = ((center.x - radius) / s).floor() as isize;
    let c1 = ((center.x + radius) / s).floor() as isize;
    let r0 = ((center.y - radius) / s).floor() as isize;
    let r1 = ((center.y + radius) / s).floor() as isize;
    let ball = Ball::new(radius);
    let cuboid = Cuboid::new(Vec2::splat(0.5 * s));
    let mut deepest = 0.0f32;
    for row in r0..=r1 {
        for col in c0..=c1 {
            if !map.is_blocked(col, row) {
                continue;
            }
            let cell_center = Vec2::new((col as f32 + 0.5) * s, (row as f32 + 0.5) * s);
            if let Ok(Some(c)) =
                query::contact(&pose(center), &ball, &pose(cell_center), &cuboid, 0.0)
            {
                deepest = deepest.max(-c.dist);
            }
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(id: u32, x: f32, y: f32) -> Disc {
        Disc {
            id,
            center: Vec2::new(x, y),
            radius: 0.5,
        }
    }

    #[test]
    fn one_collision_per_contact_episode() {
        let map = GridMap::empty(10, 10, 1.0);
        let mut t = ContactTracker::default();
        let apart = [disc(0, 2.0, 2.0), disc(1, 3.5, 2.0)];
        let touching = [disc(0, 2.0, 2.0), disc(1, 2.9, 2.0)];
        assert_eq!(t.check(&apart, &map).new_agent_agent(), 0);
        let r = t.check(&touching, &map);
        assert_eq!(r.new_pairs, vec![(0, 1)]);
        assert_eq!(r.new_agent_agent(), 1);
        assert!((r.min_separation_m - 0.9).abs() < 1e-5);
        assert_eq!(
            t.check(&touching, &map).new_agent_agent(),
            0,
            "same episode"
        );
        assert_eq!(t.check(&apart, &map).new_agent_agent(), 0);
        assert_eq!(t.check(&touching, &map).new_agent_agent(), 1, "new episode");
    }

    #[test]
    fn coincident_discs_collide() {
        let map = GridMap::empty(10, 10, 1.0);
        let mut t = ContactTracker::default();
        let r = t.check(&[disc(0, 2.0, 2.0), disc(1, 2.0, 2.0)], &map);
        assert_eq!(r.new_agent_agent(), 1);
        assert_eq!(r.min_separation_m, 0.0);
    }

    #[test]
    fn grazing_is_not_a_contact() {
        let map = GridMap::empty(10, 10, 1.0);
        let mut t = ContactTracker::default();
        assert_eq!(
            t.check(&[disc(0, 2.0, 2.0), disc(1, 3.0, 2.0)], &map)
                .new_agent_agent(),
            0
        );
    }

    #[test]
    fn walls_and_map_border_are_obstacles() {
        let map = GridMap::from_rows(&["....", ".@..", "...."], 1.0).unwrap();
        // Inside the blocked cell (1,1).
        assert!(obstacle_penetration(&map, Vec2::new(1.5, 1.5), 0.25) > 0.5);
        // Clear of it.
        assert_eq!(obstacle_penetration(&map, Vec2::new(3.5, 1.5), 0.25), 0.0);
        // Overlapping the border by 0.1 m.
        let d = obstacle_penetration(&map, Vec2::new(0.15, 2.5), 0.25);
        assert!((d - 0.1).abs() < 1e-4, "{d}");
        let mut t = ContactTracker::default();
        let r = t.check(&[disc(3, 1.5, 0.6)], &map);
        assert_eq!(r.new_walls, vec![3]);
        assert_eq!(r.new_agent_obstacle(), 1);
        assert_eq!(t.check(&[disc(3, 1.5, 0.6)], &map).new_agent_obstacle(), 0);
    }

    #[test]
    fn new_pairs_are_the_new_episodes_only_ascending() {
        let map = GridMap::empty(10, 10, 1.0);
        let mut t = ContactTracker::default();
        // 5 touches 2 from the start; 7 joins them, and 0 touches 1 elsewhere.
        let first = [disc(2, 5.0, 5.0), disc(5, 5.9, 5.0)];
        assert_eq!(t.check(&first, &map).new_pairs, vec![(2, 5)]);
        let second = [
            disc(0, 2.0, 2.0),
            disc(1, 2.9, 2.0),
            disc(2, 5.0, 5.0),
            disc(5, 5.9, 5.0),
            disc(7, 5.45, 5.8),
        ];
        let r = t.check(&second, &map);
        assert_eq!(r.new_pairs, vec![(0, 1), (2, 7), (5, 7)]);
        assert_eq!(r.new_agent_agent(), 3);
        assert!(r.new_walls.is_empty());
    }

    #[test]
    fn far_apart_pairs_are_found_by_the_grid_only_when_near() {
        let map = GridMap::empty(100, 100, 1.0);
        let discs: Vec<Disc> = (0..50)
            .map(|i| disc(i, 1.0 + 2.0 * i as f32, 1.0 + (i % 7) as f32 * 10.0))
            .collect();
        let mut t = ContactTracker::default();
        let r = t.check(&discs, &map);
        assert_eq!(r.new_agent_agent(), 0);
        assert!(r.min_separation_m >= 2.0 - 1e-4);
    }
}
