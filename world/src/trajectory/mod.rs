//! The trajectory log of an episode, `trajectory.bin`: what every robot did, tick by tick, in a
//! small binary format that both hosts write with this code and `dcmrta replay` reads back.
//!
//! The log is binary because it must stay cheap at the largest size the runtime supports (1024
//! robots over 10 000 ticks): a robot costs 25 bytes per recorded tick, and ticks are recorded
//! every [`default_stride`]`(robots)` ticks (1 up to 256 robots, 4 at 1024), so a log grows by at
//! most ~6.4 KB per simulated tick and writing it costs a few microseconds per tick. Discrete
//! events (collisions, failures, joins) are detected at every tick whatever the stride, and the
//! final state is always recorded.
//!
//! The code is split by concept: the format's records, constants and errors (`format.rs`), the
//! [`TrajectoryWriter`] (`writer.rs`), the host's error-tolerant [`Recorder`] around it
//! (`recorder.rs`) and the [`TrajectoryReader`] (`reader.rs`). Collision events are the contact
//! episodes the referee found ([`crate::contacts::ContactReport`]), not a second detection.
//!
//! # Format (version 1, all numbers little-endian)
//!
//! ```text
//! file   := MAGIC (8 bytes "DCMRTAT1") | header_len u32 | header (JSON, header_len bytes) | frame*
//! frame  := tick u32 | delivered u32 | n_open u16 | n_events u16
//!           | robot[header.robots] | open_task u32 [n_open] | event[n_events]
//! robot  := x f32 | y f32 | vx f32 | vy f32 | task u32 | claim u32 | status u8       (25 bytes)
//! event  := kind u8 | tick u32 | a u32 | b u32                                         (13 bytes)
//! ```
//!
//! - `header` is a JSON [`Header`]: scenario, seed, policy, mode, `dt_s`, robot count and radius,
//!   the stride, the map (path, width, height, cell size, and its rows as `.`/`@` text, row 0
//!   first) and every task's origin and destination by id.
//! - Positions are metres in the map frame ([`scenario::map`]), velocities the integrated ones (m/s).
//!   `task` is the booked task, `claim` the task the robot claims (its entry in the claim rule),
//!   both `u32::MAX` for none. `status` is [`ipc_schema::BodyStatus`] as a byte.
//! - `open_task`s are the task ids open (released, unbooked) at the frame's tick, ascending; the
//!   robots whose `claim` names one are its claimants.
//! - `delivered` counts the tasks delivered so far.
//! - `event`s happened at their own `tick`, after the previous frame and up to this frame's tick:
//!   [`EventKind`] `0` robot–robot collision began (`a < b`), `1` robot–map collision began
//!   (`b = u32::MAX`), `2` robot `a` failed, `3` robot `a` joined. Collisions are the contact
//!   episodes that `summary.json` counts, one event each.
//!
//! A log cut short (the host was killed) reads up to its last whole frame.

mod format;
mod reader;
mod recorder;
mod writer;

#[cfg(test)]
mod test_support;

pub use format::{
    EVENT_BYTES, Event, EventKind, FILE_NAME, FORMAT_VERSION, FRAME_HEAD_BYTES, Frame, Header,
    MAGIC, MapInfo, ROBOT_BYTES, ROBOTS_PER_STRIDE, RobotRecord, TrajectoryError, default_stride,
    position,
};
pub use reader::TrajectoryReader;
pub use recorder::Recorder;
pub use writer::{TrajectoryWriter, header_of};
