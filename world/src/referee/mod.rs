//! The referee: the one simulation loop of DC-MRTA, written once and used by both hosts (the
//! multi-process `world` and the in-process `sim`).
//!
//! Each tick: agents' answers are [`World::receive`]d and validated (bad input becomes a typed
//! [`Violation`], repaired, never a panic) → [`World::step`] books claims with the shared rule,
//! integrates the commanded velocities, detects contacts, advances tasks (pickup, delivery),
//! refills the open window and records metrics → [`World::write_snapshot`] publishes the result.
//! Intent (the commanded velocity) and outcome (the integrated one) are kept apart.

mod delays;
mod slot;
mod spawn;
mod step;
#[cfg(test)]
mod tests;

pub use delays::{DELAY_STREAM, Delays};
pub use slot::{GridIntent, RobotSlot};
pub use spawn::{NoRoom, SPAWN_STREAM};

use glam::Vec2;
use ipc_schema::{AgentState, BodyStatus, NO_TASK, SCHEMA_VERSION};

use crate::contacts::{ContactReport, ContactTracker};
use crate::metrics::{Metrics, TaskFigures, Violation};
use crate::tasks::TaskBook;
use scenario::map::Cell;
use scenario::task_stream::generate;
use scenario::{DeadBody, Scenario};

use spawn::spawn_points;

/// How an answer was taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Receipt {
    /// Stored as this tick's answer (possibly repaired; see the metrics).
    Accepted,
    /// An answer to an earlier tick, arrived late; ignored (counted as a deadline miss already).
    Stale,
    /// A second answer for the same tick; ignored.
    Duplicate,
    /// A hello (status `Waiting`) from a robot that is already admitted; ignored.
    Hello,
    /// Rejected whole.
    Rejected(Violation),
}

/// Why the episode is over, or that it is not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Ticks go on.
    Running,
    /// Every task delivered.
    Completed,
    /// `sim.max_time_s` reached first.
    TimedOut,
    /// No live robot remains while tasks do.
    NoRobots,
}

impl Outcome {
    /// Name used in result files.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Running => "running",
            Outcome::Completed => "completed",
            Outcome::TimedOut => "timed_out",
            Outcome::NoRobots => "no_robots",
        }
    }
}

/// Why a robot could not join.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JoinError {
    /// The id is outside the scenario's robots.
    UnknownRobot,
    /// A live process already drives this robot.
    AlreadyAlive,
}

/// The state of one episode.
#[derive(Clone, Debug)]
pub struct World {
    scenario: Scenario,
    /// [`Scenario::digest`], computed once.
    digest: u64,
    robots: Vec<RobotSlot>,
    answers: Vec<Option<AgentState>>,
    book: TaskBook,
    contacts: ContactTracker,
    metrics: Metrics,
    last_contacts: ContactReport,
    reachable: Vec<Cell>,
    tick: u64,
    /// Robots pausing on their own (`[delays]`); `None` when off.
    delays: Option<Delays>,
}

impl World {
    /// A new episode of `scenario`: spawn points and the whole task stream drawn from its seed.
    /// Fails when the map has no room for the requested robots.
    pub fn new(scenario: &Scenario) -> Result<Self, NoRoom> {
        let f = &scenario.file;
        let map = &scenario.map;
        let reachable = map.largest_component();
        let spawns = spawn_points(scenario, &reachable);
        if spawns.len() < f.robots.count {
            return Err(NoRoom {
                requested: f.robots.count,
                available: spawns.len(),
            });
        }
        let robots = spawns
            .iter()
            .map(|&p| RobotSlot {
                status: BodyStatus::Waiting,
                position: p,
                velocity: Vec2::ZERO,
                command: Vec2::ZERO,
                radius: f.robots.radius_m,
                task: NO_TASK,
                claim: None,
                busy_s: 0.0,
                intent: GridIntent::default(),
                stale: false,
                silent_s: 0.0,
                pid: 0,
                dead_pid: 0,
                spawn: p,
                stall_s: 0.0,
                pause_s: 0.0,
            })
            .collect::<Vec<_>>();
        let specs = match &scenario.task_list {
            Some(list) => list.iter().take(f.tasks.count).copied().collect(),
            None => generate(map, &reachable, &f.tasks, f.seed),
        };
        let mut book = TaskBook::new(specs, f.tasks.window);
        book.refill(0.0);
        Ok(Self {
            scenario: scenario.clone(),
            digest: scenario.digest(),
            answers: vec![None; robots.len()],
            robots,
            book,
            contacts: ContactTracker::default(),
            metrics: Metrics::default(),
            last_contacts: ContactReport::default(),
            reachable,
            tick: 0,
            delays: Delays::new(&f.delays, f.seed, f.sim.dt_s),
        })
    }

    /// The scenario this episode runs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The digest of the episode's scenario ([`Scenario::digest`]), which every agent's hello
    /// must carry.
    pub fn scenario_digest(&self) -> u64 {
        self.digest
    }

