//! The ports of the two kinds of process on the run's [`Services`]: [`WorldPorts`] (publishes
//! snapshots, rings the bell, receives states) and [`AgentPorts`] (receives snapshots, sends
//! its robot's state, counts it on the bell).

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use ipc_schema::{AgentState, Body, SnapshotHeader, WorldSnapshot};

use crate::services::EVENT_READY;
use crate::{Error, Services, TickBell, state_shard};

/// A received snapshot sample (read it through [`snapshot_view`]).
pub type SnapshotSample = Sample<ipc::Service, [Body], SnapshotHeader>;

/// The snapshot a received `sample` carries, read in place.
pub fn snapshot_view(sample: &SnapshotSample) -> WorldSnapshot<'_> {
    WorldSnapshot::new(sample.user_header(), sample.payload())
}

/// The world's ports.
pub struct WorldPorts {
    /// Wakes the agents for a new snapshot; counts their answers.
    pub bell: TickBell,
    /// Publishes snapshots: a header and one body per robot.
    pub snapshot: Publisher<ipc::Service, [Body], SnapshotHeader>,
    /// Bodies in every snapshot (the run's robot count).
    robots: usize,
    /// Receives agents' states, one subscriber per `state` shard.
    pub state: Vec<Subscriber<ipc::Service, AgentState, ()>>,
    /// Wakes the world when the answers it waits for may all be in ([`TickBell::want`]).
    pub ready: Listener<ipc::Service>,
    /// The full name of the `snapshot` service (for errors).
    snapshot_service: String,
}

impl WorldPorts {
    /// Creates the world's ports on `services`, with the run's `bell` (create the bell before
    /// the services, so an agent that finds the services finds the bell).
    pub fn new(services: &Services, bell: TickBell) -> Result<Self, Error> {
        let snapshot_service = services.snapshot.name().as_str().to_string();
        Ok(Self {
            bell,
            snapshot: services
                .snapshot
                .publisher_builder()
                .max_loaned_samples(1)
                .initial_max_slice_len(services.robots)
                .create()
                .map_err(|source| Error::CreatePublisher {
                    service: snapshot_service.clone(),
                    source,
                })?,
            robots: services.robots,
            state: services
                .state
                .iter()
                .enumerate()
                .map(|(k, f)| match f {
                    Some(f) => {
                        f.subscriber_builder()
                            .create()
                            .map_err(|source| Error::CreateSubscriber {
                                service: f.name().as_str().to_string(),
                                source,
                            })
                    }
                    None => Err(Error::ShardNotOpen {
                        shard: k,
                        robot_id: None,
                    }),
                })
                .collect::<Result<_, Error>>()?,
            ready: services
                .ready
                .listener_builder()
                .create()
                .map_err(|source| Error::CreateListener {
                    service: services.ready.name().as_str().to_string(),
                    source,
                })?,
            snapshot_service,
        })
    }

    /// Publishes a snapshot written in place by `fill` (no copy of the snapshot on the stack):
    /// `fill` gets a zeroed header and the run's robot count of zeroed bodies. Returns the number
    /// of subscribers reached.
    pub fn publish(
        &self,
        fill: impl FnOnce(&mut SnapshotHeader, &mut [Body]),
    ) -> Result<usize, Error> {
        let mut sample = self
            .snapshot
            .loan_slice_uninit(self.robots)
            .map_err(|source| Error::Loan {
                service: self.snapshot_service.clone(),
                source,
            })?;
        let bodies = sample.payload_mut();
        let (p, len) = (bodies.as_mut_ptr().cast::<Body>(), bodies.len());
        // SAFETY: the payload is `len` bodies, aligned for them; all-zero bytes are a valid Body
        // (plain integers and floats only), so after the write the slice is initialised. The
        // header was written by iceoryx2 (`SnapshotHeader::default`, zero).
        let mut sample = unsafe {
            std::ptr::write_bytes(p, 0, len);
            sample.assume_init()
        };
        // SAFETY: the payload and the header are distinct parts of the sample's chunk.
        let header: *mut SnapshotHeader = sample.user_header_mut();
        fill(unsafe { &mut *header }, sample.payload_mut());
        sample.send().map_err(|source| Error::Send {
            service: self.snapshot_service.clone(),
            source,
        })
    }

    /// Rings the bell after a [`WorldPorts::publish`]: every waiting agent wakes.
    pub fn ring(&self) -> Result<(), Error> {
        self.bell.ring().map(|_| ())
    }
}

/// An agent's ports.
pub struct AgentPorts {
    /// Publishes this robot's state.
    pub state: Publisher<ipc::Service, AgentState, ()>,
    /// Receives snapshots (read them through [`snapshot_view`]).
    pub snapshot: Subscriber<ipc::Service, [Body], SnapshotHeader>,
    /// Tells the world its missing answers may all be in (only the answer that completes them).
    pub ready: Notifier<ipc::Service>,
    /// The run's bell: wait on it for snapshots, count answers on it.
    pub bell: TickBell,
    /// The full names of this robot's `state` shard and of `ready` (for errors).
    state_service: String,
    ready_service: String,
}

