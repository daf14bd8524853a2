//! Navigation kernels: one ORCA step over all agents (uniform-grid neighbour search rebuilt per
//! step + `Orca::compute_velocity` for every agent, computed from a snapshot and then committed)
//! on RVO2's Circle setup, and A* path queries on the shipped warehouse maps.
//!
//! `cargo bench --bench navigation`; divan's `items/s` is agent-steps (or path queries) per
//! second, single-threaded.

use std::path::Path;

use agent::nav::astar::AStar;
use agent::nav::grid::PlanningGrid;
use agent::orca::{Neighbor, ObstacleSet, Orca, OrcaParams};
use divan::Bencher;
use divan::counter::ItemsCount;
use glam::Vec2;
use world::map::GridMap;

fn main() {
    divan::main();
}

/// RVO2's Circle example: N agents on a circle of radius 200·N/250 m heading for the antipode.
struct Circle {
    pos: Vec<Vec2>,
    vel: Vec<Vec2>,
    goal: Vec<Vec2>,
    params: OrcaParams,
    orca: Orca,
    cells: Vec<(u32, u32)>,
    candidates: Vec<Neighbor>,
    next: Vec<Vec2>,
}

impl Circle {
    fn new(n: usize) -> Self {
        let r = 200.0 * n as f32 / 250.0;
        let pos: Vec<Vec2> = (0..n)
            .map(|i| r * Vec2::from_angle(i as f32 * std::f32::consts::TAU / n as f32))
            .collect();
        Self {
            goal: pos.iter().map(|p| -*p).collect(),
            vel: vec![Vec2::ZERO; n],
            next: vec![Vec2::ZERO; n],
            pos,
            params: OrcaParams {
                neighbor_dist: 15.0,
                max_neighbors: 10,
                time_horizon: 10.0,
                time_horizon_obst: 10.0,
                radius: 1.5,
                max_speed: 2.0,
            },
            orca: Orca::default(),
            cells: Vec::new(),
            candidates: Vec::new(),
        }
    }

    fn step(&mut self, obstacles: &ObstacleSet) {
        let cell = self.params.neighbor_dist;
        let key = |p: Vec2| {
            let c = ((p.x / cell).floor() as i32 + 1024) as u32;
            let r = ((p.y / cell).floor() as i32 + 1024) as u32;
            (r << 11) | c
        };
        self.cells.clear();
        self.cells.extend(
            self.pos
                .iter()
                .enumerate()
                .map(|(i, p)| (key(*p), i as u32)),
        );
        self.cells.sort_unstable();
        for i in 0..self.pos.len() {
            let p = self.pos[i];
            self.candidates.clear();
            let k = key(p);
            for dr in [-1i32, 0, 1] {
                for dc in [-1i32, 0, 1] {
                    let kk = (k as i32 + (dr << 11) + dc) as u32;
                    let start = self.cells.partition_point(|&(c, _)| c < kk);
                    for &(c, j) in &self.cells[start..] {
                        if c != kk {
                            break;
                        }
                        if j as usize != i {
                            self.candidates.push(Neighbor {
                                id: j,
                                position: self.pos[j as usize],
                                velocity: self.vel[j as usize],
                                radius: self.params.radius,
                            });
                        }
                    }
                }
            }
            let to_goal = self.goal[i] - p;
            let pref = if to_goal.length_squared() > 1.0 {
                to_goal.normalize()
            } else {
                to_goal
            };
            self.next[i] = self.orca.compute_velocity(
                p,
                self.vel[i],
                pref,
                &self.candidates,
                obstacles,
                &self.params,
                0.25,
            );
        }
        for i in 0..self.pos.len() {
            self.vel[i] = self.next[i];
            self.pos[i] += self.vel[i] * 0.25;
        }
    }
}

/// One ORCA step of all agents of Circle N, taken mid-run (after N/2 steps, when the agents
/// crowd the centre).
#[divan::bench(args = [250, 1000, 5000], sample_count = 20)]
fn orca_step_circle(bencher: Bencher, n: usize) {
    let obstacles = ObstacleSet::empty();
    let mut c = Circle::new(n);
    let warm = (200.0 * n as f32 / 250.0 / 0.5) as usize;
    for _ in 0..warm {
        c.step(&obstacles);
    }
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| c.step(&obstacles));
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
