//! [`RunCard`]: what a run's world says about the run, in its root folder, for `dcmrta ls`
//! and clients that look for live runs; and the run's iceoryx2 configuration as a file a client
//! can load ([`RunSpace::write_config_file`]).
//!
//! `<root>/run.card` is a small text file of `key=value` lines (`pid`, `mode`, `robots`,
//! `scenario`); `<root>/iceoryx2.toml` holds the keys of [`RunSpace::config`] that differ from
//! iceoryx2's defaults. The world writes both when its services are up; they go with the run's
//! folder. The folder is private to the user (0700), so they are what the run's own user can
//! read.

use std::path::PathBuf;

use crate::{Error, RunSpace};

/// The file name of the card in a run's root folder.
pub const CARD_FILE: &str = "run.card";

/// The file name of the run's iceoryx2 configuration in its root folder.
pub const CONFIG_FILE: &str = "iceoryx2.toml";

/// The file name of the run's view in its root folder: what a viewer needs besides the
/// snapshots (the map, every task's points, the robots' radius), as JSON written by the world.
pub const VIEW_FILE: &str = "view.json";

/// What the world of a run says about it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunCard {
    /// The world's process id.
    pub pid: u32,
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// Robots of the scenario.
    pub robots: usize,
    /// The scenario's name.
    pub scenario: String,
}

impl RunSpace {
    /// The path of this run's card.
    pub fn card_path(&self) -> PathBuf {
        self.root().join(CARD_FILE)
    }

    /// Writes this run's card (the world, once its services are up).
    pub fn write_card(&self, card: &RunCard) -> Result<(), Error> {
        // Values are one line each: a newline in a scenario name must not start another key.
        let clean = |s: &str| s.replace(['\n', '\r'], " ");
        let text = format!(
            "pid={}\nmode={}\nrobots={}\nscenario={}\n",
            card.pid,
            clean(&card.mode),
            card.robots,
            clean(&card.scenario)
        );
        let path = self.card_path();
        std::fs::write(&path, text).map_err(|source| Error::Io {
            action: "write",
            path,
            source,
        })
    }

    /// The path of this run's iceoryx2 configuration file.
    pub fn config_file_path(&self) -> PathBuf {
        self.root().join(CONFIG_FILE)
    }

    /// Writes [`RunSpace::config`] as an iceoryx2 TOML file (only the keys that differ from
    /// iceoryx2's defaults; its loader fills in the rest), for clients in other languages
    /// (`iceoryx2.config.from_file` in Python).
    pub fn write_config_file(&self) -> Result<(), Error> {
        let text = format!(
            "# The iceoryx2 configuration of DC-MRTA run {id} (docs/clients.md).\n\
             [global]\nroot-path = \"{root}/\"\nprefix = \"{prefix}\"\n\n\
             [global.node]\ncleanup-dead-nodes-on-creation = false\n\
             cleanup-dead-nodes-on-destruction = false\n\n\
             [global.service]\ncleanup-dead-nodes-on-open = false\n",
            id = self.run_id,
            root = self.root().display(),
            prefix = self.prefix(),
        );
        let path = self.config_file_path();
        std::fs::write(&path, text).map_err(|source| Error::Io {
            action: "write",
            path,
            source,
        })
    }

    /// The path of this run's view ([`VIEW_FILE`]).
    pub fn view_path(&self) -> PathBuf {
        self.root().join(VIEW_FILE)
    }

    /// Writes this run's view (the world, before its first tick): `json` as it is, readable
    /// by this user only.
    pub fn write_view(&self, json: &str) -> Result<(), Error> {
        use std::io::Write;
        use std::os::unix::fs::OpenOptionsExt;
        let path = self.view_path();
        std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(0o600)
            .open(&path)
            .and_then(|mut f| f.write_all(json.as_bytes()))
            .map_err(|source| Error::Io {
                action: "write",
                path,
                source,
            })
    }

    /// This run's card; `None` when there is none (no world has come up, or an older one) or
    /// it cannot be read.
    pub fn card(&self) -> Option<RunCard> {
        let text = std::fs::read_to_string(self.card_path()).ok()?;
        let value = |key: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(key)?.strip_prefix('='))
                .map(str::to_string)
        };
        Some(RunCard {
            pid: value("pid")?.parse().ok()?,
            mode: value("mode")?,
            robots: value("robots")?.parse().ok()?,
            scenario: value("scenario")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_card_reads_back_and_one_line_per_value() {
        let space = RunSpace::new(&format!("rc{}", std::process::id())).unwrap();
        std::fs::create_dir_all(space.root()).unwrap();
        assert_eq!(space.card(), None);
        let card = RunCard {
            pid: 42,
            mode: "lockstep".into(),
            robots: 100,
            scenario: "tight-100\nrobots=7".into(),
        };
        space.write_card(&card).unwrap();
        let got = space.card().unwrap();
        assert_eq!((got.pid, got.robots), (42, 100));
        assert_eq!(got.scenario, "tight-100 robots=7");
        space.remove_all().unwrap();
        assert_eq!(space.card(), None);
    }

    #[test]
    fn the_config_file_loads_as_the_runs_config() {
        let space = RunSpace::new(&format!("cf{}", std::process::id())).unwrap();
        std::fs::create_dir_all(space.root()).unwrap();
        space.write_config_file().unwrap();
        let path = space.config_file_path();
        use iceoryx2::prelude::SemanticString as _;
        let file = iceoryx2::prelude::FilePath::new(path.to_str().unwrap().as_bytes()).unwrap();
        let loaded = iceoryx2::config::Config::from_file(&file).unwrap();
        assert_eq!(loaded, space.config());
        space.remove_all().unwrap();
    }
}
