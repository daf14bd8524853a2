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
pub use layouts::{c_header, python_layouts};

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
    /// Bits the world sets: [`BODY_STALE`].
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

/// A uniform grid over the bodies: the bodies in cell `c` are a list that starts at
/// `cell_head[c]` and goes on through [`Body::next_in_cell`], robot ids ascending. Links are robot
/// id + 1, so 0 ends a list and all-zero bytes are an empty index. Cells are `cell_size` wide and
/// cover the map from `origin`.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("dcmrta::GridIndex::v6")]
pub struct GridIndex {
    /// Lower corner of cell (0, 0); metres, world frame.
    pub origin: [f32; 2],
    /// Cell edge; metres, > 0.
    pub cell_size: f32,
    /// Number of columns, >= 1.
    pub cols: u32,
    /// Number of rows, >= 1; `cols * rows <= MAX_GRID_CELLS`.
    pub rows: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The lowest robot id in each cell, + 1; 0 for an empty cell. `cols * rows` of them used.
    pub cell_head: [u32; MAX_GRID_CELLS],
}

/// The fixed part of the world's broadcast for one tick (service [`service::SNAPSHOT`]), carried
/// as the iceoryx2 user header of a sample whose payload is the slice of bodies, one per robot of
/// the run. Read both through [`WorldSnapshot`].
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("dcmrta::SnapshotHeader::v6")]
pub struct SnapshotHeader {
    /// Must equal [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// [`EpisodeState`].
    pub episode: u8,
    /// Reserved, zero.
    pub reserved: [u8; 3],
    /// Tick number k; agents answer with `AgentState::tick == k`.
    pub tick: u64,
    /// Simulated time at this tick; seconds (`tick * dt`).
    pub time_s: f64,
    /// Tick length; seconds.
    pub dt: f32,
    /// Number of used bodies of the payload (max robot id + 1).
    pub n_bodies: u32,
    /// Number of used entries of `tasks`.
    pub n_tasks: u32,
    /// Process id of the world (agents watch it, so they leave the moment it dies).
    pub world_pid: u32,
    /// The digest of the world's scenario; an agent whose own differs leaves with an error
    /// naming both.
    pub scenario_digest: u64,
    /// The open tasks, ascending by id.
    pub tasks: [TaskEntry; MAX_OPEN_TASKS],
    /// Spatial index of the active bodies.
    pub grid: GridIndex,
}

impl Default for SnapshotHeader {
    /// All zero (iceoryx2 writes it into every loaned sample; the world then fills it).
    fn default() -> Self {
        // SAFETY: every field is an integer, float or array of them (or of such structs), for
        // which all-zero bytes are a valid value.
        unsafe { std::mem::zeroed() }
    }
}

impl SnapshotHeader {
    /// A zeroed header on the heap (it is ~18 KiB).
    pub fn boxed() -> Box<Self> {
        // SAFETY: as in `default`: all-zero bytes are a valid header.
        unsafe { Box::<Self>::new_zeroed().assume_init() }
    }
}

/// One tick's snapshot as a reader sees it: the [`SnapshotHeader`] (its fields through `Deref`)
/// and the bodies, indexed by robot id. It borrows an iceoryx2 sample in the processes, a
/// [`SnapshotBuffer`] in `sim` and in tests.
#[derive(Clone, Copy, Debug)]
pub struct WorldSnapshot<'a> {
    header: &'a SnapshotHeader,
    bodies: &'a [Body],
}

impl<'a> WorldSnapshot<'a> {
    /// The snapshot made of `header` and the payload `bodies`.
    pub fn new(header: &'a SnapshotHeader, bodies: &'a [Body]) -> Self {
        Self { header, bodies }
    }

