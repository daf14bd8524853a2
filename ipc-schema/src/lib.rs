//! Message types and service names shared by every DC-MRTA process.
//!
//! The runtime has three iceoryx2 services per run, all below the prefix `dcmrta/<run-id>/`:
//!
//! | service    | pattern            | writers → readers  | payload / meaning                 |
//! |------------|--------------------|--------------------|-----------------------------------|
//! | `state-K`  | publish-subscribe  | each agent → world | [`AgentState`] (robot K on shard K mod 16) |
//! | `snapshot` | publish-subscribe  | world → all agents | [`SnapshotHeader`] + `[Body]`     |
//! | `ready`    | event              | agents → world     | "the answers you wait for may all be in" |
//!
//! "Snapshot k is out" is not an iceoryx2 event: the world rings a futex word in a shared page
//! (`ipc_transport::TickBell`), which wakes every agent with one system call.
//!
//! Every payload is `#[repr(C)]`, without heap or pointers, so that it can live in shared memory
//! and be read in place by any process. The snapshot is the one payload whose size depends on the
//! run: an iceoryx2 *user header* ([`SnapshotHeader`]: tick, open tasks, grid index) and a slice
//! of one [`Body`] per robot, sized by the run's robot count when the world creates the service;
//! a reader sees both through [`WorldSnapshot`]. Sizes are pinned by a test; a change of layout
//! must bump [`SCHEMA_VERSION`], which every message carries and every reader checks.
//!
//! The crate has no logic beyond layout, names and small conversions: it is the contract, and
//! every other crate depends on it, never the other way.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

mod layouts;
mod snapshot;
pub use layouts::{c_header, python_layouts};
pub use snapshot::{GridIndex, SnapshotBuffer, SnapshotHeader, WorldSnapshot};

/// Version of the message layout; bumped on every change of any payload.
pub const SCHEMA_VERSION: u32 = 6;

/// Largest number of robots in one scenario (robot ids are `0..MAX_ROBOTS`). A `run` with real
/// processes is bounded further by the shared memory its snapshot service needs, which grows with
/// the square of the robot count (`ipc_transport::snapshot_segment_bytes`).
pub const MAX_ROBOTS: usize = 16_384;

/// Largest number of open tasks a snapshot carries (the visible window).
pub const MAX_OPEN_TASKS: usize = 64;

/// Largest number of cells of the snapshot's spatial index of bodies.
pub const MAX_GRID_CELLS: usize = 64 * 64;

/// "No task" in task-id fields.
pub const NO_TASK: u32 = u32::MAX;

/// "No robot" in robot-id fields.
pub const NO_ROBOT: u32 = u32::MAX;

/// [`Body::flags`]: the robot's agent missed its last answer, so the world moves the robot on
/// its own (the last command, or braking once `sim.command_timeout_s` passed) and what the robot
/// last published of its intent is stale.
pub const BODY_STALE: u8 = 1;
/// [`Body::flags`]: the robot is paused (`[delays]` of the scenario): the world holds it still
/// whatever its agent commands, so what it published of its intent is not being carried out.
pub const BODY_PAUSED: u8 = 2;

/// "No cell" in map-cell fields (a robot that is not on the grid protocol).
pub const NO_CELL: u32 = u32::MAX;

/// Services of one run.
pub mod service {
    /// Agent → world: [`crate::AgentState`]. The prefix of the shards `state-0`, `state-1`, …
    /// (how many: `ipc_transport::STATE_SHARDS`).
    pub const STATE: &str = "state";
    /// World → agents: [`crate::WorldSnapshot`].
    pub const SNAPSHOT: &str = "snapshot";
    /// Agents → world event: a new state is published.
    pub const READY: &str = "ready";

    /// The full service name of `service` in run `run_id`: `dcmrta/<run-id>/<service>`.
    pub fn name(run_id: &str, service: &str) -> String {
        format!("dcmrta/{run_id}/{service}")
    }
}

/// What a robot is doing, as the world books it (authoritative) or as the agent reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum BodyStatus {
    /// Listed in the scenario, its process has not joined yet.
    Waiting = 0,
    /// Alive, no task booked.
    Idle = 1,
    /// Alive, driving to the origin of its booked task.
    ToPickup = 2,
    /// Alive, carrying its task to the destination.
    ToDelivery = 3,
    /// Its process died or was removed; the body may remain as an obstacle.
    Failed = 4,
    /// The robot left cleanly (the episode ended for it).
    Left = 5,
}

