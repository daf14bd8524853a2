//! The DC-MRTA world: the referee of an episode, and the process that plays it.
//!
//! - [`map`] and [`scenario`] read and check the inputs (MovingAI maps, TOML scenarios);
//!   [`goals`] the goal scenarios of the navigation benchmarks (RVO2's Circle and Blocks);
//!   [`import`] reads other tools' instances (MovingAI `.scen` starts, League of Robot Runners
//!   problems) and [`task_list`] an explicit task list (`tasks.file`).
//! - [`tasks`] draws the lifelong task stream and books every task's fate.
//! - [`referee`] is the simulation loop, written once: validate answers → book claims with the
//!   shared rule (`allocator::claims`) → integrate → [`contacts`] → pickups/deliveries →
//!   [`metrics`]. [`snapshot`] publishes the state, with a grid index of bodies.
//! - [`results`] writes `summary.json`, `tasks.csv` and `positions.csv`; [`trajectory`] the
//!   per-tick log `trajectory.bin` that `dcmrta replay` draws.
//! - [`process`] hosts the referee as the `world` OS process over iceoryx2; [`progress`] is what
//!   it reports while it runs.
//!
//! The referee never decides for a robot: it only validates, integrates and books outcomes that
//! every agent can compute itself from the same snapshot. Because the in-process simulator
//! (`dcmrta sim`) and the world process call the very same [`referee::World`], the two hosts give
//! identical trajectories for the same seed in lockstep mode.

pub mod contacts;
pub mod goals;
pub mod import;
pub mod map;
pub mod metrics;
pub mod process;
pub mod progress;
pub mod referee;
pub mod results;
pub mod scenario;
pub mod snapshot;
pub mod task_list;
pub mod tasks;
pub mod trajectory;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The episode's RNG for one purpose: ChaCha8 seeded with the scenario seed, on its own stream so
/// that adding draws for one purpose never shifts another's.
pub fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}
