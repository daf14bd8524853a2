//! [`RobotSlot`]: one robot as the referee books it (status, body, intent and outcome, claim,
//! process).

use allocator::Claim;
use glam::Vec2;
use ipc_schema::BodyStatus;

/// What a robot on the grid protocol last said of its next move, relayed unchanged to every
/// robot (the world does not take part in the protocol).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridIntent {
    /// The cell it holds, or [`NO_CELL`](ipc_schema::NO_CELL).
    pub hold_cell: u32,
    /// Its priority.
    pub priority: u32,
    /// Its packed move preference.
    pub moves: u64,
}

impl Default for GridIntent {
    fn default() -> Self {
        Self {
            hold_cell: ipc_schema::NO_CELL,
            priority: 0,
            moves: 0,
        }
    }
}

/// One robot as the world books it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotSlot {
    /// Authoritative status.
    pub status: BodyStatus,
    /// Centre; metres, world frame.
    pub position: Vec2,
    /// Velocity integrated in the last tick (outcome); m/s.
    pub velocity: Vec2,
    /// Last valid commanded velocity (intent); m/s.
    pub command: Vec2,
    /// Disc radius; metres.
    pub radius: f32,
    /// Booked task, or [`NO_TASK`](ipc_schema::NO_TASK).
    pub task: u32,
    /// The robot's current claim `(task, claim)` with the tick the world first saw it.
    pub claim: Option<(u32, Claim)>,
    /// The robot's relayed time-until-free estimate; seconds.
    pub busy_s: f32,
    /// The robot's relayed grid-navigation intent (`hold_cell`, `nav_priority`, `moves`).
    pub intent: GridIntent,
    /// Whether its agent missed the last answer (relayed as [`ipc_schema::BODY_STALE`]).
    pub stale: bool,
    /// How long its agent has not answered; seconds (0 after each answer).
    pub silent_s: f64,
    /// Registered process id (0: none, e.g. in-process robots).
    pub pid: u32,
    /// The process id it had when it failed (0: none): that process's last messages, still
    /// queued when its death was noticed, are dropped as stale, not counted as violations.
    pub dead_pid: u32,
    /// Where it entered the world.
    pub spawn: Vec2,
    /// How long the robot has been busy (driving to a pickup or carrying) and slower than
    /// [`crate::metrics::STALL_SPEED_MPS`] without a break; seconds, 0 otherwise.
    pub stall_s: f64,
    /// What is left of the robot's current pause (`[delays]`): while > 0 the world holds it
    /// still; seconds.
    pub pause_s: f64,
}
