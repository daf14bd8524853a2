//! [`Error`]: the one error type of the crate, what the agent process
//! ([`crate::process::run_agent`]) can fail with.
//!
//! Each variant says what failed and on what; where an error is underneath (the transport's,
//! iceoryx2's), it is returned by [`std::error::Error::source`] and the message does not repeat
//! it, so a printer of the whole chain (`anyhow`'s `{:#}`) shows every cause once.
//! [`Error::Transport`] is transparent: its message and source are the wrapped error's.

use std::fmt;

use iceoryx2::port::ReceiveError;

/// What the agent process failed with.
#[derive(Debug)]
pub enum Error {
    /// The transport (run space, node, ports) failed.
    Transport(ipc_transport::Error),
    /// The robot id is not one of the scenario's robots.
    UnknownRobot {
        /// The id asked for.
        id: u32,
        /// `robots.count`.
        robots: usize,
    },
    /// The services of run `run_id` did not open within the world timeout (no world, or not
    /// yet); the last attempt's error is the source.
    OpenServices {
        /// The run.
        run_id: String,
        /// Why the last attempt failed.
        source: ipc_transport::Error,
    },
    /// Receiving a snapshot on `service` failed.
    Receive {
        /// The `snapshot` service's full name.
        service: String,
        /// iceoryx2's reason.
        source: ReceiveError,
    },
    /// The world's snapshots have another schema version than this agent.
    SchemaVersion {
        /// The world's.
        world: u32,
        /// This agent's ([`ipc_schema::SCHEMA_VERSION`]).
        agent: u32,
    },
    /// The world runs another scenario (its digest differs from this agent's).
    ScenarioDigest {
        /// The world's scenario digest.
        world: u64,
        /// This agent's.
        agent: u64,
    },
    /// The thread that decides beside the tick (realtime) could not be started.
    DecisionThread {
        /// The operating system's reason.
        source: std::io::Error,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Transport(e) => e.fmt(f),
            Self::UnknownRobot { id, robots } => {
                write!(
                    f,
                    "agent id {id} is outside the scenario's robots 0..{robots}"
                )
            }
            Self::OpenServices { run_id, .. } => {
                write!(f, "cannot open the services of run {run_id}")
            }
            Self::Receive { service, .. } => write!(f, "cannot receive a snapshot on {service}"),
            Self::SchemaVersion { world, agent } => write!(
                f,
                "the world speaks schema version {world}, this agent {agent}"
            ),
            Self::ScenarioDigest { world, agent } => write!(
                f,
                "the world runs another scenario: its digest is {world:016x}, this agent's \
                 {agent:016x} (start every process with the same scenario file and flags)"
            ),
            Self::DecisionThread { .. } => {
                write!(f, "cannot start the thread that decides beside the tick")
            }
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            // Transparent: the wrapped error's own source, not the wrapped error (whose text
            // this message already is).
            Self::Transport(e) => e.source(),
            Self::OpenServices { source, .. } => Some(source),
            Self::Receive { source, .. } => Some(source),
            Self::DecisionThread { source } => Some(source),
            Self::UnknownRobot { .. }
            | Self::SchemaVersion { .. }
            | Self::ScenarioDigest { .. } => None,
        }
    }
}

impl From<ipc_transport::Error> for Error {
    fn from(e: ipc_transport::Error) -> Self {
        Self::Transport(e)
    }
}

// Callers wrap it in `anyhow::Error` or box it: both need these bounds.
const _: () = {
    const fn bounds<T: std::error::Error + Send + Sync + 'static>() {}
    bounds::<Error>()
};

#[cfg(test)]
mod tests {
    use std::io;
    use std::path::PathBuf;

    use super::*;

    /// The whole chain as `main` prints it (`anyhow`'s `{:#}`).
    fn chain(e: impl std::error::Error + Send + Sync + 'static) -> String {
        format!("{:#}", anyhow::Error::new(e))
    }

    #[test]
    fn messages_keep_their_texts_and_each_cause_is_printed_once() {
        assert_eq!(
            Error::UnknownRobot { id: 7, robots: 4 }.to_string(),
            "agent id 7 is outside the scenario's robots 0..4"
        );
        assert_eq!(
            Error::SchemaVersion { world: 3, agent: 4 }.to_string(),
            "the world speaks schema version 3, this agent 4"
        );
        assert_eq!(
            Error::ScenarioDigest {
                world: 0xab,
                agent: 0xcd
            }
            .to_string(),
            "the world runs another scenario: its digest is 00000000000000ab, this agent's \
             00000000000000cd (start every process with the same scenario file and flags)"
        );

        let not_found = io::Error::from(io::ErrorKind::NotFound).to_string();
        let transport = || ipc_transport::Error::Io {
            action: "open the tick bell",
            path: PathBuf::from("/dev/shm/dcmrta/r1/tick.bell"),
            source: io::Error::from(io::ErrorKind::NotFound),
        };
        let e = Error::OpenServices {
            run_id: "r1".into(),
            source: transport(),
        };
        assert_eq!(
            chain(e),
            format!(
                "cannot open the services of run r1: cannot open the tick bell \
                 /dev/shm/dcmrta/r1/tick.bell: {not_found}"
            )
        );
        assert_eq!(
            chain(Error::from(transport())),
            format!("cannot open the tick bell /dev/shm/dcmrta/r1/tick.bell: {not_found}")
        );
    }
}
