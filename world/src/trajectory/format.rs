//! The records of a log, its constants and its errors, and the byte layout of a frame's parts:
//! every encoding the writer uses is decoded here by the reader, in one place.

use std::io;

use glam::Vec2;
use serde::{Deserialize, Serialize};

/// The log's file name inside a results folder.
pub const FILE_NAME: &str = "trajectory.bin";
/// The first bytes of every log.
pub const MAGIC: [u8; 8] = *b"DCMRTAT1";
/// `header.version` written by this code; readers refuse others.
pub const FORMAT_VERSION: u32 = 1;
/// Bytes of one robot record.
pub const ROBOT_BYTES: usize = 25;
/// Bytes of one event record.
pub const EVENT_BYTES: usize = 13;
/// Bytes of a frame's fixed part.
pub const FRAME_HEAD_BYTES: usize = 12;
/// Robots per unit of the default stride (see [`default_stride`]).
pub const ROBOTS_PER_STRIDE: usize = 256;
/// Largest header accepted by the reader; bytes.
pub(super) const MAX_HEADER_BYTES: u32 = 64 << 20;

/// Every how many ticks a log of `robots` robots records a frame: `ceil(robots / 256)`, at
/// least 1.
pub fn default_stride(robots: usize) -> u32 {
    robots.div_ceil(ROBOTS_PER_STRIDE).max(1) as u32
}

/// The map as the log describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapInfo {
    /// The map file.
    pub path: String,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Edge of a cell; metres.
    pub cell_size_m: f32,
    /// `height` strings of `width` characters, `@` blocked and `.` free, row 0 first.
    pub rows: Vec<String>,
}

/// The JSON header of a log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Always `dcmrta-trajectory`.
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// Scenario name.
    pub scenario: String,
    /// The scenario file.
    pub scenario_file: String,
    /// The episode's seed.
    pub seed: u64,
    /// Task-allocation policy.
    pub policy: String,
    /// `sim`, `lockstep` or `realtime`.
    pub mode: String,
    /// Git revision of the binary that wrote the log.
    pub git_rev: String,
    /// Seconds per tick.
    pub dt_s: f32,
    /// Robots (records per frame).
    pub robots: usize,
    /// Robot disc radius; metres.
    pub radius_m: f32,
    /// Frames are recorded every `stride` ticks (plus the last tick).
    pub stride: u32,
    /// Tasks in the episode.
    pub tasks_total: usize,
    /// The map.
    pub map: MapInfo,
    /// `[origin_x, origin_y, destination_x, destination_y]` of every task, by id; metres.
    pub tasks: Vec<[f32; 4]>,
}

/// One robot in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotRecord {
    /// Centre; metres.
    pub position: [f32; 2],
    /// Integrated velocity; m/s.
    pub velocity: [f32; 2],
    /// Booked task or `u32::MAX`.
    pub task: u32,
    /// Claimed task or `u32::MAX`.
    pub claim: u32,
    /// [`ipc_schema::BodyStatus`] byte.
    pub status: u8,
}

impl RobotRecord {
    /// Appends the record's [`ROBOT_BYTES`] bytes to `b`.
    pub(super) fn encode(&self, b: &mut Vec<u8>) {
        let [x, y] = self.position;
        let [vx, vy] = self.velocity;
        for v in [x, y, vx, vy] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&self.task.to_le_bytes());
        b.extend_from_slice(&self.claim.to_le_bytes());
        b.push(self.status);
    }

    /// Decodes the record at the start of `b` (at least [`ROBOT_BYTES`] bytes).
    pub(super) fn decode(b: &[u8]) -> Self {
        Self {
            position: [f32_at(b, 0), f32_at(b, 4)],
            velocity: [f32_at(b, 8), f32_at(b, 12)],
            task: u32_at(b, 16),
            claim: u32_at(b, 20),
            status: b[24],
        }
    }
}

/// What an [`Event`] records.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum EventKind {
    /// A robot–robot collision began between `a` and `b` (`a < b`).
    AgentAgent = 0,
    /// A robot–map collision of `a` began.
    AgentObstacle = 1,
    /// Robot `a` failed (its process died).
    Failed = 2,
    /// Robot `a` joined (or re-joined after a failure).
    Joined = 3,
}

impl EventKind {
    /// Decodes a kind byte.
    pub fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            0 => Self::AgentAgent,
            1 => Self::AgentObstacle,
            2 => Self::Failed,
            3 => Self::Joined,
            _ => return None,
        })
    }
}

/// A discrete event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Event {
    /// Tick at which it happened.
    pub tick: u32,
    /// What happened.
    pub kind: EventKind,
    /// The robot.
    pub a: u32,
    /// The other robot, or `u32::MAX`.
    pub b: u32,
}

