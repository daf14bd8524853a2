//! The inputs of a DC-MRTA episode, shared by the world and every robot: what is read, checked
//! and drawn before the first tick.
//!
//! - [`map`]: MovingAI grid maps ([`GridMap`]), cells and their centres.
//! - [`config`]: the TOML scenario ([`ScenarioFile`], its sections, the command-line
//!   [`Overrides`]) checked into a [`Scenario`], with its [`Scenario::digest`] that every process
//!   compares.
//! - [`task_stream`]: the lifelong task stream drawn from the seed ([`TaskSpec`]); [`task_list`]
//!   an explicit list instead (`tasks.file`).
//! - [`import`]: other tools' instances (MovingAI `.scen` starts, League of Robot Runners
//!   problems).
//! - [`goals`]: the goal scenarios of the navigation benchmarks (RVO2's Circle and Blocks).
//! - [`rng`]: one seeded random stream per purpose.
//! - [`text_file`]: every input file is read through it, bounded (no `/dev/zero` forever).
//!
//! The crate knows nothing of processes, transport, the referee or the robots' code: the world
//! (`world`) and the robot (`agent`) both depend on it, never on each other.

pub mod config;
pub mod goals;
pub mod import;
pub mod map;
pub mod planning;
pub mod rng;
pub mod task_list;
pub mod task_stream;
pub mod text_file;

pub use config::*;
pub use map::{Cell, GridMap, MapError};
pub use task_stream::TaskSpec;