impl AgentPorts {
    /// Creates the ports of the agent for robot `robot_id` on `services` (which must hold its
    /// `state` shard, e.g. from [`Services::open_for_robot`]) and opens the run's bell.
    pub fn new(services: &Services, robot_id: u32) -> Result<Self, Error> {
        let shard = state_shard(robot_id);
        let Some(state) = &services.state[shard] else {
            return Err(Error::ShardNotOpen {
                shard,
                robot_id: Some(robot_id),
            });
        };
        let state_service = state.name().as_str().to_string();
        let snapshot_service = services.snapshot.name().as_str();
        let ready_service = services.ready.name().as_str().to_string();
        Ok(Self {
            state: state
                .publisher_builder()
                .max_loaned_samples(1)
                .create()
                .map_err(|source| Error::CreatePublisher {
                    service: state_service.clone(),
                    source,
                })?,
            snapshot: services
                .snapshot
                .subscriber_builder()
                .create()
                .map_err(|source| Error::CreateSubscriber {
                    service: snapshot_service.to_string(),
                    source,
                })?,
            ready: services
                .ready
                .notifier_builder()
                .default_event_id(EVENT_READY)
                .create()
                .map_err(|source| Error::CreateNotifier {
                    service: ready_service.clone(),
                    source,
                })?,
            bell: TickBell::open(&services.space)?,
            state_service,
            ready_service,
        })
    }

    /// Publishes `state`, counts it on the bell, and notifies the world when it completes the
    /// answers the world waits for.
    pub fn send(&self, state: &AgentState) -> Result<(), Error> {
        self.state.send_copy(*state).map_err(|source| Error::Send {
            service: self.state_service.clone(),
            source,
        })?;
        if self.bell.answered() {
            // A missed-deadline error still delivers; there is no deadline on `ready`.
            self.ready.notify().map_err(|source| Error::Notify {
                service: self.ready_service.clone(),
                source,
            })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::{RunSpace, STATE_SHARDS, quiet_logs};

    #[test]
    fn services_open_and_a_clean_stop_leaves_nothing() {
        quiet_logs();
        let space = RunSpace::new(&format!("t{}", std::process::id())).unwrap();
        {
            let node = space.node("world").unwrap();
            let bell = TickBell::create(&space).unwrap();
            let services = Services::open(&space, &node, 20).unwrap();
            let world = WorldPorts::new(&services, bell).unwrap();
            let agent_node = space.node("agent-0").unwrap();
            let agent_services = Services::open_for_robot(&space, &agent_node, 20, 2).unwrap();
            assert_eq!(agent_services.state.iter().flatten().count(), 1);
            let agent = AgentPorts::new(&agent_services, 2).unwrap();
            let e = AgentPorts::new(&agent_services, 3)
                .err()
                .expect("shard 3 is not open");
            assert!(
                matches!(
                    e,
                    Error::ShardNotOpen {
                        shard: 3,
                        robot_id: Some(3)
                    }
                ),
                "{e}"
            );
            let e = WorldPorts::new(&agent_services, TickBell::open(&space).unwrap())
                .err()
                .expect("an agent's services lack shards");
            assert_eq!(e.to_string(), "state shard 0 is not open");
            world
                .publish(|h, bodies| {
                    assert_eq!(bodies.len(), 20, "one body per robot of the run");
                    assert!(bodies.iter().all(|b| *b == ipc_schema::Body::ZERO));
                    h.tick = 7;
                    h.n_bodies = 3;
                    bodies[2].position = [1.5, 2.5];
                })
                .unwrap();
            let got = agent.snapshot.receive().unwrap().expect("snapshot");
            let snap = snapshot_view(&got);
            assert_eq!((snap.tick, snap.n_bodies), (7, 3));
            assert_eq!(snap.bodies().len(), 3);
            assert_eq!(snap.bodies()[2].position, [1.5, 2.5]);
            drop(got);
            let st = AgentState {
                robot_id: 2,
                tick: 7,
                ..AgentState::default()
            };
            agent.send(&st).unwrap();
            let got = world.state[state_shard(2)]
                .receive()
                .unwrap()
                .expect("state");
            assert_eq!(*got.payload(), st);
            assert!(!space.leftovers().is_empty());
        }
        space.remove_all().unwrap();
        assert_eq!(space.leftovers(), Vec::<PathBuf>::new());
    }

    #[test]
    fn states_of_every_shard_reach_the_world() {
        quiet_logs();
        let space = RunSpace::new(&format!("s{}", std::process::id())).unwrap();
        {
            let node = space.node("world").unwrap();
            let bell = TickBell::create(&space).unwrap();
            let services = Services::open(&space, &node, 20).unwrap();
            let world = WorldPorts::new(&services, bell).unwrap();
            assert_eq!(world.state.len(), STATE_SHARDS);
            // Robots 2 and 18 share a shard, robot 3 has another.
            assert_eq!(state_shard(2), state_shard(18));
            assert_ne!(state_shard(2), state_shard(3));
            let mut agents = Vec::new();
            for id in [2u32, 18, 3] {
                let agent_node = space.node(&format!("agent-{id}")).unwrap();
                let agent_services = Services::open_for_robot(&space, &agent_node, 20, id).unwrap();
                let ports = AgentPorts::new(&agent_services, id).unwrap();
                ports
                    .send(&AgentState {
                        robot_id: id,
                        tick: 5,
                        ..AgentState::default()
                    })
                    .unwrap();
                agents.push((agent_node, agent_services, ports));
            }
            let mut got = Vec::new();
            for (k, shard) in world.state.iter().enumerate() {
                while let Some(sample) = shard.receive().unwrap() {
                    assert_eq!(state_shard(sample.robot_id), k, "robot on its own shard");
                    got.push(sample.robot_id);
                }
            }
            got.sort_unstable();
            assert_eq!(got, vec![2, 3, 18]);
        }
        space.remove_all().unwrap();
        assert_eq!(space.leftovers(), Vec::<PathBuf>::new());
    }
}