impl BodyStatus {
    /// Decodes a status byte; `None` for an unknown value.
    pub fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            0 => Self::Waiting,
            1 => Self::Idle,
            2 => Self::ToPickup,
            3 => Self::ToDelivery,
            4 => Self::Failed,
            5 => Self::Left,
            _ => return None,
        })
    }

    /// True for a robot that moves and takes part in the episode.
    pub fn is_active(self) -> bool {
        matches!(self, Self::Idle | Self::ToPickup | Self::ToDelivery)
    }
}

/// Whether the episode goes on; carried by every snapshot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum EpisodeState {
    /// The world waits for agents to join.
    Starting = 0,
    /// Ticks are running.
    Running = 1,
    /// The episode is over; agents should leave.
    Finished = 2,
}

impl EpisodeState {
    /// Decodes an episode-state byte; `None` for an unknown value.
    pub fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            0 => Self::Starting,
            1 => Self::Running,
            2 => Self::Finished,
            _ => return None,
        })
    }
}

/// One agent's output for one tick (service [`service::STATE`]).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("dcmrta::AgentState::v6")]
pub struct AgentState {
    /// Must equal [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The robot's id, `0..MAX_ROBOTS`.
    pub robot_id: u32,
    /// The tick of the snapshot this state answers.
    pub tick: u64,
    /// The sender's process id (the world watches it with a pidfd).
    pub pid: u32,
    /// [`BodyStatus`] as the agent believes it.
    pub status: u8,
    /// Reserved, zero.
    pub reserved: [u8; 3],
    /// Commanded velocity; m/s, world frame. Must be finite and at most the max speed.
    pub cmd_velocity: [f32; 2],
    /// The task this robot claims or works on; [`NO_TASK`] for none.
    pub claim_task: u32,
    /// Estimated travel time to the claimed task's origin; seconds, >= 0.
    pub claim_eta_s: f32,
    /// The tick at which the current claim was first made.
    pub claim_tick: u64,
    /// Wall-clock time the brain took for this tick; microseconds.
    pub decision_us: u32,
    /// Estimated time until this robot is free again (delivers its task); seconds, >= 0.
    pub busy_s: f32,
    /// The digest of the scenario the agent loaded (map, values, starts, tasks); the world
    /// refuses a hello whose digest differs from its own.
    pub scenario_digest: u64,
    /// Grid navigation: the map cell (row-major index) the robot holds, the one it stands on
    /// or is driving to; [`NO_CELL`] when it does not take part (free navigation).
    pub hold_cell: u32,
    /// Grid navigation: the robot's priority (0 idle; higher goes first).
    pub nav_priority: u32,
    /// Grid navigation: the robot's preference over the nine moves from `hold_cell`, best
    /// first, 4 bits each (0 stay, 1 +x, 2 +y, 3 −x, 4 −y, 5 +x+y, 6 −x+y, 7 −x−y, 8 +x−y).
    pub moves: u64,
    /// The run's secret, which `dcmrta run` gives its world and agents (environment variable
    /// `DCMRTA_RUN_SECRET`); 0 for none. A world that has one admits no hello without it.
    pub run_token: u64,
}

impl Default for AgentState {
    fn default() -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            robot_id: NO_ROBOT,
            tick: 0,
            pid: 0,
            status: BodyStatus::Waiting as u8,
            reserved: [0; 3],
            cmd_velocity: [0.0; 2],
            claim_task: NO_TASK,
            claim_eta_s: 0.0,
            claim_tick: 0,
            decision_us: 0,
            busy_s: 0.0,
            scenario_digest: 0,
            hold_cell: NO_CELL,
            nav_priority: 0,
            moves: 0,
            run_token: 0,
        }
    }
}

/// One robot's body as the world sees it.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("dcmrta::Body::v6")]
pub struct Body {
    /// Robot id; equals the index in [`WorldSnapshot::bodies`].
    pub id: u32,
    /// [`BodyStatus`] booked by the world.
    pub status: u8,
    /// Bits the world sets: [`BODY_STALE`], [`BODY_PAUSED`].
    pub flags: u8,
    /// Reserved, zero.
    pub reserved: [u8; 2],
    /// Centre; metres, world frame.
    pub position: [f32; 2],
    /// Velocity integrated in the last tick; m/s, world frame.
    pub velocity: [f32; 2],
    /// Disc radius; metres.
    pub radius: f32,
    /// The task booked for this robot by the claim rule; [`NO_TASK`] for none.
    pub task_id: u32,
    /// The task the robot claims in its last state (relayed for the claim rule).
    pub claim_task: u32,
    /// The relayed claim's travel-time estimate; seconds.
    pub claim_eta_s: f32,
    /// The relayed claim's first tick.
    pub claim_tick: u64,
    /// The robot's relayed estimate of its time until free; seconds.
    pub busy_s: f32,
    /// The relayed [`AgentState::hold_cell`].
    pub hold_cell: u32,
    /// The relayed [`AgentState::moves`].
    pub moves: u64,
    /// The relayed [`AgentState::nav_priority`].
    pub nav_priority: u32,
    /// The next robot in this body's cell of the snapshot's [`GridIndex`], as its id + 1
    /// (ascending ids); 0 ends the cell's list.
    pub next_in_cell: u32,
}

