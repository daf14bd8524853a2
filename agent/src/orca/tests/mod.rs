//! Tests of [`Orca::compute_velocity`]: degenerate input, reciprocity in small simulations,
//! obstacles from grid maps, and a seeded randomized invariant test.

use super::lp::linear_program_2;
use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenario::map::GridMap;

mod lp_invariants;
mod walls;

fn params() -> OrcaParams {
    OrcaParams {
        neighbor_dist: 5.0,
        max_neighbors: 10,
        time_horizon: 2.0,
        time_horizon_obst: 1.0,
        radius: 0.25,
        max_speed: 1.0,
    }
}

/// Towards `goal` at `max_speed`, never overshooting within `dt`.
fn toward(pos: Vec2, goal: Vec2, max_speed: f32, dt: f32) -> Vec2 {
    let d = goal - pos;
    let len = d.length();
    if len < 1e-6 {
        Vec2::ZERO
    } else {
        d * (max_speed.min(len / dt) / len)
    }
}

/// Runs every agent through ORCA from the same snapshot, then moves them all (two phases).
/// Preferred velocities head for the goals at `pref_speed` (m/s), turned by `yield_angle`
/// (radians, counter-clockwise in the (x, y) plane; 0 for none). Returns the final positions
/// and the smallest centre distance seen after any step.
#[allow(clippy::too_many_arguments)]
fn simulate(
    starts: &[Vec2],
    goals: &[Vec2],
    obstacles: &ObstacleSet,
    p: &OrcaParams,
    dt: f32,
    steps: usize,
    pref_speed: f32,
    yield_angle: f32,
) -> (Vec<Vec2>, f32) {
    let n = starts.len();
    let turn = Vec2::from_angle(yield_angle);
    let mut pos = starts.to_vec();
    let mut vel = vec![Vec2::ZERO; n];
    let mut solvers = vec![Orca::new(); n];
    let mut min_dist = f32::INFINITY;
    let mut neighbors = Vec::with_capacity(n);
    for _ in 0..steps {
        let mut new_vel = vel.clone();
        for i in 0..n {
            neighbors.clear();
            neighbors.extend((0..n).filter(|&j| j != i).map(|j| Neighbor {
                id: j as u32,
                position: pos[j],
                velocity: vel[j],
                radius: p.radius,
            }));
            let pref = turn.rotate(toward(pos[i], goals[i], pref_speed, dt));
            new_vel[i] =
                solvers[i].compute_velocity(pos[i], vel[i], pref, &neighbors, obstacles, p, dt);
        }
        vel = new_vel;
        for i in 0..n {
            pos[i] += vel[i] * dt;
        }
        for i in 0..n {
            for j in i + 1..n {
                min_dist = min_dist.min(pos[i].distance(pos[j]));
            }
        }
    }
    (pos, min_dist)
}

#[test]
fn no_neighbours_gives_the_preferred_velocity_clamped() {
    let mut orca = Orca::new();
    let none = ObstacleSet::empty();
    let p = params();
    let v = orca.compute_velocity(
        Vec2::ZERO,
        Vec2::ZERO,
        Vec2::new(0.3, 0.4),
        &[],
        &none,
        &p,
        0.1,
    );
    assert_eq!(v, Vec2::new(0.3, 0.4));
    let v = orca.compute_velocity(
        Vec2::ZERO,
        Vec2::ZERO,
        Vec2::new(3.0, 4.0),
        &[],
        &none,
        &p,
        0.1,
    );
    assert!((v - Vec2::new(0.6, 0.8)).length() < 1e-6, "{v}");
    assert!(!orca.used_lp3() && orca.lines().is_empty());
    // A zero-speed robot stands still.
    let still = OrcaParams {
        max_speed: 0.0,
        ..p
    };
    let v = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &[], &none, &still, 0.1);
    assert_eq!(v, Vec2::ZERO);
}

#[test]
fn non_finite_input_gives_zero_and_non_finite_neighbours_are_ignored() {
    let mut orca = Orca::new();
    let none = ObstacleSet::empty();
    let p = params();
    let call = |orca: &mut Orca, pos: Vec2, vel: Vec2, pref: Vec2, dt: f32| {
        orca.compute_velocity(pos, vel, pref, &[], &none, &p, dt)
    };
    assert_eq!(
        call(&mut orca, Vec2::ZERO, Vec2::ZERO, Vec2::NAN, 0.1),
        Vec2::ZERO
    );
    assert_eq!(
        call(&mut orca, Vec2::NAN, Vec2::ZERO, Vec2::X, 0.1),
        Vec2::ZERO
    );
    assert_eq!(
        call(&mut orca, Vec2::ZERO, Vec2::INFINITY, Vec2::X, 0.1),
        Vec2::ZERO
    );
    assert_eq!(
        call(&mut orca, Vec2::ZERO, Vec2::ZERO, Vec2::X, 0.0),
        Vec2::ZERO
    );
    assert_eq!(
        call(&mut orca, Vec2::ZERO, Vec2::ZERO, Vec2::X, f32::NAN),
        Vec2::ZERO
    );
    let bad = OrcaParams {
        time_horizon: 0.0,
        ..p
    };
    let v = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &[], &none, &bad, 0.1);
    assert_eq!(v, Vec2::ZERO);
    let ghost = Neighbor {
        id: 1,
        position: Vec2::new(0.3, f32::NAN),
        velocity: Vec2::ZERO,
        radius: 0.25,
    };
    let v = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &[ghost], &none, &p, 0.1);
    assert_eq!(v, Vec2::X);
}

