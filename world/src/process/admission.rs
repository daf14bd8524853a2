//! The world's side of the agents' messages: a hello admits its robot, bound to the publisher
//! it came through and watched under the pid the kernel says holds its iceoryx2 node; every
//! other message goes to the referee, booked under that pid ([`drain`]).

use ipc_schema::{AgentState, BodyStatus};
use ipc_transport::iceoryx2::identifiers::UniquePublisherId;
use ipc_transport::iceoryx2::prelude::*;
use ipc_transport::{PidWatch, RunSpace, WorldPorts};

use crate::Error;
use crate::metrics::Violation;
use crate::referee::{Receipt, World};

/// Who speaks for an admitted robot: the publisher its messages come through, and its
/// process as the kernel knows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Owner {
    publisher: UniquePublisherId,
    pid: u32,
}

/// Robot `id`'s process is gone: stop watching it and fail the robot (its task re-opens).
pub(super) fn fail_robot(world: &mut World, pids: &PidWatch, id: u32) {
    pids.unwatch(id);
    world.fail(id);
}

/// Takes every pending agent message: hellos admit robots (binding the robot to the sending
/// publisher and watching the sender's pid), answers go to the referee.
pub(super) fn drain(
    space: &RunSpace,
    ports: &WorldPorts,
    world: &mut World,
    pids: &PidWatch,
    owners: &mut [Option<Owner>],
    secret: Option<u64>,
    running: bool,
) -> Result<(), Error> {
    for (k, shard) in ports.state.iter().enumerate() {
        while let Some(sample) = shard
            .receive()
            .map_err(|source| Error::Receive { shard: k, source })?
        {
            let mut msg: AgentState = *sample.payload();
            let origin = sample.origin();
            let node = sample.header().node_id().value();
            drop(sample);
            let id = msg.robot_id;
            let slot = world.robots().get(id as usize).map(|r| r.status);
            let waiting = matches!(slot, Some(BodyStatus::Waiting | BodyStatus::Failed));
            // Only a hello admits a robot: a dead agent's last state can still sit in the queue, and
            // its zombie pid would pass the pidfd check, so it must not re-admit the failed robot.
            let hello = msg.status == BodyStatus::Waiting as u8;
            if waiting && hello && msg.schema_version == ipc_schema::SCHEMA_VERSION {
                if secret.is_some_and(|s| msg.run_token != s) {
                    world.record_violation(Violation::BadSecret);
                    tracing::error!(
                        "robot {id} (pid {}): refused, its hello lacks this run's secret (not an agent `dcmrta run` started)",
                        msg.pid
                    );
                    continue;
                }
                if msg.scenario_digest != world.scenario_digest() {
                    world.record_violation(Violation::ScenarioMismatch);
                    tracing::error!(
                        "robot {id} (pid {}): refused, its scenario digest {:016x} differs from the world's {:016x} (another scenario file, map, seed or override)",
                        msg.pid,
                        msg.scenario_digest,
                        world.scenario_digest()
                    );
                    continue;
                }
                // The sender is the process the kernel says holds the sending node, whatever
                // pid it reports about itself.
                let Some(pid) = space.node_holder(node) else {
                    world.record_violation(Violation::UnknownNode);
                    tracing::error!(
                        "robot {id} (reports pid {}): refused, no live process holds its iceoryx2 node",
                        msg.pid
                    );
                    continue;
                };
                if pid != msg.pid {
                    world.record_violation(Violation::WrongPid);
                    tracing::warn!(
                        "robot {id}: reports pid {}, the kernel says its node is held by pid {pid}; watching {pid}",
                        msg.pid
                    );
                }
                if pids.watch(id, pid).is_ok() && world.join(id, pid).is_ok() {
                    owners[id as usize] = Some(Owner {
                        publisher: origin,
                        pid,
                    });
                } else {
                    pids.unwatch(id);
                }
                continue;
            }
            if let Some(owner) = owners.get(id as usize).copied().flatten() {
                if owner.publisher != origin {
                    world.record_violation(Violation::ForeignSender);
                    continue;
                }
                // The referee knows the robot by the kernel's pid, not by the one it reports.
                msg.pid = owner.pid;
            }
            if running {
                let _: Receipt = world.receive(&msg);
            }
        }
    }
    Ok(())
}
