//! Navigation kernels: one step of `agent::crowd::Crowd` over all agents (uniform-grid
//! neighbour search rebuilt per step + `Orca::compute_velocity` with the separation guard for
//! every agent, computed from a snapshot and then committed) on the shipped goal scenarios
//! (RVO2's Circle 250/1000/5000 and Blocks), and A* path queries on the shipped warehouse maps.
//!
//! `cargo bench --bench navigation`; divan's `items/s` is agent-steps (or path queries) per
//! second, single-threaded.

use std::path::Path;

use agent::crowd::Crowd;
use agent::nav::astar::AStar;
use agent::nav::grid::PlanningGrid;
use dcmrta::goal_sim::crowd_config;
use divan::Bencher;
use divan::counter::ItemsCount;
use scenario::goals::GoalScenario;
use scenario::map::GridMap;

fn main() {
    divan::main();
}

/// The crowd of a shipped goal scenario, advanced `warm` steps so the measured steps see the
/// dense middle of the run.
fn crowd(scenario: &str, warm: usize) -> Crowd {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(scenario);
    let s = GoalScenario::load(&path, None, None).unwrap();
    let mut c = Crowd::new(crowd_config(&s), &s.starts, &s.goals, &s.obstacles);
    for _ in 0..warm {
        c.step();
    }
    c
}

/// One step of every agent of Circle N (grid rebuild + neighbour search + ORCA + separation
/// guard + commit), single-threaded, taken when the agents crowd the centre (the warm-up is the
/// time to cover the circle's radius at 1 m/s): the densest, slowest moment of the run.
#[divan::bench(args = [250, 1000, 5000], sample_count = 20)]
fn orca_step_circle(bencher: Bencher, n: usize) {
    let warm = (200.0 * n as f32 / 250.0 / 0.25) as usize;
    let mut c = crowd(&format!("circle-{n}.toml"), warm);
    bencher.counter(ItemsCount::new(n)).bench_local(|| c.step());
}

/// One step of all 100 agents of Blocks, after 1000 steps (the groups meet between the blocks).
#[divan::bench(sample_count = 20)]
fn orca_step_blocks(bencher: Bencher) {
    let mut c = crowd("blocks.toml", 1000);
    bencher
        .counter(ItemsCount::new(c.len()))
        .bench_local(|| c.step());
}

/// A whole episode of a shipped goal scenario, start to all-at-goal, single-threaded: the
/// throughput figure comparable with a whole RVO2 run (the per-step benches above pick the
/// densest moment). `items` = agent-steps of the episode.
#[divan::bench(args = ["circle-250.toml", "circle-1000.toml", "blocks.toml"], sample_count = 3)]
fn orca_episode(bencher: Bencher, scenario: &str) {
    let agent_steps = {
        let mut c = crowd(scenario, 0);
        assert!(
            c.run(1, 200_000, |_, _| true),
            "{scenario} did not complete"
        );
        c.stats().steps as usize * c.len()
    };
    bencher
        .counter(ItemsCount::new(agent_steps))
        .with_inputs(|| crowd(scenario, 0))
        .bench_local_values(|mut c| c.run(1, 200_000, |_, _| true));
}

fn map(name: &str) -> GridMap {
    GridMap::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("maps")
            .join(name),
        0.5,
    )
    .unwrap()
}

/// A* queries between seeded pseudo-random reachable cells.
#[divan::bench(args = ["warehouse-10-20-10-2-1.map", "lorr2024-warehouse_large.map"], sample_count = 10)]
fn astar_query(bencher: Bencher, name: &str) {
    let m = map(name);
    let grid = PlanningGrid::new(&m, 0.225);
    let cells: Vec<_> = m
        .largest_component()
        .into_iter()
        .filter(|c| grid.is_free(*c))
        .collect();
    let mut planner = AStar::new();
    let mut s = 0x9e37_79b9_u64;
    let pairs: Vec<_> = (0..64)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let a = cells[(s >> 33) as usize % cells.len()];
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (a, cells[(s >> 33) as usize % cells.len()])
        })
        .collect();
    bencher
        .counter(ItemsCount::new(pairs.len()))
        .bench_local(|| {
            for &(a, b) in &pairs {
                divan::black_box(planner.plan(&grid, a, b));
            }
        });
}
