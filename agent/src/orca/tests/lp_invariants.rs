//! A seeded randomized invariant test of the linear programs: every line is satisfied, or the
//! fallback (LP3) was taken.

use super::*;

#[test]
fn randomized_lines_are_satisfied_or_lp3_was_taken() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x0DCA_2011);
    let mut orca = Orca::new();
    let (mut lp3_taken, mut with_obstacle_lines) = (0, 0);
    let mut scratch = Vec2::ZERO;
    for case in 0..1000 {
        let p = OrcaParams {
            neighbor_dist: rng.random_range(1.0..8.0),
            max_neighbors: rng.random_range(0..12),
            time_horizon: rng.random_range(0.5..5.0),
            time_horizon_obst: rng.random_range(0.3..3.0),
            radius: rng.random_range(0.1..0.6),
            max_speed: rng.random_range(0.2..2.0),
        };
        let dt = rng.random_range(0.05..0.3);
        let square = |rng: &mut ChaCha8Rng| {
            let c = Vec2::new(rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0));
            let h = rng.random_range(0.1..1.0);
            vec![
                c + Vec2::new(-h, -h),
                c + Vec2::new(h, -h),
                c + Vec2::new(h, h),
                c + Vec2::new(-h, h),
            ]
        };
        let squares: Vec<Vec<Vec2>> = (0..rng.random_range(0..4))
            .map(|_| square(&mut rng))
            .collect();
        let obstacles = ObstacleSet::from_polygons(&squares, None);
        let random_vec = |rng: &mut ChaCha8Rng, r: f32| {
            Vec2::new(rng.random_range(-r..r), rng.random_range(-r..r))
        };
        let position = random_vec(&mut rng, 3.0);
        let velocity = random_vec(&mut rng, p.max_speed);
        let pref = random_vec(&mut rng, 2.0 * p.max_speed);
        let cands: Vec<Neighbor> = (0..rng.random_range(0..16))
            .map(|id| Neighbor {
                id,
                position: position + random_vec(&mut rng, 5.0),
                velocity: random_vec(&mut rng, 1.5),
                radius: rng.random_range(0.1..0.6),
            })
            .collect();
        let v = orca.compute_velocity(position, velocity, pref, &cands, &obstacles, &p, dt);
        assert!(
            v.is_finite() && v.length() <= p.max_speed * (1.0 + 1e-5),
            "case {case}: {v}"
        );
        let lines = orca.lines();
        let num_obst = orca.num_obstacle_lines();
        if orca.used_lp3() {
            lp3_taken += 1;
            // LP3 minimises the largest violation of the agent lines, keeping the obstacle
            // lines: no sampled velocity that keeps them does better.
            let worst = |u: Vec2| {
                orca.lines()[orca.num_obstacle_lines()..]
                    .iter()
                    .map(|l| l.violation(u))
                    .fold(0.0f32, f32::max)
            };
            let keeps_obstacles = |u: Vec2| {
                orca.lines()[..orca.num_obstacle_lines()]
                    .iter()
                    .all(|l| l.violation(u) <= 0.0)
            };
            if keeps_obstacles(v) {
                let mine = worst(v);
                for _ in 0..400 {
                    let u = random_vec(&mut rng, p.max_speed);
                    if u.length() <= p.max_speed && keeps_obstacles(u) {
                        assert!(
                            mine <= worst(u) + 1e-3,
                            "case {case}: LP3 result worst violation {mine} > {} at {u}",
                            worst(u)
                        );
                    }
                }
            }
        } else {
            for (i, line) in lines.iter().enumerate() {
                assert!(
                    line.violation(v) <= 1e-3,
                    "case {case}: line {i} violated by {v}"
                );
            }
        }
        if num_obst > 0 {
            with_obstacle_lines += 1;
        }
        let obstacle_only = &lines[..num_obst];
        let feasible =
            linear_program_2(obstacle_only, p.max_speed, pref, false, &mut scratch) == num_obst;
        if feasible {
            for (i, line) in obstacle_only.iter().enumerate() {
                assert!(
                    line.violation(v) <= 1e-3,
                    "case {case}: obstacle line {i} violated"
                );
            }
        }
    }
    assert!(
        lp3_taken > 10 && lp3_taken < 900,
        "LP3 taken {lp3_taken} times"
    );
    assert!(
        with_obstacle_lines > 50,
        "only {with_obstacle_lines} cases with obstacles"
    );
}
