//! [`Error`]: the one error type of the crate. Each variant says what failed and on what (run
//! id, path, service name, robot id); where an iceoryx2 or io error is underneath, it is the
//! variant's `source`, returned by [`std::error::Error::source`], so the chain is kept.
//!
//! The message (`Display`) is this level's alone: it does not repeat the source's text, which
//! the printer of the whole chain (`anyhow`'s `{:#}`, as `dcmrta` prints its errors) adds once.
//! Whoever prints one with `{e}` alone sees no cause.

use std::fmt;
use std::io;
use std::path::PathBuf;

use iceoryx2::node::{NodeCreationFailure, NodeListFailure};
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::SemanticStringError;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::service_name::ServiceNameError;

/// What failed in the transport layer. `Send + Sync + 'static`, so `?` converts it into
/// `anyhow::Error` or `Box<dyn std::error::Error + Send + Sync>`.
#[derive(Debug)]
pub enum Error {
    /// A run id that is not 1–24 characters of `[a-z0-9-]` ([`crate::RunSpace::new`]).
    RunId {
        /// The refused id.
        run_id: String,
    },
    /// The base folder of this user's runs is not a private folder of ours (another user's, a
    /// symlink, a file, or open to others): nothing is created in it.
    UnsafeRunSpace {
        /// The base folder.
        path: std::path::PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// iceoryx2 refuses `name` as a node name.
    NodeName {
        /// The refused name.
        name: String,
        /// iceoryx2's reason.
        source: SemanticStringError,
    },
    /// Creating the node `name` failed.
    CreateNode {
        /// The node's name.
        name: String,
        /// iceoryx2's reason.
        source: NodeCreationFailure,
    },
    /// Listing the nodes of run `run_id` failed.
    ListNodes {
        /// The run.
        run_id: String,
        /// iceoryx2's reason.
        source: NodeListFailure,
    },
    /// iceoryx2 refuses `service` as a service name.
    ServiceName {
        /// The refused name.
        service: String,
        /// iceoryx2's reason.
        source: ServiceNameError,
    },
    /// Opening (or creating) the publish-subscribe service `service` failed.
    OpenPubSub {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenOrCreateError,
    },
    /// Opening the publish-subscribe service `service` of a live run, without creating it,
    /// failed (a watcher: [`crate::Watcher`]).
    OpenExisting {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason (`DoesNotExist` once the run's world is gone).
        source: PublishSubscribeOpenError,
    },
    /// Receiving from the publish-subscribe service `service` failed.
    Receive {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: ReceiveError,
    },
    /// Opening (or creating) the event service `service` failed.
    OpenEvent {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: EventOpenOrCreateError,
    },
    /// `state` shard `shard` is not open in the [`crate::Services`] the ports were made from.
    ShardNotOpen {
        /// The shard.
        shard: usize,
        /// The robot whose shard it is, for an agent's ports.
        robot_id: Option<u32>,
    },
    /// Creating a publisher on `service` failed.
    CreatePublisher {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: PublisherCreateError,
    },
    /// Creating a subscriber on `service` failed.
    CreateSubscriber {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: SubscriberCreateError,
    },
    /// Creating a listener on `service` failed.
    CreateListener {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: ListenerCreateError,
    },
    /// Creating a notifier on `service` failed.
    CreateNotifier {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: NotifierCreateError,
    },
    /// Loaning a sample from the publisher on `service` failed.
    Loan {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: LoanError,
    },
    /// Sending a sample on `service` failed.
    Send {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: SendError,
    },
    /// Notifying on the event service `service` failed.
    Notify {
        /// The service's full name.
        service: String,
        /// iceoryx2's reason.
        source: NotifierNotifyError,
    },
    /// Run `run_id` already has a live world (process `pid`): its bell is not taken over.
    BellLiveWorld {
        /// The run.
        run_id: String,
        /// The live world's process.
        pid: u32,
    },
    /// The file at `path` is `len` bytes, too short for a tick bell.
    BellTooShort {
        /// The bell's file.
        path: PathBuf,
        /// Its length.
        len: u64,
    },
    /// The tick bell at `path` is not initialised yet (its world is still making it).
    BellUninitialised {
        /// The bell's file.
        path: PathBuf,
    },
    /// The tick bell at `path` has another layout version than this build.
    BellVersion {
        /// The bell's file.
        path: PathBuf,
        /// The version found in it.
        version: u32,
    },
    /// An agent's bell was asked to ring: only the world rings.
    BellNotOwner {
        /// The bell's file.
        path: PathBuf,
    },
    /// `FUTEX_WAKE` on the tick bell at `path` failed.
    BellWake {
        /// The bell's file.
        path: PathBuf,
        /// The system's reason.
        source: io::Error,
    },
    /// A file operation: cannot `action` `path` (`action` is e.g. "create", "map", "open the
    /// tick bell").
    Io {
        /// What was done, as a verb phrase.
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The system's reason.
        source: io::Error,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::RunId { run_id } => {
                write!(
                    f,
                    "run id {run_id:?}: must be 1-24 characters of a-z, 0-9 and '-'"
                )
            }
            Self::UnsafeRunSpace { path, reason } => write!(
                f,
                "refusing the run space {}: {reason} (it must be a folder of this user, mode 0700; \
                 remove it if it is not yours)",
                path.display()
            ),
            Self::NodeName { name, .. } => write!(f, "node name {name:?}"),
            Self::CreateNode { name, .. } => write!(f, "cannot create node {name}"),
            Self::ListNodes { run_id, .. } => write!(f, "cannot list the nodes of run {run_id}"),
            Self::ServiceName { service, .. } => write!(f, "service name {service:?}"),
            Self::OpenPubSub { service, .. } | Self::OpenEvent { service, .. } => {
                write!(f, "cannot open service {service}")
            }
            Self::Receive { service, .. } => write!(f, "cannot receive from {service}"),
            Self::OpenExisting { service, .. } => {
                write!(f, "cannot open service {service} (is the run's world up?)")
            }
            Self::ShardNotOpen {
                shard,
                robot_id: None,
            } => write!(f, "state shard {shard} is not open"),
            Self::ShardNotOpen {
                shard,
                robot_id: Some(robot_id),
            } => write!(f, "state shard {shard} of robot {robot_id} is not open"),
            Self::CreatePublisher { service, .. } => {
                write!(f, "cannot create a publisher on {service}")
            }
            Self::CreateSubscriber { service, .. } => {
                write!(f, "cannot create a subscriber on {service}")
            }
            Self::CreateListener { service, .. } => {
                write!(f, "cannot create a listener on {service}")
            }
            Self::CreateNotifier { service, .. } => {
                write!(f, "cannot create a notifier on {service}")
            }
            Self::Loan { service, .. } => write!(f, "cannot loan a sample on {service}"),
            Self::Send { service, .. } => write!(f, "cannot send on {service}"),
            Self::Notify { service, .. } => write!(f, "cannot notify on {service}"),
            Self::BellLiveWorld { run_id, pid } => write!(
                f,
                "run {run_id} already has a live world (pid {pid}); stop it, or remove a stale \
                 run with `dcmrta clean --run-id {run_id}`"
            ),
            Self::BellTooShort { path, len } => write!(
                f,
                "{} is {len} bytes, not a tick bell of {}",
                path.display(),
                crate::bell::PAGE
            ),
            Self::BellUninitialised { path } => {
                write!(f, "{} is not initialised yet", path.display())
            }
            Self::BellVersion { path, version } => write!(
                f,
                "{}: tick bell layout version {version}, this build speaks {}",
                path.display(),
                crate::bell::VERSION
            ),
            Self::BellNotOwner { .. } => write!(f, "only the world rings the tick bell"),
            Self::BellWake { path, .. } => write!(f, "FUTEX_WAKE on {}", path.display()),
            Self::Io { action, path, .. } => write!(f, "cannot {action} {}", path.display()),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::NodeName { source, .. } => Some(source),
            Self::CreateNode { source, .. } => Some(source),
            Self::ListNodes { source, .. } => Some(source),
            Self::ServiceName { source, .. } => Some(source),
            Self::OpenPubSub { source, .. } => Some(source),
            Self::OpenEvent { source, .. } => Some(source),
            Self::OpenExisting { source, .. } => Some(source),
            Self::Receive { source, .. } => Some(source),
            Self::CreatePublisher { source, .. } => Some(source),
            Self::CreateSubscriber { source, .. } => Some(source),
            Self::CreateListener { source, .. } => Some(source),
            Self::CreateNotifier { source, .. } => Some(source),
            Self::Loan { source, .. } => Some(source),
            Self::Send { source, .. } => Some(source),
            Self::Notify { source, .. } => Some(source),
            Self::BellWake { source, .. } | Self::Io { source, .. } => Some(source),
            Self::RunId { .. }
            | Self::UnsafeRunSpace { .. }
            | Self::ShardNotOpen { .. }
            | Self::BellLiveWorld { .. }
            | Self::BellTooShort { .. }
            | Self::BellUninitialised { .. }
            | Self::BellVersion { .. }
            | Self::BellNotOwner { .. } => None,
        }
    }
}

// Callers box it or wrap it in `anyhow::Error`: both need these bounds.
const _: () = {
    const fn bounds<T: std::error::Error + Send + Sync + 'static>() {}
    bounds::<Error>()
};

#[cfg(test)]
mod tests {
    use std::error::Error as _;

