//! DC-MRTA task allocation: what a robot knows when it decides, how it decides, and how
//! conflicting decisions are settled.
//!
//! - [`observation`] is the decider's view: the open tasks with the path distance `k` from the
//!   robot to each origin and the task length `l`, the other robots it hears about, itself.
//! - [`policy`] holds the [`Policy`] trait and every policy: `nearest` (MPDM in the DC-MRTA paper)
//!   and `regret` (RBTS). A policy only *proposes* a task.
//! - [`claims`] is the one deterministic rule that settles competing proposals. Every agent and
//!   the world evaluate it identically on the same relayed claims, so no process has to decide
//!   for another: the world merely books the outcome that everybody can compute.
//!
//! The crate depends only on plain data (`ipc-schema`), so the robot's decision code can be
//! tested, trained and run without any process, map or transport.

pub mod claims;
pub mod observation;
pub mod policy;

pub use claims::{Claim, resolve};
pub use observation::{Observation, RobotView, TaskView};
pub use policy::{Policy, PolicyError, by_name};
