//! `dcmrta-bridge host`: the bridge on the world's host. It sends every snapshot of the world
//! to the agent hosts and hands each state that comes back to the relay process of its robot
//! (`relay.rs`), one process per remote robot, so that the world admits, watches and fails
//! remote robots exactly as local ones:
//!
//! - a remote agent that dies (its host's bridge says so) ends its relay: the robot fails;
//! - an agent host silent for `--link-timeout-s` (a cut link, a dead bridge) ends the relays of
//!   all its robots: they fail and their tasks re-open; when the host is heard again its agents
//!   say hello (they see their robots failed) and new relays make them rejoin.
//!
//! It leaves when the world process is gone.

use std::collections::HashMap;
use std::io::Write;
use std::os::unix::process::CommandExt;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ipc_schema::{EpisodeState, SnapshotBuffer};
use ipc_transport::{RunSpace, Watcher};
use zenoh::Wait;
use zenoh::qos::CongestionControl;

use crate::{session, wire};

/// What `host` needs.
pub struct HostOptions {
    /// The run and the network.
    pub net: session::Net,
    /// An agent host silent this long loses its robots.
    pub link_timeout: Duration,
}

/// One remote robot's relay process.
struct Relay {
    host: String,
    child: Child,
    stdin: ChildStdin,
}

/// Starts the relay of robot `id` of agent host `host`; it ends with this process.
fn start_relay(run_id: &str, robots: usize, host: &str, id: u32) -> Result<Relay> {
    let exe = std::env::current_exe().context("cannot find the dcmrta-bridge executable")?;
    let mut c = Command::new(exe);
    c.args(["relay", "--run-id", run_id, "--robots", &robots.to_string()])
        .args(["--host", host, "--robot", &id.to_string()])
        .stdin(Stdio::piped())
        .stdout(Stdio::null());
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        c.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong);
            Ok(())
        });
    }
    let mut child = c
        .spawn()
        .with_context(|| format!("cannot start the relay of robot {id}"))?;
    let stdin = child.stdin.take().expect("piped");
    Ok(Relay {
        host: host.to_string(),
        child,
        stdin,
    })
}

