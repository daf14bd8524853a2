//! [`Services`]: the run's iceoryx2 services, opened with QoS sized for the run's robot count.
//!
//! The services are those of `ipc_schema::service`: `state` in [`STATE_SHARDS`] shards (agents
//! → world), `snapshot` (world → agents) and the `ready` event (agents → world). Their QoS
//! admits the run's robots plus [`PORT_MARGIN`] ports (iceoryx2's defaults of 2–16 fail at a
//! few robots). The world → agents wake-up for a new snapshot is not a service: it is the
//! [`TickBell`](crate::TickBell).

use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use ipc_schema::{AgentState, Body, SnapshotHeader, service};

use crate::{Error, RunSpace};

/// Ports beyond the run's robot count that every service admits (tools, tests, a second world attempt).
pub const PORT_MARGIN: usize = 16;

/// Event id of the `ready` service: the answers the world waits for may all be in.
pub const EVENT_READY: EventId = EventId::new(0);
/// Largest event id of the `ready` service. It uses id 0 only; a small maximum matters because
/// a listener's wait scans one counter per possible id (iceoryx2's default is 255, which made
/// that scan the largest user-space cost of an idle agent's tick when ticks were events too,
/// before the tick bell).
const EVENT_ID_MAX: usize = 1;

/// How many `state` services a run has. Robot `K` publishes on shard `K % STATE_SHARDS`
/// ([`state_shard`]). iceoryx2's `Subscriber::receive` scans the publisher connections from the
/// first one on every call, so draining `N` states from one service costs about `N²/2` scans
/// (at 1000 agents that was 20 ms of the world's time per tick); over `S` shards it is `N²/2S`.
pub const STATE_SHARDS: usize = 16;

/// The `state` shard robot `robot_id` publishes on.
pub fn state_shard(robot_id: u32) -> usize {
    robot_id as usize % STATE_SHARDS
}

/// The name of `state` shard `shard` (`state-3`).
fn state_service(shard: usize) -> String {
    format!("{}-{shard}", service::STATE)
}

/// The bytes of shared memory the world's `snapshot` publisher asks for in a run of `robots`
/// robots. iceoryx2 reserves a sample for every sample each subscriber may hold (one buffered,
/// one borrowed) plus history and loan, and each sample holds every body, so this grows with the
/// square of the robot count: about 0.18 GiB at 1000 robots, 2.3 GiB at 4000. Pages are
/// committed only as samples are written, so the memory used is far less; this is what the
/// segment must be allowed to reach.
pub fn snapshot_segment_bytes(robots: usize) -> u64 {
    let samples = (robots + PORT_MARGIN) as u64 * 2 + 2;
    let sample = (size_of::<SnapshotHeader>() + robots * size_of::<Body>()) as u64;
    samples * sample
}

/// The run's services, opened (or created) with QoS sized for the run's robot count: the `state`
/// shards, `snapshot` and `ready`. (The world → agents wake-up is the [`TickBell`](crate::TickBell).)
pub struct Services {
    /// Agents → world, one service per shard; `None` for the shards not opened
    /// ([`Services::open_for_robot`] opens only its robot's).
    pub state: Vec<Option<PubSubFactory<ipc::Service, AgentState, ()>>>,
    /// World → agents: a header and one body per robot.
    pub snapshot: PubSubFactory<ipc::Service, [Body], SnapshotHeader>,
    /// The run's robot count the services are sized for (the snapshot's slice length).
    pub robots: usize,
    /// Agents → world: ready event.
    pub ready: EventFactory<ipc::Service>,
    pub(crate) space: RunSpace,
}

impl Services {
    /// Opens every service of `space` for a run of `robots` robots through `node`, creating them
    /// if they do not exist (the world, and tools that watch a run).
    pub fn open(space: &RunSpace, node: &Node<ipc::Service>, robots: usize) -> Result<Self, Error> {
        Self::open_shards(space, node, robots, |_| true)
    }

    /// Opens the services an agent for robot `robot_id` of a run of `robots` robots needs: its
    /// own `state` shard and the shared ones.
    pub fn open_for_robot(
        space: &RunSpace,
        node: &Node<ipc::Service>,
        robots: usize,
        robot_id: u32,
    ) -> Result<Self, Error> {
        Self::open_shards(space, node, robots, |k| k == state_shard(robot_id))
    }

    fn open_shards(
        space: &RunSpace,
        node: &Node<ipc::Service>,
        robots: usize,
        wanted: impl Fn(usize) -> bool,
    ) -> Result<Self, Error> {
        let robots = robots.max(1);
        let n = robots + PORT_MARGIN;
        let per_shard = robots.div_ceil(STATE_SHARDS) + PORT_MARGIN;
        // The full name of service `s` of this run, and its iceoryx2 name.
        let name = |s: &str| -> Result<(String, ServiceName), Error> {
            let full = service::name(&space.run_id, s);
            match ServiceName::new(&full) {
                Ok(name) => Ok((full, name)),
                Err(source) => Err(Error::ServiceName {
                    service: full,
                    source,
                }),
            }
        };
        let mut state = Vec::with_capacity(STATE_SHARDS);
        for shard in 0..STATE_SHARDS {
            if !wanted(shard) {
                state.push(None);
                continue;
            }
            let (full, iox) = name(&state_service(shard))?;
            state.push(Some(
                node.service_builder(&iox)
                    .publish_subscribe::<AgentState>()
                    .max_publishers(per_shard)
                    .max_subscribers(2)
                    .max_nodes(per_shard + 2)
                    .history_size(0)
                    .subscriber_max_buffer_size(1)
                    .subscriber_max_borrowed_samples(1)
                    .enable_safe_overflow(true)
                    .open_or_create()
                    .map_err(|source| Error::OpenPubSub {
                        service: full,
                        source,
                    })?,
            ));
        }
        let (full, iox) = name(service::SNAPSHOT)?;
        let snapshot = node
            .service_builder(&iox)
            .publish_subscribe::<[Body]>()
            .user_header::<SnapshotHeader>()
            .max_publishers(2)
            .max_subscribers(n)
            .max_nodes(n + 2)
            .history_size(1)
            .subscriber_max_buffer_size(1)
            .subscriber_max_borrowed_samples(1)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|source| Error::OpenPubSub {
                service: full,
                source,
            })?;
        let (full, iox) = name(service::READY)?;
        let ready = node
            .service_builder(&iox)
            .event()
            .event_id_max_value(EVENT_ID_MAX)
            .max_notifiers(n)
            .max_listeners(2)
            .max_nodes(n + 2)
            .open_or_create()
            .map_err(|source| Error::OpenEvent {
                service: full,
                source,
            })?;
        Ok(Self {
            state,
            snapshot,
            robots,
            ready,
            space: space.clone(),
        })
    }
}
