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
//! - Positions are metres in the map frame ([`crate::map`]), velocities the integrated ones (m/s).
//!   `task` is the booked task, `claim` the task the robot claims (its entry in the claim rule),
//!   both `u32::MAX` for none. `status` is [`BodyStatus`] as a byte.
//! - `open_task`s are the task ids open (released, unbooked) at the frame's tick, ascending; the
//!   robots whose `claim` names one are its claimants.
//! - `delivered` counts the tasks delivered so far.
//! - `event`s happened at their own `tick`, after the previous frame and up to this frame's tick:
//!   [`EventKind`] `0` robot–robot collision began (`a < b`), `1` robot–map collision began
//!   (`b = u32::MAX`), `2` robot `a` failed, `3` robot `a` joined. Collisions are the contact
//!   episodes that `summary.json` counts, one event each.
//!
//! A log cut short (the host was killed) reads up to its last whole frame.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use glam::Vec2;
use ipc_schema::{BodyStatus, NO_ROBOT, NO_TASK};
use serde::{Deserialize, Serialize};

use crate::contacts::{CONTACT_EPS, Disc, discs_overlap, obstacle_penetration};
use crate::referee::{RobotSlot, World};
use crate::scenario::DeadBody;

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
const MAX_HEADER_BYTES: u32 = 64 << 20;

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
    /// [`BodyStatus`] byte.
    pub status: u8,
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

/// The header of a log for `world` as it is now, hosted as `mode`.
pub fn header_of(world: &World, mode: &str, stride: u32) -> Header {
    let s = world.scenario();
    let f = &s.file;
    let map = &s.map;
    let rows = (0..map.height)
        .map(|r| {
            (0..map.width)
                .map(|c| {
                    if map.is_blocked(c as isize, r as isize) {
                        '@'
                    } else {
                        '.'
                    }
                })
                .collect()
        })
        .collect();
    Header {
        format: "dcmrta-trajectory".into(),
        version: FORMAT_VERSION,
        scenario: f.name.clone(),
        scenario_file: s.source.display().to_string(),
        seed: f.seed,
        policy: f.policy.name.clone(),
        mode: mode.into(),
        git_rev: crate::results::GIT_REV.into(),
        dt_s: f.sim.dt_s,
        robots: world.robots().len(),
        radius_m: f.robots.radius_m,
        stride,
        tasks_total: world.book().total(),
        map: MapInfo {
            path: f.map.path.display().to_string(),
            width: map.width,
            height: map.height,
            cell_size_m: map.cell_size,
            rows,
        },
        tasks: world
            .book()
            .records()
            .iter()
            .map(|r| {
                let (o, d) = (r.spec.origin, r.spec.destination);
                [o.x, o.y, d.x, d.y]
            })
            .collect(),
    }
}

/// Writes a log: create it before the first tick, [`record`](Self::record) after every
/// `World::step`, [`finish`](Self::finish) at the end.
pub struct TrajectoryWriter {
    out: BufWriter<File>,
    buf: Vec<u8>,
    stride: u32,
    last_frame_tick: u64,
    pending: Vec<Event>,
    status: Vec<BodyStatus>,
    seen_agent_agent: u64,
    seen_agent_obstacle: u64,
    /// Robot pairs in contact, ascending (mirrors the referee's contact episodes).
    pairs: Vec<(u32, u32)>,
    /// Robots in contact with the map, ascending.
    walls: Vec<u32>,
    frames: u64,
}

