//! The referee: the one simulation loop of DC-MRTA, written once and used by both hosts (the
//! multi-process `world` and the in-process `sim`).
//!
//! Each tick: agents' answers are [`World::receive`]d and validated (bad input becomes a typed
//! [`Violation`], repaired, never a panic) → [`World::step`] books claims with the shared rule,
//! integrates the commanded velocities, detects contacts, advances tasks (pickup, delivery),
//! refills the open window and records metrics → [`World::write_snapshot`] publishes the result.
//! Intent (the commanded velocity) and outcome (the integrated one) are kept apart.

use glam::Vec2;
use ipc_schema::{AgentState, BodyStatus, MAX_ROBOTS, NO_TASK, SCHEMA_VERSION};
use rand::seq::SliceRandom;

use allocator::claims::competes;
use allocator::{Claim, resolve};

use crate::contacts::{ContactReport, ContactTracker, Disc};
use crate::metrics::{Metrics, TaskFigures, Violation};
use crate::tasks::{TaskBook, TaskPhase};
use scenario::map::Cell;
use scenario::task_stream::generate;
use scenario::{DeadBody, Scenario};

/// RNG stream of spawn points (see [`scenario::rng::rng_for`]).
pub const SPAWN_STREAM: u64 = 2;

/// Relative tolerance on the max speed before a command counts as over speed.
const SPEED_TOLERANCE: f32 = 1e-4;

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
    /// Booked task, or [`NO_TASK`].
    pub task: u32,
    /// The robot's current claim `(task, claim)` with the tick the world first saw it.
    pub claim: Option<(u32, Claim)>,
    /// The robot's relayed time-until-free estimate; seconds.
    pub busy_s: f32,
    /// Registered process id (0: none, e.g. in-process robots).
    pub pid: u32,
    /// The process id it had when it failed (0: none): that process's last messages, still
    /// queued when its death was noticed, are dropped as stale, not counted as violations.
    pub dead_pid: u32,
    /// Where it entered the world.
    pub spawn: Vec2,
}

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

/// The map cannot hold the requested number of robots at distinct spawn points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NoRoom {
    /// `robots.count`.
    pub requested: usize,
    /// Spawn points found.
    pub available: usize,
}

impl std::fmt::Display for NoRoom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "key `robots.count`: the map has room for {} robots at distinct spawn points, {} requested",
            self.available, self.requested
        )
    }
}

impl std::error::Error for NoRoom {}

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
                pid: 0,
                dead_pid: 0,
                spawn: p,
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

    /// Advances the episode by one tick using the answers received.
    pub fn step(&mut self) {
        let f = &self.scenario.file;
        let dt = f.sim.dt_s;
        let max_speed = f.robots.max_speed_mps;
        let tick = self.tick;

        // 1. Validate and take commands and claims.
        for id in 0..self.robots.len() {
            let slot = &mut self.robots[id];
            if !slot.status.is_active() {
                continue;
            }
            let Some(msg) = self.answers[id].take() else {
                // Soft deadline: keep the last command.
                self.metrics.deadline_misses += 1;
                continue;
            };
            if BodyStatus::from_u8(msg.status).is_none() {
                self.metrics.violation(Violation::BadStatus);
            }
            let v = Vec2::from(msg.cmd_velocity);
            slot.command = if !v.is_finite() {
                self.metrics.violation(Violation::NonFiniteVelocity);
                Vec2::ZERO
            } else if v.length() > max_speed * (1.0 + SPEED_TOLERANCE) {
                self.metrics.violation(Violation::OverSpeed);
                v.clamp_length_max(max_speed)
            } else {
                v
            };
            slot.busy_s = if msg.busy_s.is_finite() && msg.busy_s >= 0.0 {
                msg.busy_s
            } else {
                0.0
            };
            if msg.decision_us > 0 {
                self.metrics.decision_us_sum += msg.decision_us as u64;
                self.metrics.decisions += 1;
            }
            // Claims: the world records the tick it first saw a claim (an agent cannot backdate).
            let claim_task = msg.claim_task;
            if claim_task == NO_TASK {
                slot.claim = None;
            } else if claim_task == slot.task || self.book.open().binary_search(&claim_task).is_ok()
            {
                let first_tick = match slot.claim {
                    Some((t, c)) if t == claim_task => c.tick,
                    _ => tick,
                };
                slot.claim = Some((
                    claim_task,
                    Claim {
                        robot: id as u32,
                        tick: first_tick,
                        eta_s: msg.claim_eta_s,
                    },
                ));
            } else {
                self.metrics.violation(Violation::BadClaim);
                slot.claim = None;
            }
            // A booked robot that no longer claims its task releases it.
            if slot.task != NO_TASK && slot.claim.map(|(t, _)| t) != Some(slot.task) {
                let released = std::mem::replace(&mut slot.task, NO_TASK);
                slot.status = BodyStatus::Idle;
                self.book.reopen(released);
                self.metrics.tasks_reopened += 1;
            }
        }

        // 2. Book open tasks with the shared claim rule (an open task has no holder, so the
        // claims that compete are free robots').
        let open: Vec<u32> = self.book.open().to_vec();
        for task in open {
            let winner = resolve(self.robots.iter().filter_map(|r| match r.claim {
                Some((t, c)) if competes(task, t, r.task, r.status.is_active()) => Some(c),
                _ => None,
            }));
            if let Some(w) = winner {
                let claim_s = w.tick as f64 * dt as f64;
                if self.book.book(task, w.robot, claim_s) {
                    let slot = &mut self.robots[w.robot as usize];
                    slot.task = task;
                    slot.status = BodyStatus::ToPickup;
                }
            }
        }

        // 3. Integrate.
        for slot in &mut self.robots {
            if slot.status.is_active() {
                slot.velocity = slot.command;
                slot.position += slot.velocity * dt;
            } else {
                slot.velocity = Vec2::ZERO;
            }
        }

        // 4. Contacts.
        let keep_dead = f.failure.dead_body == DeadBody::Obstacle;
        let discs: Vec<Disc> = self
            .robots
            .iter()
            .enumerate()
            .filter(|(_, r)| r.status.is_active() || (keep_dead && r.status == BodyStatus::Failed))
            .map(|(id, r)| Disc {
                id: id as u32,
                center: r.position,
                radius: r.radius,
            })
            .collect();
        let report = self.contacts.check(&discs, &self.scenario.map);
        self.metrics.collisions_agent_agent += report.new_agent_agent() as u64;
        self.metrics.collisions_agent_obstacle += report.new_agent_obstacle() as u64;
        self.metrics.min_separation_m = self.metrics.min_separation_m.min(report.min_separation_m);
        self.metrics.max_obstacle_penetration_m = self
            .metrics
            .max_obstacle_penetration_m
            .max(report.max_obstacle_penetration_m);
        self.last_contacts = report;

        // 5. Tasks: pickups and deliveries at the new positions.
        self.tick += 1;
        let now = self.time_s();
        let tol_sq = f.tasks.arrival_tolerance_m.powi(2);
        for slot in &mut self.robots {
            if slot.task == NO_TASK || !slot.status.is_active() {
                continue;
            }
            let Some(rec) = self.book.get(slot.task) else {
                continue;
            };
            match rec.phase {
                TaskPhase::Booked if slot.position.distance_squared(rec.spec.origin) <= tol_sq => {
                    self.book.pick_up(slot.task, now);
                    slot.status = BodyStatus::ToDelivery;
                }
                TaskPhase::Carried
                    if slot.position.distance_squared(rec.spec.destination) <= tol_sq =>
                {
                    self.book.deliver(slot.task, now);
                    slot.task = NO_TASK;
                    slot.claim = None;
                    slot.status = BodyStatus::Idle;
                }
                _ => {}
            }
        }
        self.book.refill(now);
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

    fn free_spawn_for(&self, id: u32) -> Vec2 {
        let map = &self.scenario.map;
        let Some(slot) = self.robots.get(id as usize) else {
            return Vec2::ZERO;
        };
        let clear = |p: Vec2| {
            self.robots.iter().enumerate().all(|(j, r)| {
                j == id as usize
                    || !(r.status.is_active() || r.status == BodyStatus::Failed)
                    || r.position.distance(p) >= r.radius + slot.radius + 0.05
            })
        };
        if clear(slot.spawn) {
            return slot.spawn;
        }
        self.reachable
            .iter()
            .map(|&c| map.cell_center(c))
            .filter(|&p| clear(p))
            .min_by(|a, b| {
                a.distance_squared(slot.spawn)
                    .total_cmp(&b.distance_squared(slot.spawn))
            })
            .unwrap_or(slot.spawn)
    }
}