impl Event {
    /// Appends the event's [`EVENT_BYTES`] bytes to `b`.
    pub(super) fn encode(&self, b: &mut Vec<u8>) {
        b.push(self.kind as u8);
        b.extend_from_slice(&self.tick.to_le_bytes());
        b.extend_from_slice(&self.a.to_le_bytes());
        b.extend_from_slice(&self.b.to_le_bytes());
    }

    /// Decodes the event at the start of `b` (at least [`EVENT_BYTES`] bytes).
    pub(super) fn decode(b: &[u8]) -> Result<Self, TrajectoryError> {
        Ok(Self {
            kind: EventKind::from_u8(b[0]).ok_or(TrajectoryError::BadEvent(b[0]))?,
            tick: u32_at(b, 1),
            a: u32_at(b, 5),
            b: u32_at(b, 9),
        })
    }
}

/// The fixed part of a frame: its tick, the delivered count and how many open tasks and events
/// follow the robot records.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct FrameHead {
    /// The tick.
    pub tick: u32,
    /// Tasks delivered so far.
    pub delivered: u32,
    /// Open task ids that follow the robots.
    pub n_open: u16,
    /// Events that follow the open task ids.
    pub n_events: u16,
}

impl FrameHead {
    /// Appends the head's [`FRAME_HEAD_BYTES`] bytes to `b`.
    pub fn encode(&self, b: &mut Vec<u8>) {
        b.extend_from_slice(&self.tick.to_le_bytes());
        b.extend_from_slice(&self.delivered.to_le_bytes());
        b.extend_from_slice(&self.n_open.to_le_bytes());
        b.extend_from_slice(&self.n_events.to_le_bytes());
    }

    /// Decodes a head.
    pub fn decode(b: &[u8; FRAME_HEAD_BYTES]) -> Self {
        Self {
            tick: u32_at(b, 0),
            delivered: u32_at(b, 4),
            n_open: u16::from_le_bytes([b[8], b[9]]),
            n_events: u16::from_le_bytes([b[10], b[11]]),
        }
    }
}

/// The little-endian `u32` at `b[i..i + 4]`.
pub(super) fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_bits(u32_at(b, i))
}

/// One recorded tick.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// The tick.
    pub tick: u32,
    /// Tasks delivered so far.
    pub delivered: u32,
    /// Every robot, by id.
    pub robots: Vec<RobotRecord>,
    /// Open task ids, ascending.
    pub open: Vec<u32>,
    /// Events since the previous frame.
    pub events: Vec<Event>,
}

/// Why a log could not be read.
#[derive(Debug)]
pub enum TrajectoryError {
    /// Reading the file failed.
    Io(io::Error),
    /// The file does not start with [`MAGIC`].
    NotATrajectory,
    /// The header is not valid JSON for a [`Header`].
    Header(String),
    /// The header names a format version this code does not read.
    Version(u32),
    /// A frame holds an unknown event kind.
    BadEvent(u8),
}

impl std::fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io(e) => write!(f, "{e}"),
            Self::NotATrajectory => write!(f, "not a dcmrta trajectory log (bad magic)"),
            Self::Header(e) => write!(f, "bad header: {e}"),
            Self::Version(v) => write!(
                f,
                "format version {v}; this build reads version {FORMAT_VERSION}"
            ),
            Self::BadEvent(k) => write!(f, "unknown event kind {k}"),
        }
    }
}

impl std::error::Error for TrajectoryError {}

impl From<io::Error> for TrajectoryError {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

/// A position as `Vec2` (convenience for readers).
pub fn position(r: &RobotRecord) -> Vec2 {
    Vec2::from(r.position)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_stride_bounds_the_records_per_tick() {
        assert_eq!(default_stride(0), 1);
        assert_eq!(default_stride(1), 1);
        assert_eq!(default_stride(256), 1);
        assert_eq!(default_stride(257), 2);
        assert_eq!(default_stride(1024), 4);
    }

    #[test]
    fn records_encode_to_their_documented_sizes_and_decode_back() {
        let robot = RobotRecord {
            position: [1.5, -2.25],
            velocity: [0.125, f32::MIN_POSITIVE],
            task: 7,
            claim: u32::MAX,
            status: 3,
        };
        let event = Event {
            tick: 42,
            kind: EventKind::AgentObstacle,
            a: 9,
            b: u32::MAX,
        };
        let head = FrameHead {
            tick: 1000,
            delivered: 12,
            n_open: 3,
            n_events: 1,
        };
        let mut b = Vec::new();
        robot.encode(&mut b);
        assert_eq!(b.len(), ROBOT_BYTES);
        assert_eq!(RobotRecord::decode(&b), robot);
        b.clear();
        event.encode(&mut b);
        assert_eq!(b.len(), EVENT_BYTES);
        assert_eq!(Event::decode(&b).unwrap(), event);
        b[0] = 9;
        assert!(matches!(
            Event::decode(&b),
            Err(TrajectoryError::BadEvent(9))
        ));
        b.clear();
        head.encode(&mut b);
        assert_eq!(FrameHead::decode(b.as_slice().try_into().unwrap()), head);
    }
}