    use super::*;

    /// The whole chain as `main` prints it (`anyhow`'s `{:#}`).
    fn chain(e: impl std::error::Error + Send + Sync + 'static) -> String {
        format!("{:#}", anyhow::Error::new(e))
    }

    #[test]
    fn messages_name_what_failed_and_the_source_is_kept() {
        let io_text = io::Error::from(io::ErrorKind::NotFound).to_string();
        let e = Error::Io {
            action: "open the tick bell",
            path: PathBuf::from("/dev/shm/dcmrta/x/tick.bell"),
            source: io::Error::from(io::ErrorKind::NotFound),
        };
        // The message is this level's; the cause comes once, from `source()`.
        assert_eq!(
            e.to_string(),
            "cannot open the tick bell /dev/shm/dcmrta/x/tick.bell"
        );
        let source = e.source().expect("an io source");
        assert_eq!(
            source.downcast_ref::<io::Error>().map(io::Error::kind),
            Some(io::ErrorKind::NotFound)
        );
        let whole = chain(e);
        assert_eq!(
            whole,
            format!("cannot open the tick bell /dev/shm/dcmrta/x/tick.bell: {io_text}")
        );
        assert_eq!(whole.matches(&io_text).count(), 1, "{whole}");

        let e = Error::Send {
            service: "dcmrta/x/state-3".into(),
            source: SendError::ConnectionCorrupted,
        };
        assert_eq!(e.to_string(), "cannot send on dcmrta/x/state-3");
        assert_eq!(
            e.source().and_then(|s| s.downcast_ref::<SendError>()),
            Some(&SendError::ConnectionCorrupted)
        );
        let cause = SendError::ConnectionCorrupted.to_string();
        assert_eq!(
            chain(e),
            format!("cannot send on dcmrta/x/state-3: {cause}")
        );

        let e = Error::ShardNotOpen {
            shard: 2,
            robot_id: Some(18),
        };
        assert_eq!(e.to_string(), "state shard 2 of robot 18 is not open");
        assert!(e.source().is_none());

        // `?` into a boxed error keeps the typed value and its chain.
        let boxed: Box<dyn std::error::Error + Send + Sync> = Box::new(e);
        assert!(boxed.downcast_ref::<Error>().is_some());
    }
}
