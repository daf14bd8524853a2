//! The lifelong task stream as the scenario draws it: pickup-and-delivery tasks, drawn once, up
//! front, from the episode's seed, so the whole stream is reproducible (the world's task book
//! then releases them into the open window).

use glam::Vec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{Generator, TasksSection};
use crate::map::{Cell, GridMap};

/// RNG stream of task generation (see [`crate::rng::rng_for`]).
pub const TASK_STREAM: u64 = 1;

/// A task as generated or listed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskSpec {
    /// Task id, `0..count`.
    pub id: u32,
    /// Pickup point (a cell centre); metres, world frame.
    pub origin: Vec2,
    /// Delivery point (a cell centre); metres, world frame.
    pub destination: Vec2,
    /// Earliest time the task may enter the open window; seconds, >= 0. Generated tasks: 0
    /// (released as soon as the window has room); an explicit list (`tasks.file`) may say more.
    pub release_s: f64,
}

/// Draws `cfg.count` tasks on `map`. Points are cell centres of `reachable` (the largest
/// connected free region); origin and destination always differ.
pub fn generate(map: &GridMap, reachable: &[Cell], cfg: &TasksSection, seed: u64) -> Vec<TaskSpec> {
    let mut rng = crate::rng::rng_for(seed, TASK_STREAM);
    let mut free = vec![false; map.width * map.height];
    for &(c, r) in reachable {
        free[r * map.width + c] = true;
    }
    let draw = |rng: &mut ChaCha8Rng| -> Cell {
        match cfg.generator {
            Generator::Uniform => reachable[rng.random_range(0..reachable.len())],
            Generator::Hotspots => loop {
                let h = cfg.hotspots[rng.random_range(0..cfg.hotspots.len())];
                let (gx, gy) = gaussian_pair(rng);
                let c = (h[0] + gx * cfg.sigma_cells).round();
                let r = (h[1] + gy * cfg.sigma_cells).round();
                if c >= 0.0 && r >= 0.0 && (c as usize) < map.width && (r as usize) < map.height {
                    let cell = (c as usize, r as usize);
                    if free[cell.1 * map.width + cell.0] {
                        break cell;
                    }
                }
            },
        }
    };
    (0..cfg.count as u32)
        .map(|id| {
            let origin = draw(&mut rng);
            let destination = loop {
                let d = draw(&mut rng);
                if d != origin || reachable.len() < 2 {
                    break d;
                }
            };
            TaskSpec {
                id,
                origin: map.cell_center(origin),
                destination: map.cell_center(destination),
                release_s: 0.0,
            }
        })
        .collect()
}

/// Two independent standard normal draws (Box–Muller).
fn gaussian_pair(rng: &mut ChaCha8Rng) -> (f32, f32) {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random();
    let r = (-2.0 * u1.ln()).sqrt();
    let a = std::f64::consts::TAU * u2;
    ((r * a.cos()) as f32, (r * a.sin()) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn tight() -> GridMap {
        GridMap::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/tight_64.map"),
            0.5,
        )
        .unwrap()
    }

    #[test]
    fn generation_is_seeded_free_and_reachable() {
        let map = tight();
        let reach = map.largest_component();
        let cfg = TasksSection::default();
        let a = generate(&map, &reach, &cfg, 7);
        assert_eq!(a, generate(&map, &reach, &cfg, 7));
        assert_ne!(a, generate(&map, &reach, &cfg, 8));
        assert_eq!(a.len(), 500);
        for t in &a {
            let o = map.cell_of(t.origin).unwrap();
            let d = map.cell_of(t.destination).unwrap();
            assert!(reach.contains(&o) && reach.contains(&d));
            assert_ne!(o, d);
        }
    }
}
