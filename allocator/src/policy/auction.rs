//! `auction`: a market baseline — a sequential single-item auction among the idle robots the
//! decider knows (Koenig et al., "The Power of Sequential Single-Item Auctions for Agent
//! Coordination", AAAI 2006), run by every robot for itself on its own observation.
//!
//! Bidders are the decider and every other robot reported idle (`busy_s == 0`); items are the
//! available tasks. Each round the lowest bid over all (bidder, item) pairs wins, and winner and
//! item leave the auction; the decider takes the item it wins. The bid is the straight-line
//! distance from the bidder to the task's origin for every bidder, the decider included: the
//! decider knows only its own path distances, and a market is only consistent when every robot
//! prices every robot the same way, so that the robots that hear about the same idle robots
//! compute the same assignment without talking. Ties: lower distance, then lower robot id, then
//! lower task id. When the decider wins nothing (more idle robots than tasks), it bids on its
//! nearest task by path distance, as `nearest` would — the claim rule then decides.

use super::{Policy, argmin_by_key};
use crate::observation::Observation;

/// Sequential single-item auction.
#[derive(Clone, Copy, Debug, Default)]
pub struct Auction;

impl Policy for Auction {
    fn name(&self) -> &'static str {
        "auction"
    }

    /// Bids are straight-line distances; `k` only orders the fallback (as in `nearest`), so
    /// the choice never prefers a task more because its path distance grew.
    fn lazy_distances(&self) -> bool {
        true
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        let items: Vec<(u32, [f32; 2])> = obs
            .available()
            .filter(|t| t.origin[0].is_finite() && t.origin[1].is_finite())
            .map(|t| (t.id, t.origin))
            .collect();
        if items.is_empty() {
            return argmin_by_key(obs, |t| t.pickup_distance_m);
        }
        let mut bidders: Vec<(u32, [f32; 2])> = std::iter::once(&obs.me)
            .chain(
                obs.others
                    .iter()
                    .filter(|r| r.busy_s == 0.0 && r.id != obs.me.id),
            )
            .filter(|r| r.position[0].is_finite() && r.position[1].is_finite())
            .map(|r| (r.id, r.position))
            .collect();
        bidders.sort_by_key(|b| b.0);
        bidders.dedup_by_key(|b| b.0);
        let me = obs.me.id;
        // bid[i][j]: bidder i for item j (squared distance: same order, no sqrt).
        let bid = |b: [f32; 2], t: [f32; 2]| (b[0] - t[0]).powi(2) + (b[1] - t[1]).powi(2);
        let mut bidder_open = vec![true; bidders.len()];
        let mut item_open = vec![true; items.len()];
        // Each bidder's best open item, recomputed only when that item is sold.
        let best_of = |i: usize, item_open: &[bool]| -> Option<(f32, usize)> {
            items
                .iter()
                .enumerate()
                .filter(|(j, _)| item_open[*j])
                .map(|(j, it)| (bid(bidders[i].1, it.1), j))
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
