//! Deciding beside the tick ([`Beside`]): in a realtime agent process the robot's decisions run
//! in a thread of their own, at the lowest normal CPU priority (nice 19), and the tick's answer
//! never waits for the policy.
//!
//! A decision of the learned policy over the largest window (64 tasks, 1000 robots) takes about
//! a millisecond of CPU on a warm core, 2.5 ms in an agent among a thousand; at the start of a
//! run every robot is idle and decides at once, and a robot that lost its claim decides again
//! the next tick. In the tick, a thousand such decisions on two cores made every answer late
//! for seconds, and a late answer is a robot driving on its last command. Beside the tick, a
//! robot whose decision has not come back answers as an idle robot (it stands, or makes way)
//! and claims on the first tick after the decision is in; every tick answered while one runs
//! is counted ([`BesideStats::ticks_waited`]). Waiting for it in the tick, up to 10 ms (as
//! until this revision), made 1000 agents' answers later, not the claims sooner
//! ([`DECISION_WAIT`], docs/performance.md).
//!
//! The decision was made on an earlier snapshot: its task may be gone or claimed meanwhile, so
//! a job comes back only if its task is still open and no robot claimed it earlier; otherwise it
//! is dropped (counted) and the robot decides again on the snapshot it has now. Its claim is
//! made on the tick it is sent (the world records the tick it first sees a claim anyway).
//!
//! Lockstep runs and `sim` decide in the tick: their results are a function of the scenario and
//! the seed, never of a thread's timing.

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use glam::Vec2;
use ipc_schema::{SnapshotBuffer, WorldSnapshot};

use super::decision::Decider;
use super::tasks::{Job, claimed_before};

/// How long an agent's tick waits for a decision it started: not at all. With 1000 agents in
/// real time on two cores, `attention`, 60 s: 1.17 % and 1.30 % of agent-ticks late without the
/// wait, 1.96 % and 1.57–2.57 % with up to 10 ms, 2.48 % with 1 ms; `nearest` 0.46 % without,
/// 0.37 % with 10 ms (docs/performance.md).
pub const DECISION_WAIT: Duration = Duration::ZERO;

/// What deciding beside the tick did, for the agent's log.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BesideStats {
    /// Decisions made.
    pub decisions: u64,
    /// Ticks answered while a decision was still running.
    pub ticks_waited: u64,
    /// Jobs dropped because their task had left the window or was claimed earlier meanwhile.
    pub stale: u64,
    /// Wall time of the decisions in their thread, summed (waiting for a CPU included);
    /// microseconds.
    pub decision_us: u64,
    /// CPU time of the decisions in their thread, summed; microseconds.
    pub decision_cpu_us: u64,
}

struct Request {
    snap: SnapshotBuffer,
    pos: Vec2,
}

struct Reply {
    job: Option<Job>,
    snap: SnapshotBuffer,
    took: Duration,
    cpu: Duration,
}

/// The calling thread's CPU time so far.
fn thread_cpu() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec for the call to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// A robot's decider running in its own thread.
pub(super) struct Beside {
    to_worker: Option<Sender<Request>>,
    from_worker: Receiver<Reply>,
    thread: Option<JoinHandle<()>>,
    /// A decision was sent and has not come back.
    pending: bool,
    /// The pending decision's answer is no longer wanted (the robot got busy meanwhile).
    unwanted: bool,
    /// A snapshot buffer to copy the next request into (it travels with each request).
    spare: Option<SnapshotBuffer>,
    budget: Duration,
    stats: BesideStats,
}

impl Beside {
    /// Moves `decider` into a new thread, which warms its policy up and then lowers its own
    /// priority; returns once the warm-up is done, so that a robot joins with a warm policy
    /// (warm-ups of the last agents to start ran into the first ticks and made half the fleet
    /// late there). A poll waits at most `budget` for the decision ([`DECISION_WAIT`] in an
    /// agent process).
    pub(super) fn start(mut decider: Decider, budget: Duration) -> std::io::Result<Self> {
        let (to_worker, requests) = channel::<Request>();
        let (replies, from_worker) = channel::<Reply>();
        let (warm, warmed) = channel::<()>();
        let thread = std::thread::Builder::new()
            .name("decide".into())
            .spawn(move || {
                decider.warm_up();
                lower_own_priority();
                let _ = warm.send(());
                for Request { snap, pos } in requests {
                    let (started, cpu) = (Instant::now(), thread_cpu());
                    let job = decider.decide(&snap.view(), pos);
                    let took = started.elapsed();
                    let cpu = thread_cpu().saturating_sub(cpu);
                    if replies
                        .send(Reply {
                            job,
                            snap,
                            took,
                            cpu,
                        })
                        .is_err()
                    {
                        return;
                    }
                }
            })?;
        // An error here is a warm-up that panicked: the thread is gone, and `poll` finds it so.
        let _ = warmed.recv();
        Ok(Self {
            to_worker: Some(to_worker),
            from_worker,
            thread: Some(thread),
            pending: false,
            unwanted: false,
            spare: None,
            budget,
            stats: BesideStats::default(),
        })
    }

