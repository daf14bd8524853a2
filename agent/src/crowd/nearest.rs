//! Neighbour keys `(squared distance bits << 32) | index` and the partial sort that puts the
//! `k` nearest (and the close ones after them) at the front.

use super::network_sort;

/// How many of `keys` are nearer than `sqrt(bound_sq)`, counted without a branch per key.
pub(super) fn count_nearer(keys: &[u64], bound_sq: f32) -> usize {
    keys.iter()
        .map(|&key| usize::from(key_dist(key) < bound_sq))
        .sum()
}

/// Sorts the front of `keys[..n]` so that it holds, ascending, the `k` smallest keys (all of
/// them when there are fewer) and after them every other key nearer than `sqrt(close_sq)`,
/// possibly with more keys behind; returns the length of that sorted front. Keys are at most
/// `reach_sq` away. `keys` needs [`network_sort::SLACK`] entries past `n`.
///
/// Up to 32 keys are sorted whole. Beyond that (the dense middle of a crowd) only the keys
/// nearer than a threshold are kept and sorted: the close distance, widened by a quarter
/// until at least `k` keys lie inside, which is exact because every key left out is farther
/// than all of the kept ones.
pub(super) fn gather_nearest(
    keys: &mut [u64],
    n: usize,
    k: usize,
    close_sq: f32,
    reach_sq: f32,
) -> usize {
    const WHOLE: usize = 32;
    if n <= WHOLE {
        network_sort::sort_prefix(keys, n);
        return n;
    }
    let mut bound_sq = close_sq.max(f32::MIN_POSITIVE);
    while bound_sq < reach_sq && count_nearer(&keys[..n], bound_sq) < k {
        bound_sq *= 1.5625;
    }
    let m = if bound_sq < reach_sq {
        // Move the keys inside to the front (the order among them does not matter, they are
        // sorted next).
        let mut m = 0;
        for r in 0..n {
            let key = keys[r];
            keys[m] = key;
            m += usize::from(key_dist(key) < bound_sq);
        }
        m
    } else {
        n
    };
    network_sort::sort_prefix(keys, m);
    m
}

/// The squared distance of a neighbour key; m².
pub(super) fn key_dist(key: u64) -> f32 {
    f32::from_bits((key >> 32) as u32)
}
