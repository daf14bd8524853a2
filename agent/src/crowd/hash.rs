//! The crowd's seeded draws: a hash of (seed, agent, step), so that an agent's random numbers
//! depend on the snapshot alone, whatever thread plans it.

use allocator::rng;

/// A 64-bit hash of (seed, agent, step): the SplitMix64 finaliser ([`rng::mix`]) over a
/// combination.
pub(super) fn mix(seed: u64, agent: u64, step: u64) -> u64 {
    rng::mix(seed ^ agent.wrapping_mul(rng::GAMMA) ^ step.wrapping_mul(0xD1B5_4A32_D192_ED03))
}

/// The low 24 bits of `h` as a number in [0, 1).
pub(super) fn unit(h: u64) -> f32 {
    (h & 0xFF_FFFF) as f32 / (1u64 << 24) as f32
}
