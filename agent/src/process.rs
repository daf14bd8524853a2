//! The `agent` OS process: one robot. It hosts a [`Brain`] over iceoryx2.
//!
//! It opens the run's services (retrying while the world starts), says hello (a state with
//! status `Waiting` and its pid) until the world admits it, then sleeps on the run's
//! [`TickBell`] (a futex): on each new snapshot it runs the brain once and publishes its state.
//! It leaves cleanly when the world says the episode is finished, on SIGINT/SIGTERM, or when the
//! world has been silent for [`AgentOptions::world_timeout`] (the world died).

use std::sync::Arc;
use std::time::{Duration, Instant};

use ipc_schema::{AgentState, BodyStatus, EpisodeState, SCHEMA_VERSION};
use ipc_transport::{AgentPorts, PidFd, RunSpace, Services, TickBell};
use scenario::Scenario;

use crate::Error;
use crate::brain::{Brain, BrainConfig, NavContext};

/// How the agent process runs.
#[derive(Clone, Debug)]
pub struct AgentOptions {
    /// The run's id.
    pub run_id: String,
    /// This robot's id.
    pub id: u32,
    /// Before the first snapshot names the world's pid: leave when no snapshot arrived for this
    /// long. Afterwards the world's process is watched directly (a pidfd: the agent leaves the
    /// moment it dies), and only a world silent for [`HUNG_WORLD`] counts as gone, so a world
    /// that is merely starved of CPU for a while never loses its robots.
    pub world_timeout: Duration,
    /// Benchmark mode: answer every tick at once with a standing robot (zero velocity, no
    /// claim) instead of running the brain, so a run measures the transport alone
    /// (`scripts/bench-system --transport-only`). Set from `DCMRTA_TRANSPORT_ONLY=1`.
    pub transport_only: bool,
}

/// The environment variable that turns on [`AgentOptions::transport_only`].
pub const TRANSPORT_ONLY_ENV: &str = "DCMRTA_TRANSPORT_ONLY";

/// A live world silent for this long is taken as hung.
pub const HUNG_WORLD: Duration = Duration::from_secs(60);

/// Why the agent process stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentExit {
    /// The world finished the episode.
    Finished,
    /// SIGINT or SIGTERM.
    Signalled,
    /// The world fell silent (died).
    WorldGone,
}

/// How often a not-yet-admitted agent repeats its hello.
const HELLO_PERIOD: Duration = Duration::from_millis(100);

