//! `dcmrta-bridge`: relays one DC-MRTA run between this host's iceoryx2 space and Zenoh, so
//! robots on other hosts take part (docs/multihost.md). One bridge per host:
//!
//! - `host` on the world's host: snapshots out, states in, one relay process per remote robot
//!   (`host.rs`, `relay.rs`);
//! - `join` on each agent host: the run's local space stood in for the world, states out
//!   (`join.rs`).
//!
//! Its own binary (and `dcmrta bridge` starts it), so that world and agent processes stay free
//! of the network stack. What crosses the network is in `wire.rs`, the Zenoh session in
//! `session.rs`.
//!
//! Exit codes: 0 done; 2 bad input or a runtime error (one line on stderr says why).

mod host;
mod join;
mod relay;
mod session;
mod wire;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};

/// `dcmrta-bridge`.
#[derive(Parser)]
#[command(
    version,
    about = "Relays a DC-MRTA run between this host's shared memory and Zenoh"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// Where and how to reach the other hosts.
#[derive(Args)]
struct Net {
    /// The run (its id on every host).
    #[arg(long)]
    run_id: String,
    /// Keeps fleets apart on one network: the first part of every key (like a ROS 2 domain).
    #[arg(long, default_value = "0")]
    domain: String,
    /// Zenoh endpoints to listen on, e.g. tcp/10.0.0.1:7447 (repeatable).
    #[arg(long)]
    listen: Vec<String>,
    /// Zenoh endpoints to connect to, e.g. tcp/10.0.0.1:7447 (repeatable).
    #[arg(long)]
    connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) instead of the defaults (peer mode, no multicast
    /// scouting, the endpoints above): TLS and access control are set there.
    #[arg(long)]
    zenoh_config: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Cmd {
    /// On the world's host: the world's snapshots out, the remote robots' states in.
    Host {
        #[command(flatten)]
        net: Net,
        /// An agent host not heard from this long loses its robots (they fail; their tasks
        /// re-open); seconds.
        #[arg(long, default_value_t = 5.0)]
        link_timeout_s: f64,
    },
    /// On an agent host: the run's space for the local agents, their states out.
    Join {
        #[command(flatten)]
        net: Net,
        /// This host's name in the keys (default: the hostname).
        #[arg(long)]
        host: Option<String>,
        /// Leave when no snapshot arrives this long (at the start, or after one); seconds.
        #[arg(long, default_value_t = 60.0)]
        wait_for_world_s: f64,
    },
    /// (Started by `host`.) Speaks for one remote robot on the world's host.
    #[command(hide = true)]
    Relay {
        #[arg(long)]
        run_id: String,
        #[arg(long)]
        robots: usize,
        #[arg(long)]
        host: String,
        #[arg(long)]
        robot: u32,
    },
}

impl From<Net> for session::Net {
    fn from(n: Net) -> Self {
        Self {
            run_id: n.run_id,
            domain: n.domain,
            listen: n.listen,
            connect: n.connect,
            zenoh_config: n.zenoh_config,
        }
    }
}

/// The hostname, or `host`.
fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "host".into())
}

fn seconds(v: f64, flag: &str) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(v).map_err(|_| anyhow::anyhow!("{flag} {v}: not a duration"))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.cmd {
        Cmd::Host {
            net,
            link_timeout_s,
        } => host::host(&host::HostOptions {
            net: net.into(),
            link_timeout: seconds(link_timeout_s, "--link-timeout-s")?,
        }),
        Cmd::Join {
            net,
            host,
            wait_for_world_s,
        } => join::join(&join::JoinOptions {
            net: net.into(),
            host: host.unwrap_or_else(hostname),
            wait_for_world: seconds(wait_for_world_s, "--wait-for-world-s")?,
        }),
        Cmd::Relay {
            run_id,
            robots,
            host,
            robot,
        } => relay::relay(&run_id, robots, &host, robot),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dcmrta-bridge: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