impl TrajectoryWriter {
    /// Creates the log at `path`, writes its header and a frame of `world`'s current state.
    pub fn create(path: &Path, world: &World, mode: &str, stride: u32) -> io::Result<Self> {
        let stride = stride.max(1);
        let mut out = BufWriter::with_capacity(1 << 16, File::create(path)?);
        let header =
            serde_json::to_vec(&header_of(world, mode, stride)).map_err(io::Error::other)?;
        out.write_all(&MAGIC)?;
        out.write_all(&(header.len() as u32).to_le_bytes())?;
        out.write_all(&header)?;
        let m = world.metrics();
        let mut w = Self {
            out,
            buf: Vec::with_capacity(FRAME_HEAD_BYTES + world.robots().len() * ROBOT_BYTES),
            stride,
            last_frame_tick: world.tick(),
            pending: Vec::new(),
            status: world.robots().iter().map(|r| r.status).collect(),
            seen_agent_agent: m.collisions_agent_agent,
            seen_agent_obstacle: m.collisions_agent_obstacle,
            pairs: Vec::new(),
            walls: Vec::new(),
            frames: 0,
        };
        w.write_frame(world)?;
        Ok(w)
    }

    /// Takes the state after a `World::step`: detects events, and writes a frame when the tick
    /// is a multiple of the stride.
    pub fn record(&mut self, world: &World) -> io::Result<()> {
        self.detect_events(world);
        if world.tick().is_multiple_of(self.stride as u64) {
            self.write_frame(world)?;
        }
        Ok(())
    }

    /// Writes the final frame (unless the last tick is recorded already) and flushes; returns
    /// the number of frames in the log.
    pub fn finish(mut self, world: &World) -> io::Result<u64> {
        self.detect_events(world);
        if world.tick() != self.last_frame_tick || !self.pending.is_empty() {
            self.write_frame(world)?;
        }
        self.out.flush()?;
        Ok(self.frames)
    }

    fn write_frame(&mut self, world: &World) -> io::Result<()> {
        let open = world.book().open();
        let b = &mut self.buf;
        b.clear();
        b.extend_from_slice(&(world.tick() as u32).to_le_bytes());
        b.extend_from_slice(&(world.book().delivered() as u32).to_le_bytes());
        b.extend_from_slice(&(open.len().min(u16::MAX as usize) as u16).to_le_bytes());
        b.extend_from_slice(&(self.pending.len().min(u16::MAX as usize) as u16).to_le_bytes());
        for r in world.robots() {
            for v in [r.position.x, r.position.y, r.velocity.x, r.velocity.y] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&r.task.to_le_bytes());
            let claim = r.claim.map_or(NO_TASK, |(t, _)| t);
            b.extend_from_slice(&claim.to_le_bytes());
            b.push(r.status as u8);
        }
        for &t in open.iter().take(u16::MAX as usize) {
            b.extend_from_slice(&t.to_le_bytes());
        }
        for e in self.pending.drain(..).take(u16::MAX as usize) {
            b.push(e.kind as u8);
            b.extend_from_slice(&e.tick.to_le_bytes());
            b.extend_from_slice(&e.a.to_le_bytes());
            b.extend_from_slice(&e.b.to_le_bytes());
        }
        self.out.write_all(b)?;
        self.last_frame_tick = world.tick();
        self.frames += 1;
        Ok(())
    }

    /// Status changes every tick; collisions only when the referee counted a new one (the
    /// contact sets are re-checked pair by pair otherwise, which costs nothing without contacts).
    fn detect_events(&mut self, world: &World) {
        let tick = world.tick() as u32;
        let robots = world.robots();
        for (id, r) in robots.iter().enumerate() {
            let before = std::mem::replace(&mut self.status[id], r.status);
            let event = |kind| Event {
                tick,
                kind,
                a: id as u32,
                b: NO_ROBOT,
            };
            if r.status == BodyStatus::Failed && before != BodyStatus::Failed {
                self.pending.push(event(EventKind::Failed));
            } else if r.status.is_active() && !before.is_active() {
                self.pending.push(event(EventKind::Joined));
            }
        }
        let keep_dead = world.scenario().file.failure.dead_body == DeadBody::Obstacle;
        let body =
            |r: &RobotSlot| r.status.is_active() || (keep_dead && r.status == BodyStatus::Failed);
        let disc = |id: u32| {
            let r = &robots[id as usize];
            Disc {
                id,
                center: r.position,
                radius: r.radius,
            }
        };
        let map = &world.scenario().map;
        let in_wall = |id: u32| {
            obstacle_penetration(
                map,
                robots[id as usize].position,
                robots[id as usize].radius,
            ) > CONTACT_EPS
        };
        // An episode lasts while the contact does; a new one is always counted by the referee.
        self.pairs.retain(|&(a, b)| {
            body(&robots[a as usize]) && body(&robots[b as usize]) && overlap(&disc(a), &disc(b))
        });
        self.walls
            .retain(|&a| body(&robots[a as usize]) && in_wall(a));
        let m = world.metrics();
        if m.collisions_agent_agent > self.seen_agent_agent {
            let now = overlapping_pairs(robots, &body);
            for &(a, b) in &now {
                if self.pairs.binary_search(&(a, b)).is_err() {
                    self.pending.push(Event {
                        tick,
                        kind: EventKind::AgentAgent,
                        a,
                        b,
                    });
                }
            }
            self.pairs = now;
        }
        if m.collisions_agent_obstacle > self.seen_agent_obstacle {
            let now: Vec<u32> = (0..robots.len() as u32)
                .filter(|&a| body(&robots[a as usize]) && in_wall(a))
                .collect();
            for &a in &now {
                if self.walls.binary_search(&a).is_err() {
                    self.pending.push(Event {
                        tick,
                        kind: EventKind::AgentObstacle,
                        a,
                        b: NO_ROBOT,
                    });
                }
            }
            self.walls = now;
        }
        self.seen_agent_agent = m.collisions_agent_agent;
        self.seen_agent_obstacle = m.collisions_agent_obstacle;
    }
}