/// `count` distinct spawn points on reachable cell centres, at least a diameter (+5 cm) apart,
/// drawn from the scenario's seed; or the centres of the `robots.scen` start cells, as given.
fn spawn_points(scenario: &Scenario, reachable: &[Cell]) -> Vec<Vec2> {
    let f = &scenario.file;
    let n = f.robots.count.min(MAX_ROBOTS);
    if let Some(starts) = &scenario.starts {
        return starts
            .iter()
            .take(n)
            .map(|&c| scenario.map.cell_center(c))
            .collect();
    }
    let mut cells = reachable.to_vec();
    let mut rng = scenario::rng::rng_for(f.seed, SPAWN_STREAM);
    cells.shuffle(&mut rng);
    let min_d = 2.0 * f.robots.radius_m + 0.05;
    let mut out: Vec<Vec2> = Vec::with_capacity(n);
    for c in cells {
        if out.len() == n {
            break;
        }
        let p = scenario.map.cell_center(c);
        if out.iter().all(|q| q.distance(p) >= min_d) {
            out.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::map::GridMap;
    use scenario::{Generator, Scenario, ScenarioFile};

    fn world_of_two() -> World {
        let mut f = ScenarioFile {
            name: "unit".into(),
            ..ScenarioFile::default()
        };
        f.robots.count = 2;
        f.tasks.count = 4;
        f.tasks.window = 2;
        f.tasks.generator = Generator::Uniform;
        let map = GridMap::from_rows(&["......", "......", "......"], 1.0).unwrap();
        let s = Scenario::from_parts(f, map).unwrap();
        let mut w = World::new(&s).unwrap();
        w.join(0, 4000).unwrap();
        w.join(1, 4001).unwrap();
        w
    }

    fn answer(id: u32, pid: u32, tick: u64) -> AgentState {
        AgentState {
            robot_id: id,
            pid,
            tick,
            status: BodyStatus::Idle as u8,
            ..AgentState::default()
        }
    }

    #[test]
    fn a_dead_process_last_word_is_stale_but_a_stranger_is_a_violation() {
        let mut w = world_of_two();
        w.fail(1);
        let tick = w.tick();
        // Queued by robot 1's process just before it died: dropped quietly.
        assert_eq!(w.receive(&answer(1, 4001, tick)), Receipt::Stale);
        assert_eq!(w.metrics().violations_total(), 0);
        // The same failed robot spoken for by another process: counted.
        assert_eq!(
            w.receive(&answer(1, 4999, tick)),
            Receipt::Rejected(Violation::UnknownRobot)
        );
        assert_eq!(w.metrics().violations_total(), 1);
        // The live robot is unaffected.
        assert_eq!(w.receive(&answer(0, 4000, tick)), Receipt::Accepted);
    }
}
