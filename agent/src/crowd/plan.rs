//! Phase 1 of a step: each agent picks its neighbours from the grid, as ORCA would from every
//! agent in range, and computes its new velocity from the snapshot alone (preferred velocity
//! with the seeded perturbation and any stuck bias, then ORCA).

use glam::Vec2;

use super::hash::{mix, unit};
use super::nearest::{count_nearer, gather_nearest, key_dist};
use super::{Ctx, Planned, Snapshot, network_sort};
use crate::orca::{Neighbor, Orca, SeparationGuard};

/// Most neighbours ORCA may take (the scenario check allows 1..=64).
const MAX_NEIGHBORS: usize = 64;

/// Per-thread scratch of phase 1.
#[derive(Debug, Default)]
pub(super) struct Worker {
    orca: Orca,
    candidates: Vec<Neighbor>,
    /// Keys `(squared distance bits << 32) | index` of the agents in range of the one being
    /// planned.
    keys: Vec<u64>,
}

impl Ctx<'_> {
    /// Phase 1 for agents `range`, into `out` (indexed from `range.start`).
    pub(super) fn plan(
        &self,
        snap: &Snapshot,
        range: std::ops::Range<usize>,
        worker: &mut Worker,
        out: &mut [Planned],
    ) {
        let cfg = self.cfg;
        let reach = cfg.orca.neighbor_dist;
        let reach_sq = reach * reach;
        let radius = self.inflated.radius;
        let k = cfg.orca.max_neighbors.clamp(1, MAX_NEIGHBORS);
        // Neighbours this close may matter to the separation guard even when they are not among
        // the `k` nearest (a superset of the guard's own test).
        let close = 2.0 * radius + 2.0 * cfg.orca.max_speed * cfg.dt;
        let close_sq = close * close;
        for (slot, i) in out.iter_mut().zip(range) {
            let p = snap.pos[i];
            // The keys `(squared distance bits << 32) | index` of the agents in range (the bits
            // of a non-negative f32 order like the number, so keys order like ORCA's (distance,
            // id)), gathered without a branch per agent (about half of what a scan reads is out
            // of range, a coin flip a branch would mispredict), then sorted: the first `k` are
            // the ones ORCA would select from every agent in range, and the close ones after
            // them matter to the separation guard.
            let keys = &mut worker.keys;
            let room = snap.grid.len() + network_sort::SLACK;
            if keys.len() < room {
                keys.resize(room, 0);
            }
            let mut n = 0;
            if snap.grid.count_in_cell(p) * 2 < k {
                // Sparse: the k nearest lie far out, so take the whole square of the range, in
                // row spans.
                n = snap.grid.keys_within(p, reach, i as u32, keys);
            } else {
                // Dense: rings of cells, nearest first. Ring `r + 1` is at least
                // `r · cell + border` away (`border`: from `p` to the edge of its own cell), so
                // the scan stops once that is beyond the neighbour range, or once k agents and
                // the close distance are nearer than it (RVO2's shrinking query range, on a
                // grid): the rings beyond cannot change the pick.
                let cell = snap.grid.cell_size();
                let border = snap.grid.border_distance(p);
                let mut ring = 0usize;
                loop {
                    let found = snap
                        .grid
                        .ring_keys(p, ring, reach, i as u32, &mut keys[n..]);
                    n += found.unwrap_or(0);
                    let bound = ring as f32 * cell + border;
                    let bound_sq = bound * bound;
                    if found.is_none() && ring > 0 || bound_sq >= reach_sq {
                        break;
                    }
                    if close_sq < bound_sq && count_nearer(&keys[..n], bound_sq) >= k {
                        break;
                    }
                    ring += 1;
                }
            }
            let m = gather_nearest(keys, n, k, close_sq, reach_sq);
            let keys = &worker.keys[..m];
            let len = m.min(k);
            let nearest_sq = keys.first().map_or(f32::INFINITY, |&key| key_dist(key));
            // The close ones follow the k nearest: `keys[..len + close]` are the candidates.
            let close = keys[len..]
                .iter()
                .position(|&key| key_dist(key) >= close_sq)
                .unwrap_or(m - len);
            worker.candidates.clear();
            let neighbor = |&key: &u64| {
                let j = key as u32 as usize;
                Neighbor {
                    id: j as u32,
                    position: snap.pos[j],
                    velocity: snap.vel[j],
                    radius,
                }
            };
            worker
                .candidates
                .extend(keys[..len + close].iter().map(neighbor));
            let pref = self.preferred_velocity(snap, i);
            worker.orca.separation_guard = cfg.separation_guard.then_some(SeparationGuard {
                radius: cfg.orca.radius,
                neighbor_shrink: cfg.safety_margin_m,
            });
            let vel = worker.orca.compute_velocity_selected(
                p,
                snap.vel[i],
                pref,
                &worker.candidates,
                len,
                self.obstacles,
                self.inflated,
                cfg.dt,
            );
            *slot = Planned {
                vel,
                nearest_sq,
                penetration: self.penetration(p),
                lp3: worker.orca.used_lp3(),
            };
        }
    }

    /// RVO2's preferred velocity (towards the goal at the preferred speed, slower within one
    /// second of it), plus the seeded perturbation and any stuck bias.
    fn preferred_velocity(&self, snap: &Snapshot, i: usize) -> Vec2 {
        let cfg = self.cfg;
        let to_goal = snap.goal[i] - snap.pos[i];
        let mut pref = if to_goal.length_squared() > cfg.preferred_speed * cfg.preferred_speed {
            to_goal.normalize() * cfg.preferred_speed
        } else {
            to_goal
        };
        if cfg.perturbation > 0.0 {
            let h = mix(cfg.seed, i as u64, snap.step);
            let angle = unit(h) * std::f32::consts::TAU;
            let dist = unit(h >> 24) * cfg.perturbation;
            pref += dist * Vec2::from_angle(angle);
        }
        if snap.yielding[i] {
            snap.bias[i]
        } else {
            pref + snap.bias[i]
        }
    }
}
