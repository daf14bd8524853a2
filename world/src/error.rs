//! [`Error`]: the one error type of the crate's fallible work outside the referee's own checks
//! (those are [`crate::referee::NoRoom`], [`crate::trajectory::TrajectoryError`]), i.e. what the
//! world process ([`crate::process::run_world`]) can fail with.
//!
//! Each variant says what failed and on what; where an error is underneath (the transport's,
//! iceoryx2's, the system's), it is returned by [`std::error::Error::source`] and the message does
//! not repeat it, so a printer of the whole chain (`anyhow`'s `{:#}`) shows every cause once.
//! [`Error::Transport`] and [`Error::NoRoom`] are transparent: their message and source are the
//! wrapped error's.

use std::fmt;
use std::io;

use iceoryx2::port::ReceiveError;
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};

use crate::referee::NoRoom;

/// What the world process failed with.
#[derive(Debug)]
pub enum Error {
    /// The transport (run space, node, bell, services, ports) failed.
    Transport(ipc_transport::Error),
    /// The map has no room for the scenario's robots.
    NoRoom(NoRoom),
    /// The pidfd watch of the agents' processes cannot be made.
    PidWatch {
        /// The system's reason.
        source: io::Error,
    },
    /// The world's wait set cannot be made.
    CreateWaitSet {
        /// iceoryx2's reason.
        source: WaitSetCreateError,
    },
    /// Attaching `what` to the world's wait set failed.
    Attach {
        /// What was attached ("the ready listener", "the pidfd watch").
        what: &'static str,
        /// iceoryx2's reason.
        source: WaitSetAttachmentError,
    },
    /// Waiting on the world's wait set failed.
    Wait {
        /// iceoryx2's reason.
        source: WaitSetRunError,
    },
    /// Receiving an agent's state on `state` shard `shard` failed.
    Receive {
        /// The shard.
        shard: usize,
        /// iceoryx2's reason.
        source: ReceiveError,
    },
    /// SIGINT or SIGTERM while the agents were joining.
    InterruptedJoining,
    /// Fewer than the needed agents joined within `sim.join_timeout_s`.
    JoinTimeout {
        /// Agents that joined.
        joined: usize,
        /// Agents needed to start.
        needed: usize,
        /// `sim.join_timeout_s`.
        timeout_s: f64,
    },
    /// Writing a result file failed.
    WriteResults {
        /// The file that could not be written, and why.
        source: crate::results::WriteError,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Transport(e) => e.fmt(f),
            Self::NoRoom(e) => e.fmt(f),
            Self::PidWatch { .. } => write!(f, "cannot watch the agents' processes (pidfd)"),
            Self::CreateWaitSet { .. } => write!(f, "cannot create the world's wait set"),
            Self::Attach { what, .. } => write!(f, "cannot attach {what} to the world's wait set"),
            Self::Wait { .. } => write!(f, "waiting on the world's wait set failed"),
            Self::Receive { shard, .. } => {
                write!(f, "cannot receive agent states on state shard {shard}")
            }
            Self::InterruptedJoining => write!(f, "interrupted while agents were joining"),
            Self::JoinTimeout {
                joined,
                needed,
                timeout_s,
            } => write!(
                f,
                "only {joined} of {needed} agents joined within sim.join_timeout_s = {timeout_s} s"
            ),
            Self::WriteResults { source } => write!(f, "result files: {source}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            // Transparent: the wrapped error's own source, not the wrapped error (whose text
            // this message already is).
            Self::Transport(e) => e.source(),
            Self::NoRoom(e) => e.source(),
            Self::PidWatch { source } => Some(source),
            Self::WriteResults { source } => Some(&source.source),
            Self::CreateWaitSet { source } => Some(source),
            Self::Attach { source, .. } => Some(source),
            Self::Wait { source } => Some(source),
            Self::Receive { source, .. } => Some(source),
            Self::InterruptedJoining | Self::JoinTimeout { .. } => None,
        }
    }
}

impl From<ipc_transport::Error> for Error {
    fn from(e: ipc_transport::Error) -> Self {
        Self::Transport(e)
    }
}

impl From<NoRoom> for Error {
    fn from(e: NoRoom) -> Self {
        Self::NoRoom(e)
    }
}

// Callers wrap it in `anyhow::Error` or box it: both need these bounds.
const _: () = {
    const fn bounds<T: std::error::Error + Send + Sync + 'static>() {}
    bounds::<Error>()
};

#[cfg(test)]
mod tests {
    use std::error::Error as _;

    use super::*;
    use std::path::PathBuf;

    /// The whole chain as `main` prints it (`anyhow`'s `{:#}`).
    fn chain(e: impl std::error::Error + Send + Sync + 'static) -> String {
        format!("{:#}", anyhow::Error::new(e))
    }

    #[test]
    fn each_cause_is_printed_once() {
        let io_text = io::Error::from(io::ErrorKind::PermissionDenied).to_string();
        let e = Error::WriteResults {
            source: crate::results::WriteError {
                path: PathBuf::from("/x/out/summary.json"),
                source: io::Error::from(io::ErrorKind::PermissionDenied),
            },
        };
        assert_eq!(
            chain(e),
            format!("result files: cannot write /x/out/summary.json: {io_text}")
        );

        // Transparent: the transport error's message, then its cause, once each.
        let not_found = io::Error::from(io::ErrorKind::NotFound).to_string();
        let e = Error::from(ipc_transport::Error::Io {
            action: "open the tick bell",
            path: PathBuf::from("/dev/shm/dcmrta/x/tick.bell"),
            source: io::Error::from(io::ErrorKind::NotFound),
        });
        assert_eq!(
            chain(e),
            format!("cannot open the tick bell /dev/shm/dcmrta/x/tick.bell: {not_found}")
        );
        let e = Error::from(ipc_transport::Error::RunId {
            run_id: "Bad".into(),
        });
        assert_eq!(
            chain(e),
            "run id \"Bad\": must be 1-24 characters of a-z, 0-9 and '-'"
        );

        let e = Error::JoinTimeout {
            joined: 2,
            needed: 4,
            timeout_s: 1.5,
        };
        assert_eq!(
            e.to_string(),
            "only 2 of 4 agents joined within sim.join_timeout_s = 1.5 s"
        );
        assert!(e.source().is_none());

        let e = Error::from(NoRoom {
            requested: 9,
            available: 3,
        });
        assert!(e.to_string().contains("robots.count"), "{e}");
        assert!(e.source().is_none());
    }
}