#[test]
fn coincident_agents_give_a_finite_velocity() {
    let mut orca = Orca::new();
    let none = ObstacleSet::empty();
    let p = params();
    for (vel, pref) in [
        (Vec2::ZERO, Vec2::ZERO),
        (Vec2::ZERO, Vec2::X),
        (Vec2::new(0.5, 0.0), Vec2::Y),
    ] {
        let other = Neighbor {
            id: 2,
            position: Vec2::new(1.0, 1.0),
            velocity: vel,
            radius: 0.25,
        };
        let v = orca.compute_velocity(Vec2::new(1.0, 1.0), vel, pref, &[other], &none, &p, 0.25);
        assert!(v.is_finite() && v.length() <= p.max_speed + 1e-6, "{v}");
    }
}

#[test]
fn head_on_pair_deflects_and_never_gets_closer_than_two_radii() {
    let p = params();
    let starts = [Vec2::new(-5.0, 0.0), Vec2::new(5.0, 0.0)];
    let goals = [starts[1], starts[0]];
    let none = ObstacleSet::empty();
    let mut pos = starts.to_vec();
    let mut vel = [Vec2::ZERO; 2];
    let mut solvers = [Orca::new(), Orca::new()];
    let (dt, mut min_dist, mut max_deflection) = (0.25, f32::INFINITY, 0.0f32);
    for _ in 0..200 {
        let mut new_vel = vel;
        for i in 0..2 {
            let j = 1 - i;
            let other = Neighbor {
                id: j as u32,
                position: pos[j],
                velocity: vel[j],
                radius: p.radius,
            };
            let pref = toward(pos[i], goals[i], p.max_speed, dt);
            new_vel[i] = solvers[i].compute_velocity(pos[i], vel[i], pref, &[other], &none, &p, dt);
        }
        vel = new_vel;
        for i in 0..2 {
            pos[i] += vel[i] * dt;
            max_deflection = max_deflection.max(pos[i].y.abs());
        }
        min_dist = min_dist.min(pos[0].distance(pos[1]));
    }
    assert!(
        min_dist >= 2.0 * p.radius * (1.0 - 1e-4),
        "min distance {min_dist}"
    );
    assert!(max_deflection > 0.1, "no deflection: {max_deflection}");
    assert!(
        pos[0].distance(goals[0]) < 1e-2 && pos[1].distance(goals[1]) < 1e-2,
        "{pos:?}"
    );
}

/// Exactly symmetric, pure ORCA jams here: the eight agents close in on the centre at the same
/// rate, touch as a ring of radius ~0.65 m, and each one's preferred velocity (inwards) then lies
/// in the cone of its two touching neighbours' half-planes, so zero is its optimum — a true
/// equilibrium that rounding noise or a small random nudge of the preferred velocity does not
/// leave. Turning every preferred velocity by the same small angle (a yield rule, as DESIGN's
/// deadlock section asks of the brain) breaks the mirror symmetry, and the agents pass in a vortex.
#[test]
fn circle_of_eight_swaps_antipodes_with_separation() {
    let p = params();
    let n = 8;
    let starts: Vec<Vec2> = (0..n)
        .map(|i| Vec2::from_angle(i as f32 * std::f32::consts::TAU / n as f32) * 4.0)
        .collect();
    let goals: Vec<Vec2> = starts.iter().map(|&s| -s).collect();
    let none = ObstacleSet::empty();
    for yield_angle in [0.05, 0.2] {
        let (pos, min_dist) = simulate(&starts, &goals, &none, &p, 0.25, 400, 1.0, yield_angle);
        assert!(
            min_dist >= 0.99 * 2.0 * p.radius,
            "yield {yield_angle}: min separation {min_dist}"
        );
        for (i, (q, g)) in pos.iter().zip(&goals).enumerate() {
            assert!(
                q.distance(*g) < 0.05,
                "yield {yield_angle}: agent {i} at {q}, goal {g}"
            );
        }
    }
    // Without the yield rule: stuck, but never closer than two radii.
    let (pos, min_dist) = simulate(&starts, &goals, &none, &p, 0.25, 400, 1.0, 0.0);
    assert!(
        min_dist >= 0.99 * 2.0 * p.radius,
        "min separation {min_dist}"
    );
    assert!(pos.iter().all(|q| q.length() < 1.0), "{pos:?}");
}

