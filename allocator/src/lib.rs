//! DC-MRTA task allocation: what a robot knows when it decides, how it decides, and how
//! conflicting decisions are settled.
//!
//! - [`observation`] is the decider's view: the open tasks with the path distance `k` from the
//!   robot to each origin and the task length `l`, the other robots it hears about, itself.
//! - [`policy`] holds the [`Policy`] trait and the hand-written policies: `nearest` (MPDM in the
//!   DC-MRTA paper), `regret` (RBTS), `auction` (a sequential single-item auction) and
//!   `lookahead`. A policy only *proposes* a task. The learned `attention` policy, its network
//!   and its training are the `attention` crate's, the one crate that links candle.
//! - [`conformance`] is the suite every policy passes, run here on the hand-written ones and
//!   by the `attention` crate on the learned one.
//! - [`refine`] lets monotone policies decide on straight-line lower bounds, refining only the
//!   chosen task's path distance (same choice, far fewer path queries).
//! - [`claims`] is the one deterministic rule that settles competing proposals. Every agent and
//!   the world evaluate it identically on the same relayed claims, so no process has to decide
//!   for another: the world merely books the outcome that everybody can compute.
//!
//! The crate depends only on plain data (`ipc-schema`), so the robot's decision code can be
//! tested, trained and run without any process, map or transport.

pub mod claims;
pub mod conformance;
pub mod observation;
pub mod policy;
pub mod refine;
pub mod rng;

pub use claims::{Claim, resolve};
pub use observation::{Observation, PathOracle, PathTable, RobotView, TaskView};
pub use policy::{Policy, PolicyError, by_name};
