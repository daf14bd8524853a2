//! The [`TrajectoryWriter`]: the header of a world, frames every stride, and the events of every
//! tick (status changes seen here, collisions as the referee's contact check reported them).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use ipc_schema::{BodyStatus, NO_ROBOT, NO_TASK};

use super::format::{
    Event, EventKind, FORMAT_VERSION, FRAME_HEAD_BYTES, FrameHead, Header, MAGIC, MapInfo,
    ROBOT_BYTES, RobotRecord,
};
use crate::referee::World;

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
    /// The tick whose contact report is booked already (its collisions are in `pending` or
    /// written).
    contacts_tick: u64,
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
        let mut w = Self {
            out,
            buf: Vec::with_capacity(FRAME_HEAD_BYTES + world.robots().len() * ROBOT_BYTES),
            stride,
            last_frame_tick: world.tick(),
            pending: Vec::new(),
            status: world.robots().iter().map(|r| r.status).collect(),
            contacts_tick: world.tick(),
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
        FrameHead {
            tick: world.tick() as u32,
            delivered: world.book().delivered() as u32,
            n_open: open.len().min(u16::MAX as usize) as u16,
            n_events: self.pending.len().min(u16::MAX as usize) as u16,
        }
        .encode(b);
        for r in world.robots() {
            RobotRecord {
                position: r.position.into(),
                velocity: r.velocity.into(),
                task: r.task,
                claim: r.claim.map_or(NO_TASK, |(t, _)| t),
                status: r.status as u8,
            }
            .encode(b);
        }
        for &t in open.iter().take(u16::MAX as usize) {
            b.extend_from_slice(&t.to_le_bytes());
        }
        for e in self.pending.drain(..).take(u16::MAX as usize) {
            e.encode(b);
        }
        self.out.write_all(b)?;
        self.last_frame_tick = world.tick();
        self.frames += 1;
        Ok(())
    }

    /// Status changes against the last call; collisions are the episodes that the referee's
    /// contact check of the last step began, taken once per tick.
    fn detect_events(&mut self, world: &World) {
        let tick = world.tick() as u32;
        for (id, r) in world.robots().iter().enumerate() {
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
        if world.tick() == self.contacts_tick {
            return;
        }
        self.contacts_tick = world.tick();
        let contacts = world.last_contacts();
        let pairs = contacts.new_pairs.iter().map(|&(a, b)| Event {
            tick,
            kind: EventKind::AgentAgent,
            a,
            b,
        });
        let walls = contacts.new_walls.iter().map(|&a| Event {
            tick,
            kind: EventKind::AgentObstacle,
            a,
            b: NO_ROBOT,
        });
        self.pending.extend(pairs.chain(walls));
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::super::FILE_NAME;
    use super::super::format::position;
    use super::super::test_support::{read_all, scratch, step_with, world};
    use super::*;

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
    fn finish_after_record_does_not_repeat_the_last_ticks_collisions() {
        let dir = scratch("finish");
        let path = dir.join(FILE_NAME);
        let mut w = world(1);
        let mut log = TrajectoryWriter::create(&path, &w, "sim", 1).unwrap();
        while w.metrics().collisions_agent_obstacle == 0 {
            step_with(&mut w, |_, _| Vec2::new(0.0, -1.0));
            log.record(&w).unwrap();
            assert!(w.tick() < 200, "the robot never reached the border");
        }
        log.finish(&w).unwrap();
        let (_, frames, _) = read_all(&path);
        let events: Vec<&Event> = frames.iter().flat_map(|f| &f.events).collect();
        assert_eq!(events.len(), 1, "{events:?}");
        assert_eq!(events[0].kind, EventKind::AgentObstacle);
    }
}
