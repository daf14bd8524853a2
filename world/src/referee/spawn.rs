//! Where robots enter the world: the spawn points drawn from the scenario's seed (or its
//! `robots.scen` starts), the [`NoRoom`] error when the map cannot hold them, and the free spot
//! a failed robot re-enters at.

use glam::Vec2;
use ipc_schema::{BodyStatus, MAX_ROBOTS};
use rand::seq::SliceRandom;

use scenario::Scenario;
use scenario::map::Cell;

use super::World;

/// RNG stream of spawn points (see [`scenario::rng::rng_for`]).
pub const SPAWN_STREAM: u64 = 2;

/// The map cannot hold the requested number of robots at distinct spawn points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NoRoom {
    /// `robots.count`.
    pub requested: usize,
    /// Spawn points found.
    pub available: usize,
}

impl std::fmt::Display for NoRoom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "key `robots.count`: the map has room for {} robots at distinct spawn points, {} requested",
            self.available, self.requested
        )
    }
}

impl std::error::Error for NoRoom {}

impl World {
    /// Where robot `id` re-enters: its spawn point, or the nearest free reachable cell to it.
    pub(super) fn free_spawn_for(&self, id: u32) -> Vec2 {
        let map = &self.scenario.map;
        let Some(slot) = self.robots.get(id as usize) else {
            return Vec2::ZERO;
        };
        let clear = |p: Vec2| {
            self.robots.iter().enumerate().all(|(j, r)| {
                j == id as usize
                    || !(r.status.is_active() || r.status == BodyStatus::Failed)
                    || r.position.distance(p) >= r.radius + slot.radius + 0.05
            })
        };
        if clear(slot.spawn) {
            return slot.spawn;
        }
        self.reachable
            .iter()
            .map(|&c| map.cell_center(c))
            .filter(|&p| clear(p))
            .min_by(|a, b| {
                a.distance_squared(slot.spawn)
                    .total_cmp(&b.distance_squared(slot.spawn))
            })
            .unwrap_or(slot.spawn)
    }
}

/// `count` distinct spawn points on reachable cell centres, at least a diameter (+5 cm) apart,
/// drawn from the scenario's seed; or the centres of the `robots.scen` start cells, as given.
pub(super) fn spawn_points(scenario: &Scenario, reachable: &[Cell]) -> Vec<Vec2> {
    let f = &scenario.file;
    let n = f.robots.count.min(MAX_ROBOTS);
    if let Some(starts) = &scenario.starts {
        return starts
            .iter()
            .take(n)
            .map(|&c| scenario.map.cell_center(c))
            .collect();
    }
    let mut cells = reachable.to_vec();
    let mut rng = scenario::rng::rng_for(f.seed, SPAWN_STREAM);
    cells.shuffle(&mut rng);
    let min_d = 2.0 * f.robots.radius_m + 0.05;
    let mut out: Vec<Vec2> = Vec::with_capacity(n);
    for c in cells {
        if out.len() == n {
            break;
        }
        let p = scenario.map.cell_center(c);
        if out.iter().all(|q| q.distance(p) >= min_d) {
            out.push(p);
        }
    }
    out
}