#[test]
fn result_does_not_depend_on_candidate_order() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let p = params();
    let none = ObstacleSet::empty();
    let mut cands: Vec<Neighbor> = (0..12)
        .map(|id| Neighbor {
            id,
            position: Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)),
            velocity: Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)),
            radius: 0.25,
        })
        .collect();
    // Two at exactly the same distance, to exercise the id tie-break.
    cands[3].position = Vec2::new(1.0, 0.0);
    cands[7].position = Vec2::new(0.0, 1.0);
    let mut orca = Orca::new();
    let a = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &cands, &none, &p, 0.1);
    cands.reverse();
    cands.swap(2, 9);
    let b = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &cands, &none, &p, 0.1);
    assert_eq!(
        a.to_array().map(f32::to_bits),
        b.to_array().map(f32::to_bits)
    );
}

#[test]
fn only_the_nearest_max_neighbors_count_ties_by_id() {
    let p = OrcaParams {
        max_neighbors: 2,
        ..params()
    };
    let none = ObstacleSet::empty();
    let at = |id: u32, pos: Vec2| Neighbor {
        id,
        position: pos,
        velocity: Vec2::ZERO,
        radius: 0.25,
    };
    let all = [
        at(9, Vec2::new(0.0, 0.8)),
        at(4, Vec2::new(0.8, 0.0)),
        at(5, Vec2::new(0.0, -0.8)),
        at(1, Vec2::new(4.9, 0.0)),
        at(0, Vec2::new(5.0, 0.0)), // not closer than neighbor_dist
    ];
    let mut orca = Orca::new();
    let v_all = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &all, &none, &p, 0.1);
    assert_eq!(orca.lines().len(), 2);
    let v_two = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &all[1..3], &none, &p, 0.1);
    assert_eq!(v_all, v_two);
    let p0 = OrcaParams {
        max_neighbors: 0,
        ..p
    };
    let v = orca.compute_velocity(Vec2::ZERO, Vec2::ZERO, Vec2::X, &all, &none, &p0, 0.1);
    assert_eq!(v, Vec2::X);
}

#[test]
fn buffers_do_not_grow_after_warm_up() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let p = params();
    let map = GridMap::from_rows(&["........", "..@@....", "........", "....@..."], 1.0).unwrap();
    let obstacles = ObstacleSet::from_grid_map(&map);
    let cands: Vec<Neighbor> = (0..30)
        .map(|id| Neighbor {
            id,
            position: Vec2::new(rng.random_range(0.0..8.0), rng.random_range(0.0..4.0)),
            velocity: Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)),
            radius: 0.25,
        })
        .collect();
    let mut orca = Orca::new();
    let pos = Vec2::new(4.0, 2.0);
    orca.compute_velocity(pos, Vec2::X, Vec2::X, &cands, &obstacles, &p, 0.1);
    let caps = |o: &Orca| {
        (
            o.agent_neighbors.capacity(),
            o.obstacle_neighbors.capacity(),
            o.lines.capacity(),
            o.proj_lines.capacity(),
        )
    };
    let before = caps(&orca);
    for _ in 0..10 {
        orca.compute_velocity(pos, Vec2::X, Vec2::X, &cands, &obstacles, &p, 0.1);
    }
    assert_eq!(caps(&orca), before);
}

#[test]
fn separation_guard_never_closes_more_than_half_a_gap() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x6A2D);
    let mut orca = Orca::new();
    let mut bound = 0;
    for case in 0..2000 {
        let p = params();
        let dt = rng.random_range(0.05..0.3);
        let shrink = rng.random_range(0.0..0.05);
        orca.separation_guard = Some(SeparationGuard {
            radius: p.radius - shrink,
            neighbor_shrink: shrink,
        });
        let position = Vec2::ZERO;
        let velocity = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let pref = Vec2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
        // Neighbours at gaps between 0 and 0.6 m (never overlapping), random velocities.
        let cands: Vec<Neighbor> = (0..rng.random_range(1..8))
            .map(|id| {
                let dir = Vec2::from_angle(rng.random_range(0.0..std::f32::consts::TAU));
                let gap = rng.random_range(0.0..0.6);
                Neighbor {
                    id,
                    position: dir * (2.0 * (p.radius - shrink) + gap),
                    velocity: Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)),
                    radius: p.radius,
                }
            })
            .collect();
        let v = orca.compute_velocity(
            position,
            velocity,
            pref,
            &cands,
            &ObstacleSet::empty(),
            &p,
            dt,
        );
        assert!(v.is_finite() && v.length() <= p.max_speed * (1.0 + 1e-5));
        for c in &cands {
            let d = c.position.length();
            let gap = d - 2.0 * (p.radius - shrink);
            let closing = v.dot(c.position / d) * dt;
            assert!(
                closing <= 0.5 * gap + 1e-4,
                "case {case}: closes {closing} of a {gap} gap"
            );
            if closing > 0.5 * gap - 1e-3 {
                bound += 1;
            }
        }
    }
    assert!(bound > 100, "the guard bound only {bound} times");
}
