//! The `world` OS process: hosts the [`World`] referee over iceoryx2.
//!
//! Phases: **join** (publish `Starting` snapshots, admit every agent that says hello, watch its
//! process with a pidfd) → **ticks** (publish snapshot k, ring the [`TickBell`], collect
//! answers until all live agents answered or the deadline passed, step) → **finish** (publish
//! `Finished`, wait for the agents to leave, write the result files, remove the run's shared
//! memory).
//!
//! The world sleeps in one WaitSet on two attachments: the `ready` listener (the answers it
//! misses may all be in: only the agent whose answer reaches the bell's mark notifies) and a
//! [`PidWatch`] epoll fd (an agent process died), with the tick deadline as timeout. It never
//! busy-polls, and a dead agent is noticed the moment it dies.

use std::io::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use ipc_schema::EpisodeState;
use ipc_transport::iceoryx2::prelude::*;
use ipc_transport::iceoryx2::waitset::WaitSetRunResult;
use ipc_transport::{PidWatch, RunSpace, Services, TickBell, WorldPorts};

mod admission;
mod view;
mod watchers;

use admission::{Owner, drain, fail_robot};
use view::RunView;
use watchers::{Janitor, NodeWatch};

use crate::Error;
use crate::progress::EpisodeProgress;
use crate::referee::{Outcome, World};
use crate::results::{RunInfo, Summary, write_all};
use scenario::{Mode, Scenario};

/// How the world process runs.
#[derive(Clone, Debug)]
pub struct WorldOptions {
    /// The run's id (names its shared memory).
    pub run_id: String,
    /// Where the result files go.
    pub out: PathBuf,
    /// A progress log event every this many seconds; `None` for none.
    pub progress_every_s: Option<f64>,
    /// Also an [`EpisodeProgress`] line on stderr every [`PROGRESS_LINE_PERIOD`], for the
    /// progress bar of `dcmrta run`.
    pub progress_lines: bool,
}

/// What the world process reports at the end.
#[derive(Clone, Debug)]
pub struct WorldReport {
    /// The summary written to `summary.json`.
    pub summary: Summary,
    /// Shared-memory files of the run still present after the world's cleanup.
    pub leftovers: Vec<PathBuf>,
    /// Ticks at which the snapshot reached fewer subscribers than live agents.
    pub notify_mismatches: u64,
}

/// Seconds the world waits for agents to leave after the episode.
const LEAVE_TIMEOUT: Duration = Duration::from_secs(10);
/// In lockstep, no `ready` notification for this long makes the world look for answers anyway.
const QUIET_SPELL: Duration = Duration::from_millis(2);
/// Period of `Starting` snapshots while agents join.
const JOIN_PERIOD: Duration = Duration::from_millis(50);
/// Period of the [`EpisodeProgress`] lines ([`WorldOptions::progress_lines`]).
pub const PROGRESS_LINE_PERIOD: Duration = Duration::from_millis(250);

