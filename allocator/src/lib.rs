//! DC-MRTA task allocation: what a robot knows when it decides, how it decides, and how
//! conflicting decisions are settled.
//!
//! - [`observation`] is the decider's view: the open tasks with the path distance `k` from the
//!   robot to each origin and the task length `l`, the other robots it hears about, itself.
//! - [`policy`] holds the [`Policy`] trait and every policy: `nearest` (MPDM in the DC-MRTA paper),
//!   `regret` (RBTS), `auction` (a sequential single-item auction) and `attention` (learned). A
//!   policy only *proposes* a task.
//! - [`model`] is the attention network in candle (Kool et al. 2019 style encoder and pointer
//!   decoder) and its features; [`train`] trains it by REINFORCE with a greedy-rollout baseline,
//!   in any environment that can play an episode (the fast travel-time model in
//!   [`train::fastsim`], or the full simulator, which lives above this crate).
//! - [`refine`] lets monotone policies decide on straight-line lower bounds, refining only the
//!   chosen task's path distance (same choice, far fewer path queries).
//! - [`claims`] is the one deterministic rule that settles competing proposals. Every agent and
//!   the world evaluate it identically on the same relayed claims, so no process has to decide
//!   for another: the world merely books the outcome that everybody can compute.
//!
//! The crate depends only on plain data (`ipc-schema`), so the robot's decision code can be
//! tested, trained and run without any process, map or transport.

pub mod claims;
pub mod model;
pub mod observation;
pub mod policy;
pub mod refine;
pub mod rng;
pub mod train;

pub use claims::{Claim, resolve};
pub use observation::{Observation, PathOracle, PathTable, RobotView, TaskView};
pub use policy::{Policy, PolicyError, build, by_name};
