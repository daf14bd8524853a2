//! [`Watcher`]: a read-only observer of a live run's snapshots, for tools such as
//! `dcmrta watch`. It opens the `snapshot` service the world created (never creates one, so a
//! watcher of a run that is gone finds nothing instead of leaving a service behind), and copies
//! each new snapshot out of shared memory at once: the service lends one sample per subscriber.

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use ipc_schema::{Body, SnapshotBuffer, SnapshotHeader, service};

use crate::{Error, RunSpace};

/// A subscriber to one run's snapshots on a node of its own.
pub struct Watcher {
    subscriber: Subscriber<ipc::Service, [Body], SnapshotHeader>,
    // Dropped after the subscriber (fields drop in order).
    _node: Node<ipc::Service>,
    service: String,
}

impl Watcher {
    /// Opens run `space`'s `snapshot` service on a node named `name`.
    pub fn open(space: &RunSpace, name: &str) -> Result<Self, Error> {
        let node = space.node(name)?;
        let full = service::name(&space.run_id, service::SNAPSHOT);
        let iox = ServiceName::new(&full).map_err(|source| Error::ServiceName {
            service: full.clone(),
            source,
        })?;
        let snapshot = node
            .service_builder(&iox)
            .publish_subscribe::<[Body]>()
            .user_header::<SnapshotHeader>()
            .open()
            .map_err(|source| Error::OpenExisting {
                service: full.clone(),
                source,
            })?;
        let subscriber =
            snapshot
                .subscriber_builder()
                .create()
                .map_err(|source| Error::CreateSubscriber {
                    service: full.clone(),
                    source,
                })?;
        Ok(Self {
            subscriber,
            _node: node,
            service: full,
        })
    }

    /// Copies the newest snapshot published since the last call into `into` (its bodies resized
    /// to the snapshot's); returns false, leaving `into` as it was, when there is none.
    pub fn receive(&self, into: &mut SnapshotBuffer) -> Result<bool, Error> {
        let mut got = false;
        loop {
            let sample = self.subscriber.receive().map_err(|source| Error::Receive {
                service: self.service.clone(),
                source,
            })?;
            let Some(sample) = sample else {
                return Ok(got);
            };
            *into.header = *sample.user_header();
            into.bodies.clear();
            into.bodies.extend_from_slice(sample.payload());
            got = true;
        }
    }
}