/// Every overlapping pair `(a, b)`, `a < b`, ascending, among robots with `body`; sweep and
/// prune along x.
fn overlapping_pairs(robots: &[RobotSlot], body: &dyn Fn(&RobotSlot) -> bool) -> Vec<(u32, u32)> {
    let mut ids: Vec<u32> = (0..robots.len() as u32)
        .filter(|&i| body(&robots[i as usize]))
        .collect();
    ids.sort_by(|&a, &b| {
        robots[a as usize]
            .position
            .x
            .total_cmp(&robots[b as usize].position.x)
    });
    let max_r = robots.iter().map(|r| r.radius).fold(0.0f32, f32::max);
    let disc = |id: u32| Disc {
        id,
        center: robots[id as usize].position,
        radius: robots[id as usize].radius,
    };
    let mut out = Vec::new();
    for (k, &a) in ids.iter().enumerate() {
        let da = disc(a);
        for &b in &ids[k + 1..] {
            let db = disc(b);
            if db.center.x - da.center.x > 2.0 * max_r {
                break;
            }
            if overlap(&da, &db) {
                out.push((a.min(b), a.max(b)));
            }
        }
    }
    out.sort_unstable();
    out
}

/// The referee's [`discs_overlap`], with the squared-distance test first: discs that do not
/// touch never reach parry2d.
fn overlap(a: &Disc, b: &Disc) -> bool {
    a.center.distance_squared(b.center) < (a.radius + b.radius).powi(2) && discs_overlap(a, b)
}

/// The log writer as a host uses it: errors become one warning (a log event) and switch the log
/// off; the episode never stops because of its log.
pub struct Recorder {
    writer: Option<TrajectoryWriter>,
    path: PathBuf,
}

impl Recorder {
    /// Starts `dir/trajectory.bin` (creating `dir`) with the default stride; `None` records
    /// nothing.
    pub fn open(dir: Option<&Path>, world: &World, mode: &str) -> Self {
        let Some(dir) = dir else {
            return Self {
                writer: None,
                path: PathBuf::new(),
            };
        };
        let path = dir.join(FILE_NAME);
        let stride = default_stride(world.robots().len());
        let writer = std::fs::create_dir_all(dir)
            .and_then(|()| TrajectoryWriter::create(&path, world, mode, stride));
        let mut r = Self { writer: None, path };
        r.writer = r.check(writer);
        r
    }

