//! The Zenoh session of a bridge: peer mode, multicast scouting off (hosts find each other only
//! through the endpoints given, so two fleets on one network never meet by accident),
//! compressed links (both sides must agree), and the endpoints to listen on and to connect to,
//! e.g. `tcp/10.0.0.1:7447`. A Zenoh configuration
//! file (`--zenoh-config`, JSON5) replaces these defaults whole: that is where TLS and access
//! control are set up (docs/multihost.md).

use std::path::Path;

use anyhow::{Context, Result};
use zenoh::{Config, Session, Wait};

/// Which run a bridge relays and how it reaches the other hosts.
pub struct Net {
    /// The run (its id on every host).
    pub run_id: String,
    /// The fleet's domain (key prefix).
    pub domain: String,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// A Zenoh configuration file replacing the defaults.
    pub zenoh_config: Option<std::path::PathBuf>,
}

impl Net {
    /// The session of `open` for these endpoints.
    pub fn open(&self) -> Result<Session> {
        open(&self.listen, &self.connect, self.zenoh_config.as_deref())
    }

    /// The key prefix of the run ([`crate::wire::prefix`]).
    pub fn prefix(&self) -> String {
        crate::wire::prefix(&self.domain, &self.run_id)
    }
}

/// Opens a session listening on `listen` and connecting to `connect`, or as `config_file` says.
pub fn open(listen: &[String], connect: &[String], config_file: Option<&Path>) -> Result<Session> {
    let config = match config_file {
        Some(path) => Config::from_file(path)
            .map_err(|e| anyhow::anyhow!("{e}"))
            .with_context(|| format!("--zenoh-config {}", path.display()))?,
        None => {
            let mut c = Config::default();
            let set = |c: &mut Config, key: &str, value: String| {
                c.insert_json5(key, &value)
                    .map_err(|e| anyhow::anyhow!("{e}"))
                    .with_context(|| format!("zenoh config {key} = {value}"))
            };
            set(&mut c, "mode", "\"peer\"".into())?;
            set(&mut c, "scouting/multicast/enabled", "false".into())?;
            // Snapshots are mostly an empty grid index: compressed, a fraction crosses.
            set(
                &mut c,
                "transport/unicast/compression/enabled",
                "true".into(),
            )?;
            // A lockstep tick sends every robot's state at once: a deep queue, and a message
            // waits up to 100 ms for room before it is dropped (only a dead link keeps it full).
            set(&mut c, "transport/link/tx/queue/size/data", "16".into())?;
            set(
                &mut c,
                "transport/link/tx/queue/congestion_control/drop/wait_before_drop",
                "100000".into(),
            )?;
            let list = |v: &[String]| {
                format!(
                    "[{}]",
                    v.iter()
                        .map(|e| format!("\"{e}\""))
                        .collect::<Vec<_>>()
                        .join(",")
                )
            };
            set(&mut c, "listen/endpoints", list(listen))?;
            set(&mut c, "connect/endpoints", list(connect))?;
            c
        }
    };
    zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("cannot open the Zenoh session")
}
