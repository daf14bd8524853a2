//! SplitMix64, the workspace's one seeded random source: a small generator owned by the caller
//! and passed in explicitly ([`SplitMix64`]), and its output function as a stateless hash
//! ([`mix`]).
//!
//! candle's CPU RNG cannot be seeded (`Device::Cpu.set_seed` errors), so weight initialisation
//! and action sampling draw from this generator instead: the same seed gives the same weights
//! and the same sampled actions on every machine. The robots' deterministic perturbations (the
//! brain's stuck recovery, the crowd stepper's noise) hash (seed, robot, tick) with [`mix`], so
//! they depend on the snapshot alone.

/// The SplitMix64 increment: 2^64 / φ, odd.
pub const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// The SplitMix64 output function (a bijective finaliser): close inputs give unrelated outputs.
/// `SplitMix64::new(s).next_u64()` is `mix(s.wrapping_add(GAMMA))`.
pub fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// SplitMix64 (Steele, Lea, Flood 2014): 64-bit state, passes BigCrush, one add and two
/// multiply-xorshifts per draw.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose whole future is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix(self.state)
    }

    /// Uniform in `[0, 1)` with 53 bits of precision.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Uniform integer in `0..n`; `n` must be > 0.
    pub fn below(&mut self, n: u64) -> u64 {
        // Lemire's multiply-shift; the tiny bias (< n / 2^64) is irrelevant here.
        ((self.next_u64() as u128 * n as u128) >> 64) as u64
    }

    /// A child generator for stream `stream`, independent of this one's future draws.
    pub fn fork(&self, stream: u64) -> Self {
        let mut s = Self::new(self.state ^ stream.wrapping_mul(0xd6e8_feb8_6659_fd93));
        s.next_u64();
        s
    }
}

/// Index drawn from the categorical distribution with (unnormalised, non-negative) `weights`;
/// `None` when they sum to zero or are not finite.
pub fn sample_index(rng: &mut SplitMix64, weights: &[f64]) -> Option<usize> {
    let total: f64 = weights.iter().sum();
    if !(total.is_finite() && total > 0.0) {
        return None;
    }
    let mut u = rng.next_f64() * total;
    let mut last = None;
    for (i, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            last = Some(i);
            if u < w {
                return Some(i);
            }
            u -= w;
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_unit_interval() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        for _ in 0..1000 {
            let x = a.next_f64();
            assert_eq!(x, b.next_f64());
            assert!((0.0..1.0).contains(&x));
        }
        assert_ne!(SplitMix64::new(7).fork(1), SplitMix64::new(7).fork(2));
    }

    #[test]
    fn the_stream_is_splitmix64_and_mix_its_finaliser() {
        // Reference outputs of SplitMix64 seeded with 0 (Vigna's splitmix64.c).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(mix(GAMMA), 0xe220_a839_7b1d_cdaf);
        assert_eq!(
            SplitMix64::new(41).next_u64(),
            mix(41u64.wrapping_add(GAMMA))
        );
    }

    #[test]
    fn sampling_follows_weights_and_skips_zeros() {
        let mut r = SplitMix64::new(3);
        let mut counts = [0usize; 3];
        for _ in 0..30_000 {
            counts[sample_index(&mut r, &[1.0, 0.0, 3.0]).unwrap()] += 1;
        }
        assert_eq!(counts[1], 0);
        let ratio = counts[2] as f64 / counts[0] as f64;
        assert!((2.7..3.3).contains(&ratio), "{counts:?}");
        assert_eq!(sample_index(&mut r, &[0.0, 0.0]), None);
        assert_eq!(sample_index(&mut r, &[f64::NAN]), None);
    }
}