/// Runs robot `opts.id` of `scenario`, deciding with `policy` (built by the caller from the
/// scenario's `[policy]`), until the episode ends.
pub fn run_agent(
    scenario: &Scenario,
    policy: Box<dyn allocator::Policy>,
    opts: &AgentOptions,
) -> Result<AgentExit, Error> {
    ipc_transport::quiet_logs();
    ipc_transport::install_stop_handler();
    let f = &scenario.file;
    if opts.id as usize >= f.robots.count {
        return Err(Error::UnknownRobot {
            id: opts.id,
            robots: f.robots.count,
        });
    }
    let _span = tracing::info_span!("agent", robot = opts.id).entered();
    tracing::info!(run_id = %opts.run_id, pid = std::process::id(), policy = %f.policy.name, "agent starting");
    let space = RunSpace::new(&opts.run_id)?;
    let node = space.node(&format!("agent-{}", opts.id))?;
    let opened = Instant::now();
    // The world creates the bell before the services, so both are there once the services are.
    let open = || -> Result<(Services, AgentPorts), ipc_transport::Error> {
        let services = Services::open_for_robot(&space, &node, f.robots.count, opts.id)?;
        let ports = AgentPorts::new(&services, opts.id)?;
        Ok((services, ports))
    };
    let (services, mut ports) = loop {
        match open() {
            Ok(s) => break s,
            Err(_) if opened.elapsed() < opts.world_timeout => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(source) => {
                return Err(Error::OpenServices {
                    run_id: opts.run_id.clone(),
                    source,
                });
            }
        }
    };
    let nav = Arc::new(NavContext::new(&scenario.map, f.robots.radius_m));
    nav.share_fields_from(space.fields_dir());
    // This process sees one world's snapshots, one a tick.
    nav.grid_share.steps.one_snapshot_a_tick();
    let mut brain = Brain::new(
        BrainConfig::from_scenario(f, opts.id),
        Arc::clone(&nav),
        policy,
    );
    if f.sim.mode == scenario::Mode::Realtime {
        // In real time a tick does not wait for a decision; lockstep decides in the tick, as
        // `sim` does, so that it writes what `sim` writes.
        brain
            .decide_beside_the_tick(crate::brain::DECISION_WAIT)
            .map_err(|source| Error::DecisionThread { source })?;
    }
    let pid = std::process::id();
    let digest = scenario.digest();
    let run_token = ipc_transport::run_secret_from_env().unwrap_or(0);
    let hello = AgentState {
        schema_version: SCHEMA_VERSION,
        robot_id: opts.id,
        pid,
        status: BodyStatus::Waiting as u8,
        scenario_digest: digest,
        run_token,
        ..AgentState::default()
    };

    let mut last_answered: Option<u64> = None;
    let mut last_hello = Instant::now() - HELLO_PERIOD;
    let mut last_seen = Instant::now();
    let mut world: Option<PidFd> = None;
    let mut last_world_check = Instant::now();
    let exit = loop {
        if ipc_transport::stop_requested() {
            break AgentExit::Signalled;
        }
        // One clock read per pass (a tick's wake-up). The world's pidfd is polled off the tick
        // path, a few times a second.
        let now = Instant::now();
        if now.duration_since(last_world_check) >= HELLO_PERIOD {
            if world.as_ref().is_some_and(PidFd::has_exited) {
                break AgentExit::WorldGone;
            }
            last_world_check = now;
        }
        // Read the ring count before looking for a snapshot: a ring in between makes the
        // wait below return at once, so no tick is ever slept through.
        let seen = ports.bell.rings();
        let received = ports.snapshot.receive().map_err(|source| Error::Receive {
            service: iceoryx2::prelude::PortFactory::name(&services.snapshot)
                .as_str()
                .to_string(),
            source,
        })?;
        if let Some(sample) = received {
            last_seen = now;
            let snap = ipc_transport::snapshot_view(&sample);
            if world.as_ref().map(|w| w.pid) != Some(snap.world_pid) {
                world = PidFd::open(snap.world_pid).ok();
            }
            if ports.bell.world_pid() != snap.world_pid
                && let Ok(b) = TickBell::open(&space)
                && b.world_pid() == snap.world_pid
            {
                // A bell left by an earlier world of this run id: take the live world's.
                ports.bell = b;
            }
            if snap.schema_version != SCHEMA_VERSION {
                return Err(Error::SchemaVersion {
                    world: snap.schema_version,
                    agent: SCHEMA_VERSION,
                });
            }
            if snap.scenario_digest != digest {
                return Err(Error::ScenarioDigest {
                    world: snap.scenario_digest,
                    agent: digest,
                });
            }
            let me = snap
                .bodies()
                .get(opts.id as usize)
                .and_then(|b| BodyStatus::from_u8(b.status));
            match EpisodeState::from_u8(snap.episode) {
                Some(EpisodeState::Finished) => break AgentExit::Finished,
                Some(EpisodeState::Running) if me.is_some_and(|s| s.is_active()) => {
                    if last_answered.is_none() {
                        tracing::info!(
                            tick = snap.tick,
                            world_pid = snap.world_pid,
                            "admitted; driving"
                        );
                    }
                    if last_answered != Some(snap.tick) {
                        let mut state = if opts.transport_only {
                            AgentState {
                                robot_id: opts.id,
                                tick: snap.tick,
                                status: me.unwrap_or(BodyStatus::Failed) as u8,
                                ..AgentState::default()
                            }
                        } else {
                            brain.step(&snap)
                        };
                        drop(sample);
                        state.pid = pid;
                        state.run_token = run_token;
                        ports.send(&state)?;
                        last_answered = Some(state.tick);
                    }
                }
                _ => {
                    drop(sample);
                    if now.duration_since(last_hello) >= HELLO_PERIOD {
                        ports.send(&hello)?;
                        last_hello = now;
                    }
                }
            }
        } else if last_answered.is_none() && now.duration_since(last_hello) >= HELLO_PERIOD {
            ports.send(&hello)?;
            last_hello = now;
        }
        let silence = if world.is_some() {
            HUNG_WORLD
        } else {
            opts.world_timeout
        };
        if now.duration_since(last_seen) >= silence {
            break AgentExit::WorldGone;
        }
        ports.bell.wait(seen, HELLO_PERIOD);
    };
    if let Some(b) = brain.beside_stats() {
        tracing::info!(
            decisions = b.decisions,
            ticks_waited = b.ticks_waited,
            stale = b.stale,
            decision_us = b.decision_us,
            decision_cpu_us = b.decision_cpu_us,
            "decided beside the tick: ticks answered while a decision ran, jobs dropped as stale"
        );
    }
    let (mapped, searched) = nav.field_counts();
    tracing::info!(
        origin_fields_mapped = mapped,
        origin_fields_searched = searched,
        "origin fields: mapped from the world's files, searched here"
    );
    match exit {
        AgentExit::WorldGone => tracing::warn!(
            admitted = last_answered.is_some(),
            "the world fell silent; leaving"
        ),
        _ => {
            tracing::info!(reason = ?exit, answered_up_to_tick = last_answered.map_or(-1, |t| t as i64), "leaving")
        }
    }
    drop(ports);
    drop(services);
    drop(node);
    Ok(exit)
}