    /// The header.
    pub fn header(&self) -> &'a SnapshotHeader {
        self.header
    }

    /// The used bodies (`n_bodies` of them, at most the payload's length).
    pub fn bodies(&self) -> &'a [Body] {
        &self.bodies[..(self.header.n_bodies as usize).min(self.bodies.len())]
    }

    /// The used open tasks.
    pub fn tasks(&self) -> &'a [TaskEntry] {
        &self.header.tasks[..(self.header.n_tasks as usize).min(MAX_OPEN_TASKS)]
    }

    /// Calls `f` with the id of every body in grid cells overlapping the disc `(center, r)`,
    /// cell by cell, ids ascending within a cell; bodies outside the disc may be included, the
    /// caller filters by distance. Hostile links end the walk, never index out of bounds.
    pub fn for_each_near(&self, center: [f32; 2], r: f32, mut f: impl FnMut(u32)) {
        let g = &self.header.grid;
        if g.cols == 0 || g.rows == 0 || g.cell_size.is_nan() || g.cell_size <= 0.0 {
            return;
        }
        let cell = |v: f32, o: f32, n: u32| -> u32 {
            let c = ((v - o) / g.cell_size).floor();
            if c.is_nan() || c < 0.0 {
                0
            } else {
                (c as u32).min(n - 1)
            }
        };
        let (c0, c1) = (
            cell(center[0] - r, g.origin[0], g.cols),
            cell(center[0] + r, g.origin[0], g.cols),
        );
        let (r0, r1) = (
            cell(center[1] - r, g.origin[1], g.rows),
            cell(center[1] + r, g.origin[1], g.rows),
        );
        let bodies = self.bodies();
        for row in r0..=r1 {
            for col in c0..=c1 {
                let Some(&head) = g
                    .cell_head
                    .get((row as usize) * (g.cols as usize) + col as usize)
                else {
                    continue;
                };
                // A list holds each body at most once; a longer walk is a hostile cycle.
                let mut link = head;
                for _ in 0..bodies.len() {
                    let Some(body) = (link as usize).checked_sub(1).and_then(|i| bodies.get(i))
                    else {
                        break;
                    };
                    f(link - 1);
                    link = body.next_in_cell;
                }
            }
        }
    }
}

impl std::ops::Deref for WorldSnapshot<'_> {
    type Target = SnapshotHeader;

    fn deref(&self) -> &SnapshotHeader {
        self.header
    }
}

/// A snapshot owned on the heap: what `sim` and tests fill and read in place of a sample.
#[derive(Clone, Debug)]
pub struct SnapshotBuffer {
    /// The header.
    pub header: Box<SnapshotHeader>,
    /// One body per robot, indexed by id.
    pub bodies: Vec<Body>,
}

impl SnapshotBuffer {
    /// A zeroed snapshot with room for `robots` bodies.
    pub fn new(robots: usize) -> Self {
        Self {
            header: SnapshotHeader::boxed(),
            bodies: vec![Body::ZERO; robots],
        }
    }

    /// The snapshot as readers see it.
    pub fn view(&self) -> WorldSnapshot<'_> {
        WorldSnapshot::new(&self.header, &self.bodies)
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

    #[test]
    fn grid_query_visits_only_overlapping_cells_and_survives_garbage() {
        let mut s = SnapshotBuffer::new(8);
        s.header.n_bodies = 8;
        let g = &mut s.header.grid;
        g.origin = [0.0, 0.0];
        g.cell_size = 1.0;
        g.cols = 3;
        g.rows = 1;
        // cell 0: robots 4 and 6, cell 1: none, cell 2: robot 7
        g.cell_head[..3].copy_from_slice(&[5, 0, 8]);
        s.bodies[4].next_in_cell = 7;
        let mut seen = Vec::new();
        s.view().for_each_near([0.5, 0.5], 0.4, |id| seen.push(id));
        assert_eq!(seen, vec![4, 6]);
        seen.clear();
        s.view().for_each_near([1.5, 0.5], 1.0, |id| seen.push(id));
        assert_eq!(seen, vec![4, 6, 7]);
        seen.clear();
        s.view()
            .for_each_near([f32::NAN, 0.5], 1.0, |id| seen.push(id));
        assert!(seen.len() <= 3);
        // A cycle (4 → 6 → 4 …) is walked at most once per body; a link past the bodies ends it.
        s.bodies[6].next_in_cell = 5;
        s.header.grid.cell_head[2] = 9;
        seen.clear();
        s.view().for_each_near([0.5, 0.5], 5.0, |id| seen.push(id));
        assert_eq!(seen.len(), 8);
        // n_bodies beyond the payload is clipped.
        s.header.n_bodies = u32::MAX;
        assert_eq!(s.view().bodies().len(), 8);
    }
}
