//! `dcmrta-bridge relay`: the process that speaks, on the world's host, for one robot of an agent
//! host. Its parent (the host bridge) writes each state that arrives for that robot to its
//! standard input, one [`AgentState`] (its `ipc-schema` bytes) after the other; the relay
//! publishes it on the robot's `state` shard through ports of its own, counts it on the tick
//! bell and wakes the world as an agent would (`ipc_transport::AgentPorts::send`).
//!
//! So the world admits and watches the robot like any other, under this process's pid: when its
//! agent dies or the link to its host is lost the parent ends the relay, the world sees the
//! process die and fails the robot (its task re-opens), and a new relay started when the robot
//! says hello again makes it rejoin.

use std::io::Read;
use std::mem::size_of;

use anyhow::{Context, Result};
use ipc_schema::AgentState;
use ipc_transport::{AgentPorts, RunSpace, Services};

use crate::wire;

/// Relays states from standard input until it closes.
pub fn relay(run_id: &str, robots: usize, host: &str, robot: u32) -> Result<()> {
    ipc_transport::quiet_logs();
    let space = RunSpace::new(run_id)?;
    let node = space
        .node(&format!("bridge-relay-{}", std::process::id()))
        .with_context(|| format!("run {run_id}"))?;
    // Opened with the first state (the robot's hello).
    let mut ports: Option<(Services, AgentPorts)> = None;
    let mut input = std::io::stdin().lock();
    let mut record = vec![0u8; size_of::<AgentState>()];
    loop {
        match input.read_exact(&mut record) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e).context("reading states from the host bridge"),
        }
        let state = match wire::decode_state(&record) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("dcmrta-bridge relay ({host}): a state refused: {e}");
                continue;
            }
        };
        let id = state.robot_id;
        if id != robot || id as usize >= robots {
            eprintln!(
                "dcmrta-bridge relay ({host}): a state for robot {id}, this relay speaks for {robot} of {robots}"
            );
            continue;
        }
        // The world knows the sender by the process holding its node: this one.
        let state = AgentState {
            pid: std::process::id(),
            ..state
        };
        if ports.is_none() {
            let services = Services::open_for_robot(&space, &node, robots, id)
                .with_context(|| format!("run {run_id}, robot {id}"))?;
            let p = AgentPorts::new(&services, id)
                .with_context(|| format!("run {run_id}, robot {id}"))?;
            ports = Some((services, p));
        }
        let (_, p) = ports.as_ref().expect("just opened");
        p.send(&state)
            .with_context(|| format!("run {run_id}, robot {id}"))?;
    }
}