    /// What deciding beside the tick did so far.
    pub(super) fn stats(&self) -> BesideStats {
        self.stats
    }

    /// The robot is not looking for a task this tick: an answer still to come is not wanted.
    pub(super) fn forget(&mut self) {
        if self.pending {
            self.unwanted = true;
        }
    }

    /// The job robot `me` at `pos` claims this tick, if a decision came back with one it can
    /// still claim; starts a decision on `snap` when none runs, and waits for it up to the
    /// budget.
    pub(super) fn poll(&mut self, snap: &WorldSnapshot, pos: Vec2, me: u32) -> Option<Job> {
        if !self.pending {
            self.send(snap, pos);
        }
        let reply = match self.from_worker.recv_timeout(self.budget) {
            Ok(r) => r,
            Err(RecvTimeoutError::Timeout) => {
                self.stats.ticks_waited += 1;
                return None;
            }
            // The thread is gone (its decider panicked): the robot cannot decide any more;
            // it stays idle, and its answers still come on time.
            Err(RecvTimeoutError::Disconnected) => {
                self.pending = false;
                return None;
            }
        };
        self.pending = false;
        self.spare = Some(reply.snap);
        self.stats.decisions += 1;
        self.stats.decision_us += reply.took.as_micros() as u64;
        self.stats.decision_cpu_us += reply.cpu.as_micros() as u64;
        let unwanted = std::mem::take(&mut self.unwanted);
        let job = reply.job?;
        if unwanted || !claimable(snap, job.task, me) {
            self.stats.stale += 1;
            // Decide again on what the robot sees now; the answer comes on a later tick.
            self.send(snap, pos);
            return None;
        }
        Some(Job {
            claim_tick: snap.tick,
            ..job
        })
    }

    fn send(&mut self, snap: &WorldSnapshot, pos: Vec2) {
        let mut buf = self.spare.take().unwrap_or_else(|| SnapshotBuffer::new(0));
        *buf.header = *snap.header();
        buf.bodies.clear();
        buf.bodies.extend_from_slice(snap.bodies());
        if let Some(tx) = &self.to_worker
            && tx.send(Request { snap: buf, pos }).is_ok()
        {
            self.pending = true;
        }
    }
}