    /// The current tick k (the snapshot being answered).
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated time of the current tick; seconds.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.scenario.file.sim.dt_s as f64
    }

    /// All robots by id.
    pub fn robots(&self) -> &[RobotSlot] {
        &self.robots
    }

    /// The task book.
    pub fn book(&self) -> &TaskBook {
        &self.book
    }

    /// Counters so far.
    pub fn metrics(&self) -> &Metrics {
        &self.metrics
    }

    /// Task figures so far.
    pub fn task_figures(&self) -> TaskFigures {
        TaskFigures::of(&self.book, self.time_s())
    }

    /// The contact check of the last tick.
    pub fn last_contacts(&self) -> &ContactReport {
        &self.last_contacts
    }

    /// Number of robots whose process is alive and admitted.
    pub fn active_count(&self) -> usize {
        self.robots.iter().filter(|r| r.status.is_active()).count()
    }

    /// Admits robot `id`, driven by process `pid` (0 for in-process robots). A robot that failed
    /// before re-enters at its spawn point, or the nearest free reachable cell to it.
    pub fn join(&mut self, id: u32, pid: u32) -> Result<(), JoinError> {
        let free_spot = self.free_spawn_for(id);
        let slot = self
            .robots
            .get_mut(id as usize)
            .ok_or(JoinError::UnknownRobot)?;
        match slot.status {
            s if s.is_active() => return Err(JoinError::AlreadyAlive),
            BodyStatus::Waiting => {}
            _ => {
                slot.position = free_spot;
                slot.velocity = Vec2::ZERO;
            }
        }
        slot.status = BodyStatus::Idle;
        slot.pid = pid;
        slot.command = Vec2::ZERO;
        slot.task = NO_TASK;
        slot.claim = None;
        Ok(())
    }

    /// Takes one agent's answer for the current tick, validating everything in it.
    pub fn receive(&mut self, msg: &AgentState) -> Receipt {
        if msg.schema_version != SCHEMA_VERSION {
            self.metrics.violation(Violation::SchemaVersion);
            return Receipt::Rejected(Violation::SchemaVersion);
        }
        let Some(slot) = self.robots.get(msg.robot_id as usize) else {
            self.metrics.violation(Violation::UnknownRobot);
            return Receipt::Rejected(Violation::UnknownRobot);
        };
        if slot.status == BodyStatus::Failed && msg.pid != 0 && msg.pid == slot.dead_pid {
            // Sent by the robot's process just before it died.
            return Receipt::Stale;
        }
        if !slot.status.is_active() {
            self.metrics.violation(Violation::UnknownRobot);
            return Receipt::Rejected(Violation::UnknownRobot);
        }
        if slot.pid != 0 && msg.pid != slot.pid {
            self.metrics.violation(Violation::ForeignSender);
            return Receipt::Rejected(Violation::ForeignSender);
        }
        if msg.status == BodyStatus::Waiting as u8 {
            return Receipt::Hello;
        }
        if msg.tick < self.tick {
            return Receipt::Stale;
        }
        if msg.tick > self.tick {
            self.metrics.violation(Violation::WrongTick);
            return Receipt::Rejected(Violation::WrongTick);
        }
        let answer = &mut self.answers[msg.robot_id as usize];
        if answer.is_some() {
            return Receipt::Duplicate;
        }
        *answer = Some(*msg);
        Receipt::Accepted
    }

    /// Records a violation found by the host (e.g. a message from a foreign publisher).
    pub fn record_violation(&mut self, v: Violation) {
        self.metrics.violation(v);
    }

    /// Counts `k` realtime ticks skipped after a stall (`metrics.ticks_skipped`); the
    /// simulation itself does not advance for them.
    pub fn skip_ticks(&mut self, k: u64) {
        self.metrics.ticks_skipped += k;
    }

    /// Marks robot `id` failed (its process died): its task is re-opened and its body stays as an
    /// obstacle or is removed, as the scenario says. Failing a robot twice is a no-op.
    pub fn fail(&mut self, id: u32) {
        let Some(slot) = self.robots.get_mut(id as usize) else {
            return;
        };
        if !slot.status.is_active() {
            return;
        }
        slot.status = BodyStatus::Failed;
        slot.velocity = Vec2::ZERO;
        slot.command = Vec2::ZERO;
        slot.claim = None;
        slot.dead_pid = slot.pid;
        slot.pid = 0;
        let task = std::mem::replace(&mut slot.task, NO_TASK);
        self.answers[id as usize] = None;
        self.metrics.robots_failed += 1;
        if task != NO_TASK {
            self.book.reopen(task);
            self.metrics.tasks_reopened += 1;
        }
        if self.scenario.file.failure.dead_body == DeadBody::Remove {
            self.contacts.forget(id);
        }
    }

    /// Robots that are active but have not answered the current tick yet.
    pub fn missing_answers(&self) -> usize {
        self.robots
            .iter()
            .zip(&self.answers)
            .filter(|(r, a)| r.status.is_active() && a.is_none())
            .count()
    }

    /// Whether the episode is over.
    pub fn outcome(&self) -> Outcome {
        if self.book.all_delivered() {
            Outcome::Completed
        } else if self.time_s() >= self.scenario.file.sim.max_time_s {
            Outcome::TimedOut
        } else if self.active_count() == 0
            && !self.robots.iter().any(|r| r.status == BodyStatus::Waiting)
        {
            Outcome::NoRobots
        } else {
            Outcome::Running
        }
    }
}
