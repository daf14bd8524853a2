//! The episode's random draws: one seeded stream per purpose.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The episode's RNG for one purpose: ChaCha8 seeded with the scenario seed, on its own stream so
/// that adding draws for one purpose never shifts another's.
pub fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}
