//! ORCA against obstacles traced from grid maps: walls, corners, corridors.

use super::*;

/// Distance from `p` to the nearest blocked cell of `map` (the outside counts as blocked).
fn wall_distance(map: &GridMap, p: Vec2) -> f32 {
    let s = map.cell_size;
    let mut best = f32::INFINITY;
    for row in -1..=map.height as isize {
        for col in -1..=map.width as isize {
            if map.is_blocked(col, row) {
                let lo = Vec2::new(col as f32 * s, row as f32 * s);
                let d = (lo - p).max(p - lo - Vec2::splat(s)).max(Vec2::ZERO);
                best = best.min(d.length());
            }
        }
    }
    best
}

#[test]
fn agent_driving_at_a_grid_wall_stops_before_it() {
    let rows = [
        "..........",
        "..........",
        "..........",
        "@@@@@@@@@@",
        "..........",
    ];
    let map = GridMap::from_rows(&rows, 0.5).unwrap();
    let obstacles = ObstacleSet::from_grid_map(&map);
    let p = params();
    // Straight at the wall (y = 1.5) from y = 0.5, and obliquely.
    for pref in [
        Vec2::new(0.0, 1.0),
        Vec2::new(0.6, 0.8),
        Vec2::new(-0.8, 0.6),
    ] {
        let (mut pos, mut vel, dt) = (Vec2::new(2.5, 0.5), Vec2::ZERO, 0.1);
        let mut orca = Orca::new();
        let mut closest = f32::INFINITY;
        for _ in 0..200 {
            vel = orca.compute_velocity(pos, vel, pref, &[], &obstacles, &p, dt);
            pos += vel * dt;
            closest = closest.min(wall_distance(&map, pos));
        }
        assert!(
            closest >= p.radius - 1e-3,
            "pref {pref}: {closest} m from the wall at {pos}"
        );
        // It did drive up to the wall (or into a corner), not stop short.
        assert!(
            wall_distance(&map, pos) < p.radius + 0.05,
            "pref {pref}: stopped at {pos}"
        );
    }
}

#[test]
fn agent_near_wall_corners_keeps_clearance_and_slides_past() {
    // A block in the middle of a room: convex corners, and the room's concave corners.
    let rows = [
        "............",
        "............",
        "....@@@@....",
        "....@@@@....",
        "............",
        "............",
    ];
    let map = GridMap::from_rows(&rows, 0.5).unwrap();
    let obstacles = ObstacleSet::from_grid_map(&map);
    let p = params();
    let dt = 0.1;
    let cases = [
        // Past the block's convex corner (2, 1) towards the far side: slides around it.
        (Vec2::new(1.0, 0.6), Vec2::new(3.2, 2.4), true),
        // Into the room's concave corner at (6, 3): stops with clearance from both walls.
        (Vec2::new(5.0, 2.5), Vec2::new(6.0, 3.0), false),
        // Into the concave corner at the origin.
        (Vec2::new(1.5, 1.5), Vec2::new(0.0, 0.0), false),
    ];
    for (start, goal, reachable) in cases {
        let (mut pos, mut vel) = (start, Vec2::ZERO);
        let mut orca = Orca::new();
        let mut closest = f32::INFINITY;
        for _ in 0..300 {
            let pref = toward(pos, goal, p.max_speed, dt);
            vel = orca.compute_velocity(pos, vel, pref, &[], &obstacles, &p, dt);
            pos += vel * dt;
            closest = closest.min(wall_distance(&map, pos));
        }
        assert!(
            closest >= p.radius - 1e-3,
            "{start}->{goal}: {closest} m at {pos}"
        );
        if reachable {
            assert!(pos.distance(goal) < 1e-2, "{start}->{goal}: stuck at {pos}");
        } else {
            assert!(
                wall_distance(&map, pos) < p.radius + 0.05,
                "{start}->{goal}: at {pos}"
            );
        }
    }
}

#[test]
fn agents_in_a_grid_corridor_pass_without_touching_walls_or_each_other() {
    let rows = [
        "@@@@@@@@@@@@@@@@",
        "................",
        "................",
        "................",
        "@@@@@@@@@@@@@@@@",
    ];
    let map = GridMap::from_rows(&rows, 0.5).unwrap();
    let obstacles = ObstacleSet::from_grid_map(&map);
    let p = params();
    let starts = [
        Vec2::new(1.0, 1.1),
        Vec2::new(7.0, 1.3),
        Vec2::new(1.0, 1.6),
    ];
    let goals = [
        Vec2::new(7.0, 1.2),
        Vec2::new(1.0, 1.2),
        Vec2::new(7.0, 1.4),
    ];
    let (pos, min_dist) = simulate(&starts, &goals, &obstacles, &p, 0.1, 400, p.max_speed, 0.0);
    assert!(min_dist >= 0.99 * 2.0 * p.radius, "{min_dist}");
    for q in &pos {
        assert!(wall_distance(&map, *q) >= p.radius - 1e-3, "{q}");
    }
}

#[test]
fn agent_touching_a_wall_line_just_past_a_corner_cannot_step_into_the_block() {
    // RVO2's Blocks geometry: a 30 m square, radius 2 m, obstacle horizon 5 s, dt 0.25 s. An
    // agent sliding along a wall settles at exactly its radius from the wall's line; just past
    // a corner it then sees both edges of the corner obliquely, and RVO2's test that a leg is
    // "foreign" (left to the neighbouring edge) made each edge leave it to the other, so no
    // obstacle line was added and the agent walked 0.18 m into the block (Blocks seed 8).
    let (lo, hi) = (Vec2::splat(10.0), Vec2::splat(40.0));
    let square = vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
    let obstacles = ObstacleSet::from_polygons(&[square], None);
    let p = OrcaParams {
        neighbor_dist: 15.0,
        max_neighbors: 10,
        time_horizon: 5.0,
        time_horizon_obst: 5.0,
        radius: 2.0,
        max_speed: 2.0,
    };
    let dt = 0.25;
    let depth = |q: Vec2| p.radius - (q.clamp(lo, hi) - q).length();
    let mut orca = Orca::new();
    let mut checked = 0;
    for corner in [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)] {
        let out = (corner - (lo + hi) * 0.5).signum();
        // The two edges at the corner: `normal` off the edge, `along` its extension past it.
        for (normal, along) in [
            (Vec2::new(out.x, 0.0), Vec2::new(0.0, out.y)),
            (Vec2::new(0.0, out.y), Vec2::new(out.x, 0.0)),
        ] {
            for k in 0..=60 {
                let h = k as f32 * 2.5e-5;
                let pos = corner + p.radius * normal + h * along;
                for speed in [0.0, 0.01, 0.066, 0.3] {
                    // Sliding back along the wall, wanting to go straight into the block.
                    let vel = -speed * along;
                    let v = orca.compute_velocity(pos, vel, -normal, &[], &obstacles, &p, dt);
                    let d = depth(pos + v * dt);
                    assert!(
                        d <= 1e-4,
                        "at {pos} moving {vel}: v {v} steps {d} m into the block"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 4 * 2 * 61 * 4);
}