/// Runs the episode of `scenario` as the world process; returns when it is over.
pub fn run_world(scenario: &Scenario, opts: &WorldOptions) -> Result<WorldReport, Error> {
    ipc_transport::quiet_logs();
    ipc_transport::install_stop_handler();
    ipc_transport::raise_fd_limit();
    ipc_transport::raise_priority();
    let f = &scenario.file;
    tracing::info!(
        run_id = %opts.run_id,
        scenario = %f.name,
        robots = f.robots.count,
        mode = %f.sim.mode,
        seed = f.seed,
        "world starting"
    );
    let space = RunSpace::new(&opts.run_id)?;
    space.remove_stale()?;
    // Dropped last (declared first): on an early return, once the node and services are gone,
    // the run's space goes too where no process of it is left.
    let mut cleanup = RemoveOnError {
        space: &space,
        armed: true,
    };
    let mut world = World::new(scenario)?;
    let n = f.robots.count;

    let node = space.node("world")?;
    // The bell before the services: an agent that finds the services finds the bell.
    let bell = TickBell::create(&space)?;
    let services = Services::open(&space, &node, n)?;
    let ports = WorldPorts::new(&services, bell)?;
    // Before any agent joins: nothing of the run open to other users.
    space.restrict();
    // For `dcmrta ls` and clients looking for live runs.
    space.write_card(&ipc_transport::RunCard {
        pid: std::process::id(),
        mode: f.sim.mode.to_string(),
        robots: n,
        scenario: f.name.clone(),
    })?;
    space.write_config_file()?;
    // For viewers (`dcmrta watch`) and robots in other languages.
    space.write_view(&RunView::of(&world, &f.sim.mode.to_string()).json())?;
    // The map service: the origin fields of the window and of the tasks ahead, written before
    // they are released (the window and one more before the first tick, the rest while the
    // agents join).
    let window = f.tasks.window.max(1);
    let grid = scenario::planning::PlanningGrid::new(
        &scenario.map,
        scenario::planning::planning_radius(f.robots.radius_m, scenario.map.cell_size),
    );
    let ahead = crate::fields::fields_ahead(window, n, grid.width() * grid.height());
    let mut fields = crate::fields::FieldService::start(
        space.fields_dir(),
        grid,
        window + ahead,
        world.book().origins_ahead(window),
    );
    if let Some(fields) = fields.as_mut() {
        fields.want(world.book().origins_ahead(ahead));
    }
    let pids = PidWatch::new().map_err(|source| Error::PidWatch { source })?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|source| Error::CreateWaitSet { source })?;

    // The publisher each admitted robot speaks through and the pid the kernel says holds its
    // node: a message for robot K from any other publisher is a foreign sender, whatever pid it
    // claims. Kept after the robot fails (its last messages are then stale), replaced by the
    // next admission.
    let mut owners: Vec<Option<Owner>> = vec![None; n];
    let need = if f.sim.min_agents == 0 {
        n
    } else {
        f.sim.min_agents
    };
    // Set by `dcmrta run`: then only its own agents are admitted.
    let secret = ipc_transport::run_secret_from_env();
    let janitor = Janitor::start(space.clone());
    let node_watch = NodeWatch::start(space.clone());
    let mut notify_mismatches = 0;
    let summary;
    {
        let ready_guard = waitset
            .attach_notification(&ports.ready)
            .map_err(|source| Error::Attach {
                what: "the ready listener",
                source,
            })?;
        let pid_guard = waitset
            .attach_notification(&pids)
            .map_err(|source| Error::Attach {
                what: "the pidfd watch",
                source,
            })?;
        // Sleeps until an agent published, an agent died, or `timeout`; returns whether to go
        // on, how many `ready` notifications arrived (a hint of how many states wait), and
        // whether anything woke it before the timeout. A wake-up can carry no notification at
        // all: a notifier's wake-up datagram may trail the count it announces, which an earlier
        // wake-up already collected.
        let wait = |timeout: Duration| -> Result<(bool, u64, bool), Error> {
            let mut ready = 0;
            let mut woke = false;
            let r = waitset
                .wait_and_process_once_with_timeout(
                    |id| {
                        woke = true;
                        if id.has_event_from(&ready_guard) {
                            let _ = ports.ready.try_wait(|a| ready += a.count);
                        }
                        let _ = id.has_event_from(&pid_guard);
                        CallbackProgression::Continue
                    },
                    timeout,
                )
                .map_err(|source| Error::Wait { source })?;
            Ok((
                !matches!(r, WaitSetRunResult::TerminationRequest),
                ready,
                woke,
            ))
        };

        // --- join ---
        let joining = Instant::now();
        let join_deadline = joining + Duration::from_secs_f64(f.sim.join_timeout_s);
        let mut last_publish = Instant::now() - JOIN_PERIOD;
        while world.active_count() < need {
            if ipc_transport::stop_requested() {
                return Err(Error::InterruptedJoining);
            }
            if Instant::now() >= join_deadline {
                return Err(Error::JoinTimeout {
                    joined: world.active_count(),
                    needed: need,
                    timeout_s: f.sim.join_timeout_s,
                });
            }
            if last_publish.elapsed() >= JOIN_PERIOD {
                ports.publish(|h, b| world.write_snapshot(EpisodeState::Starting, h, b))?;
                ports.ring()?;
                last_publish = Instant::now();
            }
            let mark = ports.bell.answers();
            drain(
                &space,
                &ports,
                &mut world,
                &pids,
                &mut owners,
                secret,
                false,
            )?;
            for id in pids.exited() {
                tracing::info!(robot = id, "agent process died while joining");
                pids.unwatch(id);
                world.fail(id);
                janitor.dead_node();
            }
            // The next hello wakes the world.
            if !ports.bell.want(mark.wrapping_add(1)) {
                let _ = wait(JOIN_PERIOD)?;
            }
        }
        tracing::info!(
            agents = world.active_count(),
            join_s = format_args!("{:.2}", joining.elapsed().as_secs_f64()),
            "agents joined; ticks start"
        );

        // --- ticks ---
        if f.sim.mode == Mode::Realtime {
            // Realtime drains at the deadline: no answer needs to send `ready`.
            ports.bell.want_nothing();
        }
        let started = Instant::now();
        let period = Duration::from_secs_f64(f.sim.dt_s as f64 / f.sim.realtime_factor);
        let mut tick_ms = Vec::new();
        let mut log =
            crate::trajectory::Recorder::open(Some(&opts.out), &world, &f.sim.mode.to_string());
        let deadline_len = Duration::from_millis(f.sim.deadline_ms);
        let mut last_progress = Instant::now();
        let mut last_line = Instant::now();
        let mut interrupted = false;
        // Realtime ticks skipped after stalls: the schedule moves on by as many periods.
        let mut skipped: u64 = 0;
        loop {
            let tick_start = Instant::now();
            // Read before the publish: every answer to this snapshot is counted after it (what
            // else is counted after it, a late answer or a hello, can only wake the world early).
            let mut mark = ports.bell.answers();
            if let Some(fields) = fields.as_mut() {
                fields.want(world.book().origins_ahead(ahead));
            }
            let delivered =
                ports.publish(|h, b| world.write_snapshot(EpisodeState::Running, h, b))?;
            ports.ring()?;
            // Running out of fds is silent in iceoryx2: robots just stop getting snapshots.
            // The snapshot must reach every live robot.
            if delivered < world.active_count() {
                notify_mismatches += 1;
            }
            // Lockstep: a deadline per tick. Realtime: the absolute schedule, so time spent
            // stepping and publishing never accumulates into drift.
            let deadline = match f.sim.mode {
                Mode::Lockstep => tick_start + deadline_len,
                Mode::Realtime => {
                    let tick = world.tick();
                    let due = |skipped: u64| started + period.mul_f64((tick + 1 + skipped) as f64);
                    // A world that was stalled (stopped, starved of CPU) more than a period
                    // skips the ticks it missed, counted, instead of bursting through them
                    // with no time for the agents to answer.
                    let late = tick_start.saturating_duration_since(due(skipped));
                    if late > period {
                        let k = (late.as_secs_f64() / period.as_secs_f64()).floor() as u64;
                        skipped += k;
                        world.skip_ticks(k);
                    }
                    due(skipped)
                }
            };
            let lockstep = f.sim.mode == Mode::Lockstep;
            // Draining the state shards scans every publisher connection per sample, so it is
            // done once per tick where possible: in lockstep when the bell's answer count says
            // every missing answer may be in (the agent whose answer reaches the mark sends the
            // one `ready` of the tick), in realtime at the deadline.
            let mut drain_now = false;
            loop {
                for id in pids.exited() {
                    tracing::info!(
                        robot = id,
                        tick = world.tick(),
                        "agent process died; robot failed"
                    );
                    fail_robot(&mut world, &pids, id);
                    janitor.dead_node();
                }
                for id in node_watch.dead() {
                    let active = world
                        .robots()
                        .get(id as usize)
                        .is_some_and(|r| r.status.is_active());
                    if active {
                        tracing::warn!(
                            robot = id,
                            tick = world.tick(),
                            "agent node died though its reported pid lives; robot failed"
                        );
                        fail_robot(&mut world, &pids, id);
                    }
                }
                if ipc_transport::stop_requested() {
                    interrupted = true;
                    break;
                }
                let now = Instant::now();
                let due = now >= deadline;
                if due || drain_now {
                    // Read before the drain: every answer counted before it is drained.
                    mark = ports.bell.answers();
                    drain(&space, &ports, &mut world, &pids, &mut owners, secret, true)?;
                    if due || world.missing_answers() == 0 {
                        break;
                    }
                }
                if lockstep
                    && ports
                        .bell
                        .want(mark.wrapping_add(world.missing_answers() as u32))
                {
                    // The missing answers may all be in already: no `ready` will come.
                    drain_now = true;
                    continue;
                }
                let mut timeout = deadline.saturating_duration_since(now);
                if lockstep {
                    timeout = timeout.min(QUIET_SPELL);
                }
                let (go_on, ready, woke) = wait(timeout)?;
                // A `ready`, or a real quiet spell (nothing at all for `QUIET_SPELL`: a lost
                // event, an agent that answered twice), makes the world drain; a wake-up for a
                // death or a trailing datagram does not.
                drain_now = lockstep && (ready > 0 || !woke);
                if !go_on {
                    interrupted = true;
                    break;
                }
            }
            if interrupted {
                break;
            }
            world.step();
            tick_ms.push(tick_start.elapsed().as_secs_f64() * 1e3);
            log.record(&world);
            if opts.progress_lines && last_line.elapsed() >= PROGRESS_LINE_PERIOD {
                let p = EpisodeProgress::of(&world, started.elapsed().as_secs_f64());
                // `run` reads these; if it is gone the episode goes on to its summary.
                let _ = writeln!(std::io::stderr(), "{}", p.line());
                last_line = Instant::now();
            }
            if let Some(every) = opts.progress_every_s
                && last_progress.elapsed().as_secs_f64() >= every
            {
                let p = EpisodeProgress::of(&world, started.elapsed().as_secs_f64());
                tracing::info!(
                    tick = p.tick,
                    time_s = p.time_s,
                    delivered = p.delivered,
                    total = p.total,
                    alive = p.alive,
                    ticks_per_s = format_args!("{:.0}", p.ticks_per_s),
                    "progress"
                );
                last_progress = Instant::now();
            }
            if world.outcome() != Outcome::Running {
                break;
            }
        }
        let wall_s = started.elapsed().as_secs_f64();
        tracing::info!(
            outcome = %if interrupted { "interrupted" } else { world.outcome().name() },
            ticks = world.tick(),
            wall_s = format_args!("{wall_s:.2}"),
            "episode over"
        );
        log.finish(&world);
        summary = Summary::of(
            &world,
            &RunInfo {
                mode: f.sim.mode.to_string(),
                run_id: opts.run_id.clone(),
                wall_s,
                agents: n,
                tick_ms,
            },
        );

        // --- finish: tell agents, wait for them to leave ---
        let leave_deadline = Instant::now() + LEAVE_TIMEOUT;
        let mut last_publish = Instant::now() - JOIN_PERIOD;
        loop {
            for id in pids.exited() {
                pids.unwatch(id);
            }
            if pids.is_empty() {
                break;
            }
            if Instant::now() >= leave_deadline {
                tracing::warn!(
                    still_running = pids.len(),
                    "agents did not leave within {} s of the episode's end",
                    LEAVE_TIMEOUT.as_secs()
                );
                break;
            }
            if last_publish.elapsed() >= JOIN_PERIOD {
                ports.publish(|h, b| world.write_snapshot(EpisodeState::Finished, h, b))?;
                ports.ring()?;
                last_publish = Instant::now();
            }
            for (k, shard) in ports.state.iter().enumerate() {
                while let Some(s) = shard
                    .receive()
                    .map_err(|source| Error::Receive { shard: k, source })?
                {
                    drop(s);
                }
            }
            let _ = wait(JOIN_PERIOD)?;
        }
    }
    write_all(&opts.out, &world, &summary).map_err(|source| Error::WriteResults { source })?;
    tracing::info!(out = %opts.out.display(), "result files written");
    if notify_mismatches > 0 {
        tracing::warn!(
            ticks = notify_mismatches,
            "ticks reached fewer agents than were alive (fd limit?)"
        );
    }
    drop(fields);
    drop(janitor);
    drop(node_watch);
    let agents_left = pids.is_empty();
    drop(waitset);
    drop(ports);
    drop(services);
    drop(node);
    cleanup.armed = false;
    if agents_left {
        space.remove_all()?;
    }
    Ok(WorldReport {
        summary,
        leftovers: space.leftovers(),
        notify_mismatches,
    })
}

/// Removes a run's space when the world returns early (an error, or interrupted while agents
/// joined), where no process of the run is alive any more; a live agent leaves by itself once
/// the world is gone, and `dcmrta clean` or the next run with this id takes what it leaves.
struct RemoveOnError<'a> {
    space: &'a RunSpace,
    armed: bool,
}

impl Drop for RemoveOnError<'_> {
    fn drop(&mut self) {
        if !self.armed {
            return;
        }
        let _ = self.space.remove_stale();
        if self.space.alive_nodes().is_ok_and(|n| n == 0) {
            let _ = self.space.remove_all();
        }
    }
}
