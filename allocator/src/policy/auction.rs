//! `auction`: a market baseline — a sequential single-item auction among the idle robots the
//! decider knows (Koenig et al., "The Power of Sequential Single-Item Auctions for Agent
//! Coordination", AAAI 2006), run by every robot for itself on its own observation.
//!
//! Bidders are the decider and every other robot reported idle (`busy_s == 0`); items are the
//! available tasks. Each round the lowest bid over all (bidder, item) pairs wins, and winner and
//! item leave the auction; the decider takes the item it wins. A market is only consistent
//! when every robot prices every robot the same way, so that the robots that hear about the same
//! idle robots compute the same assignment without talking. So the bid is the path distance
//! over the static map from the bidder's position to the task's origin, for every bidder alike:
//! the policy asks for paths ([`Policy::wants_paths`]), and the host answers from one distance field per
//! origin ([`crate::Observation::paths`]). Without them (a host that gives none, or the
//! `auction-line` variant, which asks for none) the bids are straight lines. A bidder that
//! cannot reach an item does not bid on it. Ties: lower bid, then lower robot id, then lower
//! task id. When the decider wins nothing (more idle robots than tasks), it bids on its
//! nearest task by path distance, as `nearest` would — the claim rule then decides.
//!
//! Path distances are asked for lazily: every pair starts at its straight line, a lower bound
//! of its path, and a pair is asked about only when that bound is the lowest bid still open.
//! The auction sold is exactly the one with every bid exact (a pair is sold only when its bid is
//! exact and no open pair's bound is below it), and with a crowd of idle robots only the pairs
//! near each origin are ever asked about.

use super::{Policy, argmin_by_key};
use crate::observation::{Observation, distance};

/// Straight lines are shrunk by this factor to bound the host's path distances from below
/// despite rounding (the host's distances are at least the straight line, computed another way).
const BOUND_SLACK: f32 = 1.0 - 1e-3;

/// Sequential single-item auction.
#[derive(Clone, Copy, Debug)]
pub struct Auction {
    /// Bid path distances (`auction`); false bids straight lines (`auction-line`), which costs
    /// no distance field: with 1000 agent processes on one machine the fields cost each agent
    /// 1.4–1.7× the CPU (docs/allocation.md).
    pub path_bids: bool,
}

impl Default for Auction {
    fn default() -> Self {
        Self { path_bids: true }
    }
}

impl Policy for Auction {
    fn name(&self) -> &'static str {
        if self.path_bids {
            "auction"
        } else {
            "auction-line"
        }
    }

    /// The bids do not use `k`; it only orders the fallback (as in `nearest`), so the choice
    /// never prefers a task more because its path distance grew.
    fn lazy_distances(&self) -> bool {
        true
    }

    fn wants_paths(&self) -> bool {
        self.path_bids
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        // Items: (task id, index in obs.tasks).
        let items: Vec<(u32, usize)> = obs
            .tasks
            .iter()
            .enumerate()
            .filter(|(_, t)| t.is_available())
            .filter(|(_, t)| t.origin[0].is_finite() && t.origin[1].is_finite())
            .map(|(i, t)| (t.id, i))
            .collect();
        if items.is_empty() {
            return argmin_by_key(obs, |t| t.pickup_distance_m);
        }
        // Bidders: (robot id, position, who: None for the decider, Some(j) for others[j]).
        let mut bidders: Vec<(u32, [f32; 2], Option<usize>)> =
            std::iter::once((obs.me.id, obs.me.position, None))
                .chain(
                    obs.others
                        .iter()
                        .enumerate()
                        .filter(|(_, r)| r.busy_s == 0.0 && r.id != obs.me.id)
                        .map(|(j, r)| (r.id, r.position, Some(j))),
                )
                .filter(|b| b.1[0].is_finite() && b.1[1].is_finite())
                .collect();
        bidders.sort_by_key(|b| b.0);
        bidders.dedup_by_key(|b| b.0);
        let me = obs.me.id;
        let n = items.len();
        // Without paths every bid is exact at once: the squared straight line (same order).
        let paths = obs.paths.filter(|_| self.path_bids);
        // Per (bidder, item), bidder-major: the bid, and whether it is exact or a lower bound.
        let mut bids = Vec::with_capacity(bidders.len() * n);
        let mut exact = Vec::with_capacity(bidders.len() * n);
        for b in &bidders {
            for &(_, i) in &items {
                let o = obs.tasks[i].origin;
                bids.push(match paths {
                    Some(_) => distance(b.1, o) * BOUND_SLACK,
                    None => (b.1[0] - o[0]).powi(2) + (b.1[1] - o[1]).powi(2),
                });
                exact.push(paths.is_none());
            }
        }
        let mut bidder_open = vec![true; bidders.len()];
        let mut item_open = vec![true; n];
        // Each bidder's lowest open (bid, item), recomputed when that item is sold or its bid
        // made exact; a bidder with no finite bid left has none.
        let best_of = |bids: &[f32], b: usize, item_open: &[bool]| -> Option<(f32, usize)> {
            (0..n)
                .filter(|&j| item_open[j] && bids[b * n + j].is_finite())
                .map(|j| (bids[b * n + j], j))
                .min_by(|x, y| x.0.total_cmp(&y.0).then(items[x.1].0.cmp(&items[y.1].0)))
        };
        let mut best: Vec<Option<(f32, usize)>> = (0..bidders.len())
            .map(|b| best_of(&bids, b, &item_open))
            .collect();
        while let Some((winner, (_, item))) = best
            .iter()
            .enumerate()
            .filter(|(b, _)| bidder_open[*b])
            .filter_map(|(b, x)| x.map(|x| (b, x)))
            .min_by(|x, y| {
                x.1.0
                    .total_cmp(&y.1.0)
                    .then(bidders[x.0].0.cmp(&bidders[y.0].0))
                    .then(items[x.1.1].0.cmp(&items[y.1.1].0))
            })
        {
            let k = winner * n + item;
            if !exact[k] {
                // The lowest open bid is a bound: ask for the path, then look again.
                let path = paths.map_or(f32::INFINITY, |p| {
                    p.path_m(items[item].1, bidders[winner].2)
                });
                debug_assert!(
                    path.is_nan() || path >= bids[k],
                    "a path below its straight line"
                );
                bids[k] = path;
                exact[k] = true;
                best[winner] = best_of(&bids, winner, &item_open);
                continue;
            }
            if bidders[winner].0 == me {
                return Some(items[item].0);
            }
            bidder_open[winner] = false;
            item_open[item] = false;
            for b in 0..bidders.len() {
                if bidder_open[b] && best[b].is_some_and(|x| x.1 == item) {
                    best[b] = best_of(&bids, b, &item_open);
                }
            }
        }
        argmin_by_key(obs, |t| t.pickup_distance_m)
    }
}
