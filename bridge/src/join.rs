//! `dcmrta-bridge join`: the bridge on an agent host. It stands in for the world there: it
//! creates the run's space, tick bell and services on this host (sized by the first snapshot
//! that arrives), publishes each snapshot from the world's host on the local `snapshot` service
//! with its own pid as the world's (so local agents watch this bridge, not a pid of another
//! host), rings the bell, and sends every state the local agents publish back over Zenoh. Local
//! traffic stays iceoryx2 shared memory; only snapshots and states cross the network.
//!
//! It says it is there every [`wire::HEARTBEAT`], reports each local agent that dies (so the world
//! fails its robot at once), and leaves when the episode is over and its agents are gone, when
//! no snapshot came for `--wait-for-world-s`, or on SIGINT/SIGTERM, removing the run's space on
//! this host.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ipc_schema::{EpisodeState, SnapshotBuffer};
use ipc_transport::{RunCard, RunSpace, Services, TickBell, WorldPorts};
use zenoh::Wait;
use zenoh::qos::CongestionControl;

use crate::{session, wire};

/// What `join` needs.
pub struct JoinOptions {
    /// The run and the network (connect to the world host's bridge).
    pub net: session::Net,
    /// This host's name in the keys.
    pub host: String,
    /// Give up when no snapshot came this long after starting; seconds.
    pub wait_for_world: Duration,
}

/// Runs the agent-host bridge.
pub fn join(o: &JoinOptions) -> Result<()> {
    ipc_transport::quiet_logs();
    ipc_transport::install_stop_handler();
    if o.host.is_empty() || o.host.contains(['/', '*', '$', '?', '#']) {
        bail!("--host {:?}: a non-empty name without / * $ ? #", o.host);
    }
    let z = o.net.open()?;
    let prefix = o.net.prefix();
    let zerr = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let snapshots = z
        .declare_subscriber(format!("{prefix}/snapshot"))
        .wait()
        .map_err(zerr)?;
    let put = |key: String| {
        z.declare_publisher(key)
            .congestion_control(CongestionControl::Drop)
            .express(true)
            .wait()
            .map_err(zerr)
    };
    let states = put(format!("{prefix}/state/{}", o.host))?;
    let alive = put(format!("{prefix}/alive/{}", o.host))?;
    let gone = put(format!("{prefix}/gone/{}", o.host))?;

    // The first snapshot sizes the run.
    let mut buf = SnapshotBuffer::new(0);
    let started = Instant::now();
    loop {
        alive.put(Vec::<u8>::new()).wait().map_err(zerr)?;
        if let Some(sample) = snapshots.recv_timeout(wire::HEARTBEAT).map_err(zerr)?
            && wire::decode_snapshot(&sample.payload().to_bytes(), &mut buf).is_ok()
        {
            break;
        }
        if started.elapsed() > o.wait_for_world || ipc_transport::stop_requested() {
            bail!(
                "run {}: no snapshot from the world's host within {:?} (is its bridge up, the endpoint right?)",
                o.net.run_id,
                o.wait_for_world
            );
        }
    }
    let robots = buf.bodies.len();
    let space = RunSpace::new(&o.net.run_id)?;
    let bell = TickBell::create(&space).with_context(|| format!("run {}", o.net.run_id))?;
    let node = space.node("bridge-join")?;
    let services = Services::open(&space, &node, robots)?;
    let ports = WorldPorts::new(&services, bell)?;
    space.restrict();
    let me = std::process::id();
    space.write_card(&RunCard {
        pid: me,
        mode: "bridged".into(),
        robots,
        scenario: format!("remote ({prefix})"),
    })?;
    space.write_config_file()?;
    eprintln!(
        "dcmrta-bridge: run {} ({robots} robots) joined as host {} on {prefix}",
        o.net.run_id, o.host
    );

    let mut reported = BTreeSet::new();
    let mut last_beat = Instant::now();
    let mut last_check = Instant::now();
    let mut finished: Option<Instant> = None;
    let mut first = true;
    let mut last_snapshot = Instant::now();
    loop {
        if ipc_transport::stop_requested() {
            break;
        }
        let mut busy = false;
        // The first snapshot is already in `buf`.
        let mut next = std::mem::take(&mut first);
        while !next {
            match snapshots.try_recv().map_err(zerr)? {
                Some(sample) => match wire::decode_snapshot(&sample.payload().to_bytes(), &mut buf)
                {
                    Ok(()) if buf.bodies.len() == robots => next = true,
                    Ok(()) => eprintln!("dcmrta-bridge: a snapshot of another robot count refused"),
                    Err(e) => eprintln!("dcmrta-bridge: a snapshot refused: {e}"),
                },
                None => break,
            }
        }
        if next {
            busy = true;
            last_snapshot = Instant::now();
            ports.publish(|h, b| {
                *h = *buf.header;
                h.world_pid = me;
                b.copy_from_slice(&buf.bodies);
            })?;
            ports.ring()?;
            if buf.header.episode == EpisodeState::Finished as u8 && finished.is_none() {
                finished = Some(Instant::now());
            }
        }
        for (k, shard) in ports.state.iter().enumerate() {
            while let Some(s) = shard
                .receive()
                .map_err(|e| anyhow::anyhow!("state shard {k}: {e:?}"))?
            {
                busy = true;
                states
                    .put(wire::encode_state(s.payload()))
                    .wait()
                    .map_err(zerr)?;
            }
        }
        if last_beat.elapsed() >= wire::HEARTBEAT {
            last_beat = Instant::now();
            alive.put(Vec::<u8>::new()).wait().map_err(zerr)?;
        }
        if last_check.elapsed() >= Duration::from_millis(100) {
            last_check = Instant::now();
            for id in space.dead_agents()? {
                if reported.insert(id) {
                    gone.put(id.to_le_bytes().to_vec()).wait().map_err(zerr)?;
                }
            }
            // A robot that says hello again may die again later.
            reported.retain(|&id| {
                buf.bodies
                    .get(id as usize)
                    .is_some_and(|b| b.status == ipc_schema::BodyStatus::Failed as u8)
            });
            if last_snapshot.elapsed() > o.wait_for_world {
                eprintln!(
                    "dcmrta-bridge: no snapshot from the world's host for {:?}: leaving",
                    o.wait_for_world
                );
                break;
            }
            if let Some(t) = finished {
                let agents_left = space.alive_nodes().map_or(true, |n| n <= 1);
                if agents_left || t.elapsed() > Duration::from_secs(10) {
                    break;
                }
            }
        }
        if !busy {
            std::thread::sleep(Duration::from_micros(100));
        }
    }
    drop(ports);
    drop(services);
    drop(node);
    space.remove_all()?;
    Ok(())
}
