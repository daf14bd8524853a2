//! Obstacle sets: grid tracing (orientation, merging, corners, the shared maps), explicit
//! polygons, and the bucket query against brute force.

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