impl Default for Body {
    fn default() -> Self {
        Self {
            id: NO_ROBOT,
            status: BodyStatus::Waiting as u8,
            flags: 0,
            reserved: [0; 2],
            position: [0.0; 2],
            velocity: [0.0; 2],
            radius: 0.0,
            task_id: NO_TASK,
            claim_task: NO_TASK,
            claim_eta_s: 0.0,
            claim_tick: 0,
            busy_s: 0.0,
            hold_cell: NO_CELL,
            nav_priority: 0,
            moves: 0,
            next_in_cell: 0,
        }
    }
}

impl Body {
    /// All fields zero: the value of a body slot no robot wrote (robot id 0, status
    /// [`BodyStatus::Waiting`]).
    pub const ZERO: Self = Self {
        id: 0,
        status: 0,
        flags: 0,
        reserved: [0; 2],
        position: [0.0; 2],
        velocity: [0.0; 2],
        radius: 0.0,
        task_id: 0,
        claim_task: 0,
        claim_eta_s: 0.0,
        claim_tick: 0,
        busy_s: 0.0,
        hold_cell: 0,
        moves: 0,
        nav_priority: 0,
        next_in_cell: 0,
    };
}

/// One open (released, unbooked) task.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("dcmrta::TaskEntry::v6")]
pub struct TaskEntry {
    /// Task id, unique in the episode.
    pub id: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Pickup point; metres, world frame.
    pub origin: [f32; 2],
    /// Delivery point; metres, world frame.
    pub destination: [f32; 2],
    /// When the task entered the open window; seconds of simulated time.
    pub release_s: f32,
    /// Reserved, zero.
    pub reserved2: u32,
}

impl Default for TaskEntry {
    fn default() -> Self {
        Self {
            id: NO_TASK,
            reserved: 0,
            origin: [0.0; 2],
            destination: [0.0; 2],
            release_s: 0.0,
            reserved2: 0,
        }
    }
}

/// Compile-time check that every payload is shareable.
const _: () = {
    const fn zero_copy<T: ZeroCopySend>() {}
    zero_copy::<AgentState>();
    zero_copy::<SnapshotHeader>();
    zero_copy::<Body>();
};

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, size_of};

    #[test]
    fn layouts_are_pinned_for_the_schema_version() {
        assert_eq!(SCHEMA_VERSION, 6);
        assert_eq!((size_of::<AgentState>(), align_of::<AgentState>()), (88, 8));
        assert_eq!((size_of::<Body>(), align_of::<Body>()), (72, 8));
        assert_eq!((size_of::<TaskEntry>(), align_of::<TaskEntry>()), (32, 4));
        assert_eq!(size_of::<GridIndex>(), 24 + 4 * MAX_GRID_CELLS);
        assert_eq!(align_of::<SnapshotHeader>(), 8);
        assert_eq!(
            size_of::<SnapshotHeader>(),
            48 + 32 * MAX_OPEN_TASKS + size_of::<GridIndex>()
        );
    }

    #[test]
    fn type_names_are_explicit_and_versioned() {
        // SAFETY: type_name only returns a static string.
        unsafe {
            assert_eq!(AgentState::type_name(), "dcmrta::AgentState::v6");
            assert_eq!(SnapshotHeader::type_name(), "dcmrta::SnapshotHeader::v6");
            assert_eq!(Body::type_name(), "dcmrta::Body::v6");
        }
    }

    #[test]
    fn status_bytes_round_trip_and_reject_unknown() {
        for s in [
            BodyStatus::Waiting,
            BodyStatus::Idle,
            BodyStatus::ToPickup,
            BodyStatus::ToDelivery,
            BodyStatus::Failed,
            BodyStatus::Left,
        ] {
            assert_eq!(BodyStatus::from_u8(s as u8), Some(s));
        }
        assert_eq!(BodyStatus::from_u8(200), None);
        assert_eq!(EpisodeState::from_u8(3), None);
    }
}
