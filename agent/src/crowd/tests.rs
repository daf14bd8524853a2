use super::*;

fn config(radius: f32, margin: f32) -> CrowdConfig {
    CrowdConfig {
        orca: OrcaParams {
            neighbor_dist: 15.0,
            max_neighbors: 10,
            time_horizon: 10.0,
            time_horizon_obst: 10.0,
            radius,
            max_speed: 2.0,
        },
        safety_margin_m: margin,
        preferred_speed: 1.0,
        dt: 0.25,
        goal_tolerance: radius,
        perturbation: 0.0,
        seed: 1,
        stuck_window: 40,
        stuck_fraction: 0.05,
        stuck_recovery: true,
        separation_guard: true,
    }
}

fn circle(n: usize) -> (Vec<Vec2>, Vec<Vec2>) {
    let r = 200.0 * n as f32 / 250.0;
    let starts: Vec<Vec2> = (0..n)
        .map(|i| r * Vec2::from_angle(i as f32 * std::f32::consts::TAU / n as f32))
        .collect();
    let goals = starts.iter().map(|p| -*p).collect();
    (starts, goals)
}

#[test]
fn head_on_pair_swaps_without_touching() {
    let starts = [Vec2::new(-10.0, 0.0), Vec2::new(10.0, 0.0)];
    let goals = [starts[1], starts[0]];
    let mut crowd = Crowd::new(config(1.0, 0.05), &starts, &goals, &[]);
    assert!(crowd.run(1, 2_000, |_, _| true));
    assert!(crowd.done());
    let s = crowd.stats();
    assert!(
        s.min_separation >= 2.0,
        "min separation {}",
        s.min_separation
    );
    assert!(
        s.steps > 40,
        "20 m at 1 m/s needs > 40 steps, took {}",
        s.steps
    );
}

#[test]
fn circle_keeps_bodies_apart_with_the_margin() {
    let (starts, goals) = circle(40);
    let mut crowd = Crowd::new(config(1.5, 0.1), &starts, &goals, &[]);
    assert!(crowd.run(2, 60_000, |_, _| true), "not all at goal");
    let s = crowd.stats();
    assert!(
        s.min_separation >= 0.99 * 3.0,
        "min separation {} < 0.99 · 2r",
        s.min_separation
    );
}

#[test]
fn one_and_two_threads_give_identical_trajectories() {
    let (starts, goals) = circle(60);
    let mut cfg = config(1.5, 0.1);
    cfg.perturbation = 0.01;
    let mut a = Crowd::new(cfg.clone(), &starts, &goals, &[]);
    let mut b = Crowd::new(cfg, &starts, &goals, &[]);
    a.run(1, 300, |_, _| true);
    b.run(2, 300, |_, _| true);
    assert_eq!(a.stats().steps, 300);
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.velocities(), b.velocities());
    assert_eq!(a.stats(), b.stats());
    // The same also when the run is split into single steps.
    let mut c = Crowd::new(a.cfg.clone(), &starts, &goals, &[]);
    for _ in 0..300 {
        c.step();
    }
    assert_eq!(a.positions(), c.positions());
}

#[test]
fn a_wall_is_never_entered_and_the_stuck_agent_gets_around_it() {
    // An agent aimed straight at the middle of a wide wall, its goal right behind it: the
    // preferred velocity is exactly normal to the wall, so plain ORCA stops dead against it.
    let wall = wall_of();
    let starts = [Vec2::new(0.0, -10.0)];
    let goals = [Vec2::new(0.0, 10.0)];
    let mut cfg = config(1.0, 0.0);
    cfg.goal_tolerance = 1.0;
    let mut crowd = Crowd::new(cfg, &starts, &goals, &[wall]);
    let reached = crowd.run(2, 60_000, |_, _| true);
    let s = crowd.stats();
    assert!(
        s.max_penetration <= 1e-3,
        "penetration {}",
        s.max_penetration
    );
    assert!(s.stuck_recoveries > 0, "the stuck detector never fired");
    assert!(reached, "still stuck at {:?}", crowd.positions()[0]);
    // With the recovery switched off it is plain ORCA: stopped dead against the wall.
    let mut cfg = config(1.0, 0.0);
    cfg.goal_tolerance = 1.0;
    cfg.stuck_recovery = false;
    let mut plain = Crowd::new(cfg, &starts, &goals, &[wall_of()]);
    assert!(
        !plain.run(2, 2_000, |_, _| true),
        "plain ORCA passed the wall"
    );
    assert_eq!(plain.stats().stuck_recoveries, 0);
    assert!(plain.positions()[0].y < -1.0, "{:?}", plain.positions()[0]);
}