impl Drop for Beside {
    fn drop(&mut self) {
        drop(self.to_worker.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Whether robot `me` can still claim `task` in `snap`: it is open and no other robot relays a
/// competing claim made before this tick (which would beat any claim made now).
fn claimable(snap: &WorldSnapshot, task: u32, me: u32) -> bool {
    snap.tasks().iter().any(|t| t.id == task)
        && !snap
            .bodies()
            .iter()
            .any(|b| claimed_before(b, me, snap.tick) == Some(task))
}

/// Gives the calling thread the lowest priority of the normal class (nice 19): the tick's
/// thread, and every other agent's, go first by a factor of about 70 in CPU share. Not
/// `SCHED_IDLE`, which until this revision ran the decisions: an idle-class thread runs only
/// when nothing else wants the CPU, so with a thousand agents on two cores one preempted while
/// it holds a lock its own tick needs (the allocator's, the address space's while it maps
/// memory) may hold it as long as the cores stay busy. That is the likely reason, not a
/// measured one; measured, one run each, 1000 agents, 60 s: 6 289 late agent-ticks at nice 19
/// against 10 027–10 896 at `SCHED_IDLE` (docs/performance.md).
fn lower_own_priority() {
    // SAFETY: the call only changes the calling thread's nice value.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t, 19);
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;

    use scenario::{Overrides, Scenario};

    use super::*;
    use crate::brain::NavContext;
    use crate::brain::decision::DecisionConfig;
    use crate::brain::fixtures::{idle_body, task};

    /// Robot 0 idle at `me` on tight_64 with tasks at `origins` (ids 5, 6, ...) in the window.
    fn world(nav: &NavContext, tick: u64, origins: &[Vec2]) -> SnapshotBuffer {
        let me = nav.grid.cell_center((2, 2));
        let mut snap = SnapshotBuffer::new(1);
        snap.header.tick = tick;
        snap.header.dt = 0.25;
        snap.header.n_bodies = 1;
        snap.bodies[0] = idle_body(0, me);
        snap.header.n_tasks = origins.len() as u32;
        for (i, o) in origins.iter().enumerate() {
            snap.header.tasks[i] = task(5 + i as u32, *o, me);
        }
        snap
    }

    fn setup() -> (Arc<NavContext>, Vec<Vec2>) {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/tight-10.toml");
        let s = Scenario::load(&file, &Overrides::default()).unwrap();
        let nav = Arc::new(NavContext::new(&s.map, s.file.robots.radius_m));
        let free: Vec<Vec2> = (0..nav.grid.height())
            .flat_map(|r| (0..nav.grid.width()).map(move |c| (c, r)))
            .filter(|&c| nav.grid.is_free(c))
            .map(|c| nav.grid.cell_center(c))
            .collect();
        let origins = vec![free[free.len() / 3], free[free.len() / 2]];
        (nav, origins)
    }

    fn decider(nav: &Arc<NavContext>) -> Decider {
        let cfg = DecisionConfig {
            id: 0,
            max_speed: 1.0,
            grid: false,
        };
        Decider::new(cfg, Arc::clone(nav), allocator::by_name("nearest").unwrap())
    }

    /// Polls, a millisecond apart (each poll waits up to the budget), until a decision comes
    /// back; watchdog 10 s.
    fn poll_until_back(b: &mut Beside, snap: &SnapshotBuffer, me: Vec2) -> Option<Job> {
        let until = Instant::now() + Duration::from_secs(10);
        while Instant::now() < until {
            let before = b.stats().decisions;
            let job = b.poll(&snap.view(), me, 0);
            if b.stats().decisions > before {
                return job;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        panic!("no decision came back in 10 s");
    }

    /// Polls, a millisecond apart, until a job comes back; `None` after 10 s.
    fn poll_until_job(b: &mut Beside, snap: &SnapshotBuffer, me: Vec2) -> Option<Job> {
        let until = Instant::now() + Duration::from_secs(10);
        while Instant::now() < until {
            if let Some(job) = b.poll(&snap.view(), me, 0) {
                return Some(job);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        None
    }

    #[test]
    fn a_poll_that_starts_a_decision_waits_for_it_within_the_budget() {
        let (nav, origins) = setup();
        let snap = world(&nav, 1, &origins);
        let me = Vec2::from(snap.bodies[0].position);
        let mut b = Beside::start(decider(&nav), Duration::from_secs(10)).unwrap();
        // The first poll starts a decision and waits for it: it comes back within the budget.
        assert!(b.poll(&snap.view(), me, 0).is_some());
        assert_eq!((b.stats().decisions, b.stats().ticks_waited), (1, 0));
    }

    #[test]
    fn a_decision_beside_the_tick_claims_what_one_in_the_tick_claims_on_the_tick_it_lands() {
        let (nav, origins) = setup();
        let snap = world(&nav, 7, &origins);
        let me = Vec2::from(snap.bodies[0].position);
        let here = decider(&nav)
            .decide(&snap.view(), me)
            .expect("a task is available");
        let mut b = Beside::start(decider(&nav), Duration::from_secs(10)).unwrap();
        let mut later = snap.clone();
        later.header.tick = 9;
        let job = poll_until_back(&mut b, &later, me).expect("the same task, still open");
        assert_eq!(job.task, here.task);
        assert_eq!(job.claim_tick, 9, "claimed on the tick the answer goes out");
        assert_eq!((job.eta_s, job.length_m), (here.eta_s, here.length_m));
        assert_eq!(b.stats().stale, 0);
    }

    #[test]
    fn a_job_whose_task_left_the_window_meanwhile_is_dropped_and_the_robot_decides_again() {
        let (nav, origins) = setup();
        let first = world(&nav, 1, &origins);
        let me = Vec2::from(first.bodies[0].position);
        let chosen = decider(&nav).decide(&first.view(), me).unwrap().task;
        // No wait: the first poll only starts the decision on `first`.
        let mut b = Beside::start(decider(&nav), Duration::ZERO).unwrap();
        assert_eq!(b.poll(&first.view(), me, 0), None);
        // Meanwhile the chosen task was booked to another robot: only the other one is open.
        let other = origins[if chosen == 5 { 1 } else { 0 }];
        let mut now = world(&nav, 2, &[other]);
        now.header.tasks[0].id = if chosen == 5 { 6 } else { 5 };
        b.budget = Duration::from_secs(10);
        let got = poll_until_job(&mut b, &now, me);
        assert_eq!(b.stats().stale, 1, "the stale job was dropped");
        assert_eq!(got.map(|j| j.task), Some(now.header.tasks[0].id));
    }

    #[test]
    fn a_decision_started_before_the_robot_got_busy_is_not_claimed() {
        let (nav, origins) = setup();
        let snap = world(&nav, 1, &origins);
        let me = Vec2::from(snap.bodies[0].position);
        let mut b = Beside::start(decider(&nav), Duration::ZERO).unwrap();
        assert_eq!(b.poll(&snap.view(), me, 0), None);
        b.forget();
        b.budget = Duration::from_secs(10);
        // Its answer is dropped as stale and a new decision starts; that one is claimed.
        let got = poll_until_job(&mut b, &snap, me);
        assert_eq!(b.stats().stale, 1);
        assert!(got.is_some());
    }
}
