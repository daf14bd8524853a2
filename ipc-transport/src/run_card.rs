//! [`RunCard`]: what a run's world says about the run, in its root folder, for `dcmrta ls`
//! and clients that look for live runs.
//!
//! One small text file, `<root>/run.card`, of `key=value` lines (`pid`, `mode`, `robots`,
//! `scenario`), written by the world when its services are up and removed with the run's folder.
//! The folder is private to the user (0700), so the card is what the run's own user can read.

use std::path::PathBuf;

use crate::{Error, RunSpace};

/// The file name of the card in a run's root folder.
pub const CARD_FILE: &str = "run.card";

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
}