fn wall_of() -> Vec<Vec2> {
    vec![
        Vec2::new(-20.0, -1.0),
        Vec2::new(20.0, -1.0),
        Vec2::new(20.0, 1.0),
        Vec2::new(-20.0, 1.0),
    ]
}

#[test]
fn penetration_is_measured() {
    let square = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(4.0, 0.0),
        Vec2::new(4.0, 4.0),
        Vec2::new(0.0, 4.0),
    ];
    let crowd = Crowd::new(config(1.0, 0.0), &[Vec2::ZERO], &[Vec2::ZERO], &[square]);
    let ctx = Ctx {
        cfg: &crowd.cfg,
        inflated: &crowd.inflated,
        obstacles: &crowd.obstacles,
        solids: &crowd.solids,
    };
    assert!((ctx.penetration(Vec2::new(-0.5, 2.0)) - 0.5).abs() < 1e-5);
    assert!((ctx.penetration(Vec2::new(1.0, 2.0)) - 2.0).abs() < 1e-5);
    assert_eq!(ctx.penetration(Vec2::new(-2.0, 2.0)), 0.0);
}

/// One step of the crowd against ORCA handed every other agent (its own neighbour selection),
/// on crowds from sparse to dense so that both grid scans run (the whole range square where
/// an agent's cell holds few agents, rings of cells where it holds many).
#[test]
fn the_grid_scan_picks_the_neighbours_orca_picks_from_everyone() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut sparse_and_dense = [0usize; 2];
    for (n, side) in [(40usize, 200.0f32), (200, 100.0), (400, 60.0)] {
        let starts: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.random::<f32>() * side, rng.random::<f32>() * side))
            .collect();
        let goals: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.random::<f32>() * side, rng.random::<f32>() * side))
            .collect();
        for guard in [false, true] {
            let mut cfg = config(1.0, 0.1);
            cfg.separation_guard = guard;
            cfg.stuck_window = u32::MAX;
            let mut crowd = Crowd::new(cfg.clone(), &starts, &goals, &[]);
            for _ in 0..3 {
                crowd.step();
            }
            let (pos, vel) = (crowd.positions().to_vec(), crowd.velocities().to_vec());
            let dense: Vec<bool> = pos
                .iter()
                .map(|p| crowd.snap.grid.count_in_cell(*p) * 2 >= cfg.orca.max_neighbors)
                .collect();
            crowd.step();
            let inflated = crowd.inflated;
            let none = ObstacleSet::from_polygons(&[], None);
            let mut orca = Orca::default();
            orca.separation_guard = guard.then_some(SeparationGuard {
                radius: cfg.orca.radius,
                neighbor_shrink: cfg.safety_margin_m,
            });
            for i in 0..n {
                // Everyone else, nearest first (the order the crowd hands the guard its
                // close agents in).
                let mut others: Vec<Neighbor> = (0..n)
                    .filter(|&j| j != i)
                    .map(|j| Neighbor {
                        id: j as u32,
                        position: pos[j],
                        velocity: vel[j],
                        radius: inflated.radius,
                    })
                    .collect();
                others.sort_by(|a, b| {
                    let (da, db) = (
                        pos[i].distance_squared(a.position),
                        pos[i].distance_squared(b.position),
                    );
                    da.total_cmp(&db).then(a.id.cmp(&b.id))
                });
                let to_goal = goals[i] - pos[i];
                let pref = if to_goal.length_squared() > cfg.preferred_speed * cfg.preferred_speed {
                    to_goal.normalize() * cfg.preferred_speed
                } else {
                    to_goal
                };
                let want =
                    orca.compute_velocity(pos[i], vel[i], pref, &others, &none, &inflated, cfg.dt);
                let got = crowd.velocities()[i];
                sparse_and_dense[dense[i] as usize] += 1;
                assert_eq!(got, want, "{n} agents, guard {guard}, agent {i}");
            }
        }
    }
    assert!(
        sparse_and_dense.iter().all(|&c| c > 50),
        "both scans ran: {sparse_and_dense:?}"
    );
}
