//! Scenario files: TOML, every key documented with unit and range, partial files valid (every
//! section has defaults: the DC-MRTA paper's setup), misspelt keys rejected with their name.
//!
//! Raw input ([`ScenarioFile`]) is parsed and then checked once into a [`Scenario`], which the
//! rest of the runtime trusts; the files it names (`robots.scen`, `tasks.file`) are read and
//! checked against the map then too. Every key is listed in `docs/scenario.md`.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::import::FileError;
use crate::import::scen::Scen;
use crate::map::{Cell, GridMap, MapError};
use crate::task_list::TaskList;
use crate::task_stream::TaskSpec;

mod check;
mod digest;
mod file;
#[cfg(test)]
mod tests;

pub use file::*;

use check::{check, check_against_map, invalid};

/// Overrides from the command line; `None` keeps the file's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--agents N`.
    pub agents: Option<usize>,
    /// `--seed S`.
    pub seed: Option<u64>,
    /// `--policy NAME`.
    pub policy: Option<String>,
    /// `--mode lockstep|realtime`.
    pub mode: Option<Mode>,
    /// `--navigation free|grid`.
    pub navigation: Option<NavMode>,
    /// `--weights W`: attention weights, relative to the working directory (not to the
    /// scenario file); replaces `policy.weights` before the policy is checked.
    pub weights: Option<PathBuf>,
}

/// A checked scenario: every value in range, the map loaded.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The scenario file this came from (for result files).
    pub source: PathBuf,
    /// The checked values, overrides applied, map path made absolute-or-as-given.
    pub file: ScenarioFile,
    /// The loaded map.
    pub map: GridMap,
    /// The robots' start cells from `robots.scen`, `robots.count` of them; `None`: drawn.
    pub starts: Option<Vec<Cell>>,
    /// The tasks from `tasks.file`, `tasks.count` of them; `None`: generated.
    pub task_list: Option<Vec<TaskSpec>>,
}

/// Why a scenario could not be loaded.
#[derive(Debug)]
pub enum ScenarioError {
    /// The file could not be read.
    Io {
        /// The scenario file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// TOML syntax or an unknown/mistyped key; the message names line and key.
    Parse {
        /// The scenario file.
        path: PathBuf,
        /// The parser's message, with line, column and key.
        message: String,
    },
    /// A value out of its range.
    Invalid {
        /// The scenario file.
        path: PathBuf,
        /// The dotted key, e.g. `robots.radius_m`.
        key: &'static str,
        /// What the key requires and what it got.
        message: String,
    },
    /// The map named by `map.path` is bad.
    Map(MapError),
    /// A file named by `robots.scen` or `tasks.file` is bad (the error names file, line, field).
    File(FileError),
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Io { path, source } => {
                write!(f, "scenario {}: cannot read: {source}", path.display())
            }
            ScenarioError::Parse { path, message } => {
                write!(f, "scenario {}: {}", path.display(), message.trim_end())
            }
            ScenarioError::Invalid { path, key, message } => {
                write!(f, "scenario {}: key `{key}`: {message}", path.display())
            }
            ScenarioError::Map(e) => write!(f, "{e}"),
            ScenarioError::File(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

impl From<FileError> for ScenarioError {
    fn from(e: FileError) -> Self {
        ScenarioError::File(e)
    }
}

impl From<MapError> for ScenarioError {
    fn from(e: MapError) -> Self {
        ScenarioError::Map(e)
    }
}

impl Scenario {
    /// Reads, checks and completes the scenario at `path`.
    pub fn load(path: &Path, overrides: &Overrides) -> Result<Self, ScenarioError> {
        let text = crate::text_file::read_text(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path, overrides)
    }

    /// Parses scenario text; `path` names the file in errors and anchors a relative map path.
    pub fn from_toml(
        text: &str,
        path: &Path,
        overrides: &Overrides,
    ) -> Result<Self, ScenarioError> {
        let mut file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        if let Some(n) = overrides.agents {
            file.robots.count = n;
        }
        if let Some(s) = overrides.seed {
            file.seed = s;
        }
        if let Some(p) = &overrides.policy {
            file.policy.name = p.clone();
        }
        if let Some(m) = overrides.mode {
            file.sim.mode = m;
        }
        if let Some(n) = overrides.navigation {
            file.navigation.mode = n;
        }
        if file.map.path.as_os_str().is_empty() {
            return Err(invalid(path, "map.path", "is required".into()));
        }
        if file.map.path.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            file.map.path = base.join(&file.map.path);
        }
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [
            &mut file.policy.weights,
            &mut file.robots.scen,
            &mut file.tasks.file,
        ] {
            if !p.as_os_str().is_empty() && p.is_relative() {
                *p = base.join(&*p);
            }
        }
        if let Some(w) = &overrides.weights {
            file.policy.weights = w.clone();
        }
        check(&file, path)?;
        let map = GridMap::load(&file.map.path, file.map.cell_size_m)?;
        check_against_map(&file, &map, path)?;
        let (starts, task_list) = load_lists(&file, &map)?;
        Ok(Self {
            source: path.to_path_buf(),
            file,
            map,
            starts,
            task_list,
        })
    }

    /// A scenario built in code (tests, generated runs); checked like a file.
    pub fn from_parts(file: ScenarioFile, map: GridMap) -> Result<Self, ScenarioError> {
        check(&file, Path::new("<code>"))?;
        check_against_map(&file, &map, Path::new("<code>"))?;
        let (starts, task_list) = load_lists(&file, &map)?;
        Ok(Self {
            source: PathBuf::from("<code>"),
            file,
            map,
            starts,
            task_list,
        })
    }
}

/// What a policy registry says against a `[policy]` section ([`Scenario::check_policy`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PolicyProblem {
    /// No policy has this name; the message lists the known ones.
    Name(String),
    /// The weights (or their config) could not be loaded; the message names the file.
    Weights(String),
}

impl Scenario {
    /// Asks `registry` whether it can build the policy of `[policy]` (name and weights) and
    /// names the key it refuses (`policy.name` or `policy.weights`) with this scenario's file.
    /// The scenario does not know the policies itself: the binary passes its registry.
    pub fn check_policy(
        &self,
        registry: impl FnOnce(&str, Option<&Path>) -> Result<(), PolicyProblem>,
    ) -> Result<(), ScenarioError> {
        let p = &self.file.policy;
        match registry(&p.name, p.weights_path()) {
            Ok(()) => Ok(()),
            Err(PolicyProblem::Name(m)) => Err(invalid(&self.source, "policy.name", m)),
            Err(PolicyProblem::Weights(m)) => Err(invalid(&self.source, "policy.weights", m)),
        }
    }
}

/// The start cells of `robots.scen` and the tasks of `tasks.file`, each `None` where not set.
type Lists = (Option<Vec<Cell>>, Option<Vec<TaskSpec>>);

/// Reads `robots.scen` and `tasks.file` where set (paths as in `f`).
fn load_lists(f: &ScenarioFile, map: &GridMap) -> Result<Lists, ScenarioError> {
    let starts = if f.robots.scen.as_os_str().is_empty() {
        None
    } else {
        let scen = Scen::load(&f.robots.scen)?;
        Some(scen.starts_on(map, f.robots.count, f.robots.radius_m)?)
    };
    let tasks = if f.tasks.file.as_os_str().is_empty() {
        None
    } else {
        Some(TaskList::load(&f.tasks.file)?.specs_on(map, f.tasks.count)?)
    };
    Ok((starts, tasks))
}
