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
//! the policy reaches [`Reach::AlongPath`], and the host computes those distances from one
//! distance field per origin ([`crate::Observation::paths`]). Without them (a host that gives
//! none) the bids are straight lines. A bidder that cannot reach an item does not bid on it.
//! Ties: lower bid, then lower robot id, then lower task id. When the decider wins nothing
//! (more idle robots than tasks), it bids on its nearest task by path distance, as `nearest`
//! would — the claim rule then decides.

use super::{Policy, argmin_by_key};
use crate::observation::{Observation, Reach};

/// Sequential single-item auction.
#[derive(Clone, Copy, Debug, Default)]
pub struct Auction;

impl Policy for Auction {
    fn name(&self) -> &'static str {
        "auction"
    }

    /// The bids do not use `k`; it only orders the fallback (as in `nearest`), so the choice
    /// never prefers a task more because its path distance grew.
    fn lazy_distances(&self) -> bool {
        true
    }

    fn reach(&self) -> Reach {
        Reach::AlongPath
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
        let paths = obs.paths.filter(|_| obs.paths_fit());
        let me = obs.me.id;
        // Bidder b's bid for item (_, i): its path distance, else the squared straight line
        // (same order, no sqrt); +inf where it cannot reach the origin.
        let row = 1 + obs.others.len();
        let bid = |b: &(u32, [f32; 2], Option<usize>), i: usize| match paths {
            Some(p) => p[i * row + b.2.map_or(0, |j| 1 + j)],
            None => {
                let o = obs.tasks[i].origin;
                (b.1[0] - o[0]).powi(2) + (b.1[1] - o[1]).powi(2)
            }
        };
        let mut bidder_open = vec![true; bidders.len()];
        let mut item_open = vec![true; items.len()];
        // Each bidder's best open item, recomputed only when that item is sold.
        let best_of = |i: usize, item_open: &[bool]| -> Option<(f32, usize)> {
            items
                .iter()
                .enumerate()
                .filter(|(j, _)| item_open[*j])
                .map(|(j, it)| (bid(&bidders[i], it.1), j))
                .filter(|(b, _)| b.is_finite())
                .min_by(|a, b| a.0.total_cmp(&b.0).then(items[a.1].0.cmp(&items[b.1].0)))
        };
        let mut best: Vec<Option<(f32, usize)>> =
            (0..bidders.len()).map(|i| best_of(i, &item_open)).collect();
        for _ in 0..items.len().min(bidders.len()) {
            let Some((winner, (_, item))) = best
                .iter()
                .enumerate()
                .filter(|(i, _)| bidder_open[*i])
                .filter_map(|(i, b)| b.map(|b| (i, b)))
                .min_by(|a, b| {
                    a.1.0
                        .total_cmp(&b.1.0)
                        .then(bidders[a.0].0.cmp(&bidders[b.0].0))
                        .then(items[a.1.1].0.cmp(&items[b.1.1].0))
                })
            else {
                break;
            };
            if bidders[winner].0 == me {
                return Some(items[item].0);
            }
            bidder_open[winner] = false;
            item_open[item] = false;
            for i in 0..bidders.len() {
                if bidder_open[i] && best[i].is_some_and(|b| b.1 == item) {
                    best[i] = best_of(i, &item_open);
                }
            }
        }
        argmin_by_key(obs, |t| t.pickup_distance_m)
    }
}
