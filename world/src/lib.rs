//! The DC-MRTA world: the referee of an episode, and the process that plays it.
//!
//! - The inputs (map, scenario, task stream, importers) are the `scenario` crate's, shared with
//!   the robots.
//! - [`tasks`] books every task's fate in the lifelong stream.
//! - [`referee`] is the simulation loop, written once: validate answers → book claims with the
//!   shared rule (`allocator::claims`) → integrate → [`contacts`] → pickups/deliveries →
//!   [`metrics`]. [`snapshot`] publishes the state, with a grid index of bodies.
//! - [`results`] writes `summary.json`, `tasks.csv` and `positions.csv`; [`trajectory`] the
//!   per-tick log `trajectory.bin` that `dcmrta replay` draws.
//! - [`process`] hosts the referee as the `world` OS process over iceoryx2; [`progress`] is what
//!   it reports while it runs; [`Error`] is what it can fail with.
//!
//! The referee never decides for a robot: it only validates, integrates and books outcomes that
//! every agent can compute itself from the same snapshot. Because the in-process simulator
//! (`dcmrta sim`) and the world process call the very same [`referee::World`], the two hosts give
//! identical trajectories for the same seed in lockstep mode.

pub mod contacts;
pub mod error;
pub mod fields;
pub mod metrics;
pub mod process;
pub mod progress;
pub mod referee;
pub mod results;
pub mod snapshot;
pub mod tasks;
pub mod trajectory;

pub use error::Error;
