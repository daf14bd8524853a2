//! The iceoryx2 side of DC-MRTA, shared by the `world` and `agent` processes. One concept per
//! file:
//!
//! - `run_space.rs` — [`RunSpace`]: where a run's files live. Every run has its own id, its own
//!   root folder on tmpfs (under [`shm_base`], for iceoryx2's files and sockets and the tick
//!   bell) and its own shared-memory prefix, so runs and tests never collide and "nothing left
//!   behind" is a listing of two places. Cleanup is explicit and in one place
//!   ([`RunSpace::remove_stale`], [`RunSpace::remove_all`]).
//! - `services.rs` — [`Services`]: the services of `ipc_schema::service` (`state` in
//!   [`STATE_SHARDS`] shards, `snapshot`, `ready`), opened with QoS sized for `MAX_ROBOTS` plus
//!   a margin (iceoryx2's defaults of 2–16 fail at a few robots), automatic dead-node scans off
//!   (they make start and stop O(N²)), signal handling left to us.
//! - `ports.rs` — [`WorldPorts`] and [`AgentPorts`]: each process's publishers, subscribers,
//!   notifier or listener on those services, and its [`TickBell`].
//! - `watcher.rs` — [`Watcher`]: a read-only observer of a live run's snapshots, for tools
//!   (`dcmrta watch`); it opens what the world created and never creates anything.
//! - `bell.rs` — [`TickBell`]: the futex word in a shared page that wakes every agent for a new
//!   snapshot with one system call (iceoryx2 events have no broadcast), and counts the answers
//!   so only the last one of a tick wakes the world.
//! - `pidfd.rs` — [`PidFd`] and [`PidWatch`]: process handles for a WaitSet, so an agent's
//!   death wakes the world at once.
//! - `os.rs` — process-wide settings: [`raise_fd_limit`] (the world needs ~6 fds per agent and
//!   running out is silent in iceoryx2), [`install_stop_handler`] / [`stop_requested`],
//!   [`raise_priority`], [`quiet_logs`].
//! - `error.rs` — [`Error`]: what failed, on what, with iceoryx2's or the system's error as
//!   its source.
//!
//! The crate re-exports [`iceoryx2`], so the processes use the same version.

mod bell;
mod error;
mod node_owner;
mod os;
mod pidfd;
mod ports;
mod run_card;
mod run_space;
mod services;
mod watcher;

pub use iceoryx2;

pub use bell::{Ring, TickBell};
pub use error::Error;
pub use os::{install_stop_handler, quiet_logs, raise_fd_limit, raise_priority, stop_requested};
pub use pidfd::{PidFd, PidWatch};
pub use ports::{AgentPorts, SnapshotSample, WorldPorts, snapshot_view};
pub use run_card::{CARD_FILE, CONFIG_FILE, RunCard, VIEW_FILE};
pub use run_space::{
    RUN_SECRET_ENV, RunSpace, SHM_BASE, fresh_secret, run_secret_from_env, shm_base,
};
pub use services::{
    EVENT_READY, PORT_MARGIN, STATE_SHARDS, Services, snapshot_segment_bytes, state_shard,
};
pub use watcher::Watcher;