    /// Records the state after a step.
    pub fn record(&mut self, world: &World) {
        if let Some(w) = &mut self.writer {
            let result = w.record(world);
            if self.check(result).is_none() {
                self.writer = None;
            }
        }
    }

    /// Writes the last frame and closes the log.
    pub fn finish(mut self, world: &World) {
        if let Some(w) = self.writer.take() {
            let result = w.finish(world);
            self.check(result);
        }
    }

    fn check<T>(&self, r: io::Result<T>) -> Option<T> {
        r.map_err(|e| {
            tracing::warn!(
                "trajectory log {}: {e}; the episode goes on without it",
                self.path.display()
            )
        })
        .ok()
    }
}

/// Reads a log frame by frame.
pub struct TrajectoryReader {
    input: BufReader<File>,
    header: Header,
    truncated: bool,
    buf: Vec<u8>,
}

impl TrajectoryReader {
    /// Opens the log at `path` and reads its header.
    pub fn open(path: &Path) -> Result<Self, TrajectoryError> {
        let mut input = BufReader::with_capacity(1 << 16, File::open(path)?);
        let mut magic = [0u8; 8];
        if read_full(&mut input, &mut magic)? != magic.len() || magic != MAGIC {
            return Err(TrajectoryError::NotATrajectory);
        }
        let mut len = [0u8; 4];
        if read_full(&mut input, &mut len)? != len.len() {
            return Err(TrajectoryError::Header(
                "file ends inside the header".into(),
            ));
        }
        let len = u32::from_le_bytes(len);
        if len > MAX_HEADER_BYTES {
            return Err(TrajectoryError::Header(format!(
                "length {len} is too large"
            )));
        }
        let mut text = vec![0u8; len as usize];
        if read_full(&mut input, &mut text)? != text.len() {
            return Err(TrajectoryError::Header(
                "file ends inside the header".into(),
            ));
        }
        let header: Header =
            serde_json::from_slice(&text).map_err(|e| TrajectoryError::Header(e.to_string()))?;
        if header.version != FORMAT_VERSION {
            return Err(TrajectoryError::Version(header.version));
        }
        Ok(Self {
            input,
            header,
            truncated: false,
            buf: Vec::new(),
        })
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// True when the log ended inside a frame (the writer was stopped mid-write).
    pub fn truncated(&self) -> bool {
        self.truncated
    }

    /// Reads the next frame into `frame`; false at the end of the log.
    pub fn next_frame(&mut self, frame: &mut Frame) -> Result<bool, TrajectoryError> {
        let mut head = [0u8; FRAME_HEAD_BYTES];
        match read_full(&mut self.input, &mut head)? {
            0 => return Ok(false),
            n if n < head.len() => {
                self.truncated = true;
                return Ok(false);
            }
            _ => {}
        }
        let u32_at = |b: &[u8], i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        let f32_at = |b: &[u8], i: usize| f32::from_bits(u32_at(b, i));
        let n_open = u16::from_le_bytes([head[8], head[9]]) as usize;
        let n_events = u16::from_le_bytes([head[10], head[11]]) as usize;
        let n = self.header.robots;
        let body = n * ROBOT_BYTES + n_open * 4 + n_events * EVENT_BYTES;
        self.buf.resize(body, 0);
        if read_full(&mut self.input, &mut self.buf)? != body {
            self.truncated = true;
            return Ok(false);
        }
        frame.tick = u32_at(&head, 0);
        frame.delivered = u32_at(&head, 4);
        let b = &self.buf;
        frame.robots.clear();
        frame.robots.extend((0..n).map(|i| {
            let o = i * ROBOT_BYTES;
            RobotRecord {
                position: [f32_at(b, o), f32_at(b, o + 4)],
                velocity: [f32_at(b, o + 8), f32_at(b, o + 12)],
                task: u32_at(b, o + 16),
                claim: u32_at(b, o + 20),
                status: b[o + 24],
            }
        }));
        let o = n * ROBOT_BYTES;
        frame.open.clear();
        frame.open.extend((0..n_open).map(|i| u32_at(b, o + 4 * i)));
        let o = o + n_open * 4;
        frame.events.clear();
        for i in 0..n_events {
            let e = o + i * EVENT_BYTES;
            let kind = EventKind::from_u8(b[e]).ok_or(TrajectoryError::BadEvent(b[e]))?;
            frame.events.push(Event {
                tick: u32_at(b, e + 1),
                kind,
                a: u32_at(b, e + 5),
                b: u32_at(b, e + 9),
            });
        }
        Ok(true)
    }
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// A position as `Vec2` (convenience for readers).
pub fn position(r: &RobotRecord) -> Vec2 {
    Vec2::from(r.position)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::GridMap;
    use crate::scenario::{Generator, Scenario, ScenarioFile};
    use ipc_schema::{AgentState, SCHEMA_VERSION};

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dcmrta-traj-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn world(robots: usize) -> World {
        let mut f = ScenarioFile {
            name: "unit".into(),
            ..ScenarioFile::default()
        };
        f.robots.count = robots;
        f.tasks.count = 5;
        f.tasks.window = 3;
        f.tasks.generator = Generator::Uniform;
        let map = GridMap::from_rows(
            &[
                "..........",
                "..........",
                "....@@....",
                "..........",
                "..........",
            ],
            1.0,
        )
        .unwrap();
        let s = Scenario::from_parts(f, map).unwrap();
        let mut w = World::new(&s).unwrap();
        for id in 0..robots as u32 {
            w.join(id, 0).unwrap();
        }
        w
    }

    /// Answers every active robot with the velocity `v(id, position)`.
    fn step_with(w: &mut World, v: impl Fn(u32, Vec2) -> Vec2) {
        let answers: Vec<AgentState> = w
            .robots()
            .iter()
            .enumerate()
            .filter(|(_, r)| r.status.is_active())
            .map(|(id, r)| AgentState {
                schema_version: SCHEMA_VERSION,
                robot_id: id as u32,
                tick: w.tick(),
                status: BodyStatus::Idle as u8,
                cmd_velocity: v(id as u32, r.position).into(),
                ..AgentState::default()
            })
            .collect();
        for a in &answers {
            w.receive(a);
        }
        w.step();
    }

    fn read_all(path: &Path) -> (Header, Vec<Frame>, bool) {
        let mut r = TrajectoryReader::open(path).unwrap();
        let mut frames = Vec::new();
        let mut f = Frame::default();
        while r.next_frame(&mut f).unwrap() {
            frames.push(f.clone());
        }
        (r.header().clone(), frames, r.truncated())
    }

    #[test]
    fn round_trip_with_collision_and_failure_events() {
        let dir = scratch("roundtrip");
        let path = dir.join(FILE_NAME);
        let mut w = world(2);
        let mut log = TrajectoryWriter::create(&path, &w, "sim", 1).unwrap();
        // Drive the two robots into each other.
        let mut ticks_to_collision = None;
        for k in 0..200 {
            let p: Vec<Vec2> = w.robots().iter().map(|r| r.position).collect();
            step_with(&mut w, |id, pos| {
                let other = p[1 - id as usize];
                (other - pos).normalize_or_zero() * 0.5
            });
            log.record(&w).unwrap();
            if w.metrics().collisions_agent_agent > 0 {
                ticks_to_collision = Some(k + 1);
                break;
            }
        }
        let collided_at = ticks_to_collision.expect("robots never met") as u32;
        w.fail(1);
        step_with(&mut w, |_, _| Vec2::ZERO);
        log.record(&w).unwrap();
        let frames_written = log.finish(&w).unwrap();

        let (h, frames, truncated) = read_all(&path);
        assert!(!truncated);
        assert_eq!(frames.len() as u64, frames_written);
        assert_eq!(h.robots, 2);
        assert_eq!(h.map.rows[2], "....@@....");
        assert_eq!(h.tasks.len(), 5);
        assert_eq!(frames[0].tick, 0);
        assert_eq!(frames.last().unwrap().tick as u64, w.tick());
        // Every tick is a frame at stride 1; positions are the referee's, bit for bit.
        for (k, f) in frames.iter().enumerate() {
            assert_eq!(f.tick, k as u32);
        }
        let last = frames.last().unwrap();
        for (rec, slot) in last.robots.iter().zip(w.robots()) {
            assert_eq!(position(rec), slot.position);
            assert_eq!(rec.status, slot.status as u8);
        }
        assert_eq!(last.open, w.book().open());
        let all: Vec<Event> = frames.iter().flat_map(|f| f.events.clone()).collect();
        let walls = all.iter().filter(|e| e.kind == EventKind::AgentObstacle);
        assert_eq!(walls.count() as u64, w.metrics().collisions_agent_obstacle);
        let events: Vec<Event> = all
            .into_iter()
            .filter(|e| e.kind != EventKind::AgentObstacle)
            .collect();
        assert_eq!(
            events,
            vec![
                Event {
                    tick: collided_at,
                    kind: EventKind::AgentAgent,
                    a: 0,
                    b: 1
                },
                Event {
                    tick: collided_at + 1,
                    kind: EventKind::Failed,
                    a: 1,
                    b: NO_ROBOT
                },
            ]
        );
    }

    #[test]
    fn one_event_per_contact_episode_and_wall_contacts() {
        let dir = scratch("episodes");
        let path = dir.join(FILE_NAME);
        let mut w = world(1);
        let mut log = TrajectoryWriter::create(&path, &w, "sim", 3).unwrap();
        // Push the robot into the top map border for a while, then away, then back.
        for k in 0..60 {
            let vy = if (20..30).contains(&k) { 1.0 } else { -1.0 };
            step_with(&mut w, |_, _| Vec2::new(0.0, vy));
            log.record(&w).unwrap();
        }
        log.finish(&w).unwrap();
        let (h, frames, _) = read_all(&path);
        assert_eq!(h.stride, 3);
        assert!(
            frames
                .iter()
                .all(|f| f.tick % 3 == 0 || f.tick as u64 == w.tick())
        );
        let walls = frames
            .iter()
            .flat_map(|f| &f.events)
            .filter(|e| e.kind == EventKind::AgentObstacle)
            .count() as u64;
        assert!(walls >= 1);
        assert_eq!(walls, w.metrics().collisions_agent_obstacle);
    }

    #[test]
    fn truncated_log_reads_to_its_last_whole_frame() {
        let dir = scratch("truncated");
        let path = dir.join(FILE_NAME);
        let mut w = world(3);
        let mut log = TrajectoryWriter::create(&path, &w, "sim", 1).unwrap();
        for _ in 0..5 {
            step_with(&mut w, |_, _| Vec2::new(0.1, 0.0));
            log.record(&w).unwrap();
        }
        log.finish(&w).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 7]).unwrap();
        let (_, frames, truncated) = read_all(&path);
        assert!(truncated);
        assert_eq!(frames.len(), 5);
        std::fs::write(&path, b"not a log").unwrap();
        assert!(matches!(
            TrajectoryReader::open(&path),
            Err(TrajectoryError::NotATrajectory)
        ));
    }

    #[test]
    fn default_stride_bounds_the_records_per_tick() {
        assert_eq!(default_stride(0), 1);
        assert_eq!(default_stride(1), 1);
        assert_eq!(default_stride(256), 1);
        assert_eq!(default_stride(257), 2);
        assert_eq!(default_stride(1024), 4);
    }

    #[test]
    fn recorder_warns_and_goes_on_when_the_folder_is_unusable() {
        let dir = scratch("unusable");
        let blocker = dir.join("file");
        std::fs::write(&blocker, b"x").unwrap();
        let mut w = world(1);
        let mut rec = Recorder::open(Some(&blocker.join("sub")), &w, "sim");
        step_with(&mut w, |_, _| Vec2::ZERO);
        rec.record(&w);
        rec.finish(&w);
    }
}