/// Ends a relay (its standard input closes and it leaves, releasing its shared memory; killed
/// after a second if it does not): its robot fails in the world.
fn end_relay(r: Relay) {
    let Relay {
        mut child, stdin, ..
    } = r;
    drop(stdin);
    let until = Instant::now() + Duration::from_secs(1);
    while Instant::now() < until {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// True while process `pid` exists.
fn alive(pid: u32) -> bool {
    // SAFETY: kill with signal 0 only asks whether the process exists.
    unsafe { libc::kill(pid as i32, 0) == 0 }
}

/// The last part of a sample's key: the agent host's name.
fn host_of(key: &str) -> &str {
    key.rsplit('/').next().unwrap_or("")
}

/// Runs the host bridge until the world is gone or SIGINT/SIGTERM.
pub fn host(o: &HostOptions) -> Result<()> {
    ipc_transport::quiet_logs();
    ipc_transport::install_stop_handler();
    let space = RunSpace::new(&o.net.run_id)?;
    // The world comes up first: wait for its card and its snapshot service.
    let started = Instant::now();
    let (card, watcher) = loop {
        if let Some(card) = space.card()
            && let Ok(w) = Watcher::open(&space, &format!("bridge-host-{}", std::process::id()))
        {
            break (card, w);
        }
        if started.elapsed() > Duration::from_secs(60) || ipc_transport::stop_requested() {
            bail!("run {}: no world came up within 60 s", o.net.run_id);
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let robots = card.robots;
    let z = o.net.open()?;
    let prefix = o.net.prefix();
    let zerr = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let snapshots = z
        .declare_publisher(format!("{prefix}/snapshot"))
        .congestion_control(CongestionControl::Drop)
        .express(true)
        .wait()
        .map_err(zerr)?;
    let subscribe = |what: &str| {
        z.declare_subscriber(format!("{prefix}/{what}/*"))
            .wait()
            .map_err(zerr)
    };
    let (states, alive_sub, gone) = (subscribe("state")?, subscribe("alive")?, subscribe("gone")?);
    eprintln!(
        "dcmrta-bridge: run {} ({} robots, world pid {}) on {prefix}, listening on {:?}",
        o.net.run_id, robots, card.pid, o.net.listen
    );

    let mut buf = SnapshotBuffer::new(0);
    let mut relays: HashMap<u32, Relay> = HashMap::new();
    let mut heard: HashMap<String, Instant> = HashMap::new();
    let mut finished: Option<Instant> = None;
    let mut last_check = Instant::now();
    loop {
        if ipc_transport::stop_requested() {
            break;
        }
        let mut busy = false;
        if watcher.receive(&mut buf)? {
            busy = true;
            snapshots
                .put(wire::encode_snapshot(&buf.header, &buf.bodies))
                .wait()
                .map_err(zerr)?;
            if buf.header.episode == EpisodeState::Finished as u8 && finished.is_none() {
                finished = Some(Instant::now());
            }
        }
        while let Ok(Some(sample)) = states.try_recv() {
            busy = true;
            let host = host_of(sample.key_expr().as_str()).to_string();
            heard.insert(host.clone(), Instant::now());
            let bytes = sample.payload().to_bytes();
            let Ok(state) = wire::decode_state(&bytes) else {
                eprintln!("dcmrta-bridge: a state from {host} refused");
                continue;
            };
            let id = state.robot_id;
            if id as usize >= robots {
                continue;
            }
            // Only a hello starts a relay: states a cut link held back, from before its
            // robot failed, are dropped (the world would count them from a stranger).
            if !relays.contains_key(&id) && state.status != ipc_schema::BodyStatus::Waiting as u8 {
                continue;
            }
            let r = match relays.entry(id) {
                std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(start_relay(&o.net.run_id, robots, &host, id)?)
                }
            };
            if r.stdin.write_all(&bytes).is_err() {
                // The relay ended (the world refused or failed the robot): a later hello
                // starts another.
                if let Some(r) = relays.remove(&id) {
                    end_relay(r);
                }
            }
        }
        while let Ok(Some(sample)) = alive_sub.try_recv() {
            heard.insert(
                host_of(sample.key_expr().as_str()).to_string(),
                Instant::now(),
            );
        }
        while let Ok(Some(sample)) = gone.try_recv() {
            let bytes = sample.payload().to_bytes();
            if let Ok(b) = <[u8; 4]>::try_from(&bytes[..]) {
                let id = u32::from_le_bytes(b);
                if let Some(r) = relays.remove(&id) {
                    eprintln!("dcmrta-bridge: the agent of robot {id} died on its host");
                    end_relay(r);
                }
            }
        }
        if last_check.elapsed() >= Duration::from_millis(100) {
            last_check = Instant::now();
            // Hosts not heard for the link timeout lose their robots.
            let silent: Vec<String> = heard
                .iter()
                .filter(|(_, t)| t.elapsed() > o.link_timeout)
                .map(|(h, _)| h.clone())
                .collect();
            for h in silent {
                let ids: Vec<u32> = relays
                    .iter()
                    .filter(|(_, r)| r.host == h)
                    .map(|(&id, _)| id)
                    .collect();
                if !ids.is_empty() {
                    eprintln!(
                        "dcmrta-bridge: host {h} silent for {:?}: its {} robots fail",
                        o.link_timeout,
                        ids.len()
                    );
                }
                for id in ids {
                    end_relay(relays.remove(&id).expect("listed"));
                }
                heard.remove(&h);
            }
            // After the episode, once the agent hosts had time to see it: let the world go.
            if finished.is_some_and(|t| t.elapsed() > Duration::from_secs(1)) {
                for (_, r) in relays.drain() {
                    end_relay(r);
                }
            }
            if !alive(card.pid) {
                break;
            }
        }
        if !busy {
            std::thread::sleep(Duration::from_micros(100));
        }
    }
    for (_, r) in relays.drain() {
        end_relay(r);
    }
    Ok(())
}
