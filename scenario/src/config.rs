//! Scenario files: TOML, every key documented with unit and range, partial files valid (every
//! section has defaults: the DC-MRTA paper's setup), misspelt keys rejected with their name.
//!
//! Raw input ([`ScenarioFile`]) is parsed and then checked once into a [`Scenario`], which the
//! rest of the runtime trusts; the files it names (`robots.scen`, `tasks.file`) are read and
//! checked against the map then too. Every key is listed in `docs/scenario.md`.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::import::FileError;
use crate::import::scen::Scen;
use crate::map::{Cell, GridMap, MapError};
use crate::task_list::TaskList;
use crate::task_stream::TaskSpec;

/// The scenario file as written by the user.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioFile {
    /// Free-form name, copied into every result file.
    pub name: String,
    /// Seed of every random draw of the episode (spawn points, tasks, tie perturbations).
    pub seed: u64,
    /// The static map.
    pub map: MapSection,
    /// The robots.
    pub robots: RobotsSection,
    /// Local collision avoidance.
    pub orca: OrcaSection,
    /// Ticks and deadlines.
    pub sim: SimSection,
    /// The task stream.
    pub tasks: TasksSection,
    /// Task allocation.
    pub policy: PolicySection,
    /// What happens when a robot fails.
    pub failure: FailureSection,
}

/// `[map]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapSection {
    /// MovingAI `.map` file; relative paths are relative to the scenario file.
    pub path: PathBuf,
    /// Edge length of one grid cell; metres, > 0. Paper: 0.5.
    pub cell_size_m: f32,
}

/// `[robots]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotsSection {
    /// Number of robots (agent processes); 1..=1024.
    pub count: usize,
    /// Disc radius; metres, > 0 and < 2 cells. Paper: 0.125.
    pub radius_m: f32,
    /// Max speed; m/s, > 0. Paper: 1.
    pub max_speed_mps: f32,
    /// Robots farther than this are not perceived (ORCA's neighbour distance); metres, > 0.
    /// Paper: 7.5.
    pub sensing_radius_m: f32,
    /// MovingAI `.scen` file whose first `count` starts are the robots' start cells (see
    /// [`crate::import::scen`]); relative paths are relative to the scenario file. Empty (the
    /// default): start cells drawn from the seed.
    pub scen: PathBuf,
}

/// `[orca]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OrcaSection {
    /// Time horizon against other robots; seconds, > 0. Paper: 5.
    pub time_horizon_s: f32,
    /// Time horizon against static obstacles; seconds, > 0.
    pub time_horizon_obst_s: f32,
    /// Number of nearest neighbours considered; 1..=64. Paper: 10.
    pub max_neighbors: usize,
    /// Added to the robot radius inside ORCA (not for contacts), so that ORCA's rare overlaps
    /// under infeasibility stay clear of real contact; metres, >= 0 and < the radius.
    pub safety_margin_m: f32,
    /// After ORCA, limit each robot's velocity so that no tick closes more than half of the gap
    /// between its body and a sensed neighbour's (`agent::orca::SeparationGuard`): bodies of
    /// live robots then never overlap at a tick. Off by default: it costs throughput in dense
    /// runs (docs/navigation.md).
    pub separation_guard: bool,
}

/// How the world paces ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Advance as soon as every live agent answered (deterministic, as fast as possible).
    Lockstep,
    /// Fixed wall-clock period of `dt`; late agents keep their last command.
    Realtime,
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        })
    }
}

/// `[sim]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSection {
    /// Tick length; seconds, > 0. Paper: 0.25.
    pub dt_s: f32,
    /// `lockstep` or `realtime` (multi-process runs; `sim` is always lockstep).
    pub mode: Mode,
    /// How long the world waits for an agent's answer in lockstep mode before counting a
    /// deadline miss; milliseconds, > 0.
    pub deadline_ms: u64,
    /// The episode ends, reported as timed out, at this simulated time; seconds, > 0.
    pub max_time_s: f64,
    /// How long the world waits for all agents to join; seconds, > 0.
    pub join_timeout_s: f64,
    /// The world starts ticking once this many agents joined (0: all of `robots.count`); the
    /// others may join later, mid-run. 0..=robots.count.
    pub min_agents: usize,
    /// Realtime mode only: simulated seconds per wall-clock second (the wall period of a tick
    /// is `dt_s / realtime_factor`); > 0. 1 is real time.
    pub realtime_factor: f64,
}

/// How tasks are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Generator {
    /// Origins and destinations from Gaussian hotspots (the paper's warehouse).
    Hotspots,
    /// Origins and destinations uniform over the reachable free cells.
    Uniform,
}

/// `[tasks]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TasksSection {
    /// Tasks in the episode; 1..=100000. Paper: 500.
    pub count: usize,
    /// Open (released, unbooked) tasks visible at once; 1..=64. Paper: 10.
    pub window: usize,
    /// `hotspots` or `uniform`.
    pub generator: Generator,
    /// Hotspot centres as map cells `[col, row]`. Paper: (11,10), (29,29), (48,16), (48,29),
    /// (4,54).
    pub hotspots: Vec<[f32; 2]>,
    /// Hotspot standard deviation; cells, > 0. Paper: 5.
    pub sigma_cells: f32,
    /// A robot picks up / delivers when its centre is this close to the point; metres, > 0.
    pub arrival_tolerance_m: f32,
    /// Explicit task list (CSV of cells and release times, see [`crate::task_list`]) whose first
    /// `count` tasks replace the generated stream; relative paths are relative to the scenario
    /// file. Empty (the default): tasks drawn by `generator`.
    pub file: PathBuf,
}

/// `[policy]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicySection {
    /// Task-allocation policy of every robot: `nearest`, `regret`, `auction`, `auction-line`,
    /// `lookahead` or `attention`.
    pub name: String,
    /// Weights of the `attention` policy: a `.safetensors` file with its `.json` config beside
    /// it; relative paths are relative to the scenario file. Empty (the default): the shipped
    /// model (`models/attention.*`), built into the binary. Ignored by other policies.
    pub weights: PathBuf,
}

impl PolicySection {
    /// The attention weights to load: `None` for the shipped ones.
    pub fn weights_path(&self) -> Option<&Path> {
        (!self.weights.as_os_str().is_empty()).then_some(self.weights.as_path())
    }
}

/// What stays of a failed robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeadBody {
    /// The body stays where it stopped, as an obstacle others avoid.
    Obstacle,
    /// The body is removed from the world.
    Remove,
}

/// `[failure]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FailureSection {
    /// `obstacle` or `remove`.
    pub dead_body: DeadBody,
}

impl Default for ScenarioFile {
    fn default() -> Self {
        Self {
            name: "unnamed".into(),
            seed: 1,
            map: MapSection::default(),
            robots: RobotsSection::default(),
            orca: OrcaSection::default(),
            sim: SimSection::default(),
            tasks: TasksSection::default(),
            policy: PolicySection::default(),
            failure: FailureSection::default(),
        }
    }
}

impl Default for MapSection {
    fn default() -> Self {
        Self {
            path: PathBuf::new(),
            cell_size_m: 0.5,
        }
    }
}

impl Default for RobotsSection {
    fn default() -> Self {
        Self {
            count: 10,
            radius_m: 0.125,
            max_speed_mps: 1.0,
            sensing_radius_m: 7.5,
            scen: PathBuf::new(),
        }
    }
}

impl Default for OrcaSection {
    fn default() -> Self {
        Self {
            time_horizon_s: 5.0,
            time_horizon_obst_s: 2.0,
            max_neighbors: 10,
            safety_margin_m: 0.05,
            separation_guard: false,
        }
    }
}

impl Default for SimSection {
    fn default() -> Self {
        Self {
            dt_s: 0.25,
            mode: Mode::Lockstep,
            deadline_ms: 2000,
            max_time_s: 7200.0,
            join_timeout_s: 60.0,
            min_agents: 0,
            realtime_factor: 1.0,
        }
    }
}

impl Default for TasksSection {
    fn default() -> Self {
        Self {
            count: 500,
            window: 10,
            generator: Generator::Hotspots,
            hotspots: vec![
                [11.0, 10.0],
                [29.0, 29.0],
                [48.0, 16.0],
                [48.0, 29.0],
                [4.0, 54.0],
            ],
            sigma_cells: 5.0,
            arrival_tolerance_m: 0.25,
            file: PathBuf::new(),
        }
    }
}

impl Default for PolicySection {
    fn default() -> Self {
        Self {
            name: "nearest".into(),
            weights: PathBuf::new(),
        }
    }
}

impl Default for FailureSection {
    fn default() -> Self {
        Self {
            dead_body: DeadBody::Obstacle,
        }
    }
}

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
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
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

    /// A 64-bit digest (FNV-1a) of everything that decides the episode: the checked values with
    /// overrides applied, the map's cells, the start cells and the task list. File paths count
    /// by their file name only, so processes started from other folders agree. Every agent
    /// sends it and the world refuses an agent whose digest differs from its own.
    pub fn digest(&self) -> u64 {
        let mut file = self.file.clone();
        for p in [
            &mut file.map.path,
            &mut file.policy.weights,
            &mut file.robots.scen,
            &mut file.tasks.file,
        ] {
            *p = p.file_name().map(PathBuf::from).unwrap_or_default();
        }
        let mut h = Fnv1a::default();
        h.write(
            serde_json::to_string(&file)
                .expect("a scenario file serializes")
                .as_bytes(),
        );
        let m = &self.map;
        h.write_u64(m.width as u64);
        h.write_u64(m.height as u64);
        h.write(&m.cell_size.to_le_bytes());
        for row in 0..m.height {
            for col in 0..m.width {
                h.write(&[m.is_free((col, row)) as u8]);
            }
        }
        for &(c, r) in self.starts.iter().flatten() {
            h.write_u64(c as u64);
            h.write_u64(r as u64);
        }
        for t in self.task_list.iter().flatten() {
            h.write_u64(t.id as u64);
            for v in [t.origin.x, t.origin.y, t.destination.x, t.destination.y] {
                h.write(&v.to_le_bytes());
            }
            h.write(&t.release_s.to_le_bytes());
        }
        h.0
    }
}

/// FNV-1a, 64 bits: a stable digest (the same on every machine and build).
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.write(&v.to_le_bytes());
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

fn invalid(path: &Path, key: &'static str, message: String) -> ScenarioError {
    ScenarioError::Invalid {
        path: path.to_path_buf(),
        key,
        message,
    }
}

/// Checks that need the map: hotspots inside it, cell size consistent.
fn check_against_map(f: &ScenarioFile, map: &GridMap, path: &Path) -> Result<(), ScenarioError> {
    if f.tasks.generator == Generator::Hotspots && f.tasks.file.as_os_str().is_empty() {
        for (i, h) in f.tasks.hotspots.iter().enumerate() {
            let inside =
                h[0] >= 0.0 && h[1] >= 0.0 && h[0] < map.width as f32 && h[1] < map.height as f32;
            if !inside {
                return Err(invalid(
                    path,
                    "tasks.hotspots",
                    format!(
                        "hotspot {i} at cell [{}, {}] is outside the {}x{} map",
                        h[0], h[1], map.width, map.height
                    ),
                ));
            }
        }
    }
    if map.largest_component().len() < 2 {
        return Err(invalid(
            path,
            "map.path",
            "the map has fewer than two connected free cells".into(),
        ));
    }
    Ok(())
}

fn check(f: &ScenarioFile, path: &Path) -> Result<(), ScenarioError> {
    let positive = |key: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(invalid(path, key, format!("must be a number > 0, got {v}")))
        }
    };
    positive("map.cell_size_m", f.map.cell_size_m as f64)?;
    positive("robots.radius_m", f.robots.radius_m as f64)?;
    positive("robots.max_speed_mps", f.robots.max_speed_mps as f64)?;
    positive("robots.sensing_radius_m", f.robots.sensing_radius_m as f64)?;
    positive("orca.time_horizon_s", f.orca.time_horizon_s as f64)?;
    positive(
        "orca.time_horizon_obst_s",
        f.orca.time_horizon_obst_s as f64,
    )?;
    positive("sim.dt_s", f.sim.dt_s as f64)?;
    positive("sim.deadline_ms", f.sim.deadline_ms as f64)?;
    positive("sim.max_time_s", f.sim.max_time_s)?;
    positive("sim.join_timeout_s", f.sim.join_timeout_s)?;
    positive("sim.realtime_factor", f.sim.realtime_factor)?;
    if f.sim.min_agents > f.robots.count {
        return Err(invalid(
            path,
            "sim.min_agents",
            format!(
                "must be <= robots.count ({}), got {}",
                f.robots.count, f.sim.min_agents
            ),
        ));
    }
    positive("tasks.sigma_cells", f.tasks.sigma_cells as f64)?;
    positive(
        "tasks.arrival_tolerance_m",
        f.tasks.arrival_tolerance_m as f64,
    )?;
    let range = |key: &'static str, v: usize, lo: usize, hi: usize| {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(invalid(
                path,
                key,
                format!("must be in {lo}..={hi}, got {v}"),
            ))
        }
    };
    if !(f.orca.safety_margin_m >= 0.0 && f.orca.safety_margin_m < f.robots.radius_m) {
        return Err(invalid(
            path,
            "orca.safety_margin_m",
            format!(
                "must be >= 0 and < robots.radius_m ({}), got {}",
                f.robots.radius_m, f.orca.safety_margin_m
            ),
        ));
    }
    range("robots.count", f.robots.count, 1, ipc_schema::MAX_ROBOTS)?;
    range("orca.max_neighbors", f.orca.max_neighbors, 1, 64)?;
    range("tasks.count", f.tasks.count, 1, 100_000)?;
    range(
        "tasks.window",
        f.tasks.window,
        1,
        ipc_schema::MAX_OPEN_TASKS,
    )?;
    if f.robots.radius_m >= 2.0 * f.map.cell_size_m {
        return Err(invalid(
            path,
            "robots.radius_m",
            format!(
                "must be < 2 cells ({} m), got {}",
                2.0 * f.map.cell_size_m,
                f.robots.radius_m
            ),
        ));
    }
    if f.tasks.generator == Generator::Hotspots
        && f.tasks.hotspots.is_empty()
        && f.tasks.file.as_os_str().is_empty()
    {
        return Err(invalid(
            path,
            "tasks.hotspots",
            "the hotspots generator needs at least one hotspot".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str) -> Result<Scenario, ScenarioError> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
        Scenario::from_toml(text, &path, &Overrides::default())
    }

    #[test]
    fn the_digest_follows_what_decides_the_episode_and_not_the_folder() {
        let text = "[map]\npath = \"../maps/tight_64.map\"\n";
        let a = load(text).unwrap();
        assert_eq!(a.digest(), load(text).unwrap().digest());
        // The same files reached from another folder: the same digest.
        let other = Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/y.toml");
        let b = Scenario::from_toml(
            "[map]\npath = \"tight_64.map\"\n",
            &other,
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(a.digest(), b.digest());
        // Another seed, another robot count or another map: another digest.
        let seed = Overrides {
            seed: Some(9),
            ..Overrides::default()
        };
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
        let c = Scenario::from_toml(text, &path, &seed).unwrap();
        assert_ne!(a.digest(), c.digest());
        let d = load("[map]\npath = \"../maps/tight_64.map\"\n[robots]\ncount = 11\n").unwrap();
        assert_ne!(a.digest(), d.digest());
        let e = load("[map]\npath = \"../maps/open_64.map\"\n").unwrap();
        assert_ne!(a.digest(), e.digest());
    }

    #[test]
    fn partial_file_takes_the_paper_defaults() {
        let s = load("[map]\npath = \"../maps/tight_64.map\"\n").unwrap();
        assert_eq!(s.file.robots.radius_m, 0.125);
        assert_eq!(s.file.tasks.count, 500);
        assert_eq!(s.file.tasks.window, 10);
        assert_eq!(s.file.sim.dt_s, 0.25);
        assert_eq!(s.map.width, 64);
    }

    #[test]
    fn misspelt_key_is_named_with_its_line() {
        let e = load("[map]\npath = \"../maps/tight_64.map\"\n[robots]\ncount = 3\nradius = 0.2\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.toml") && e.contains("line 5") && e.contains("radius"),
            "{e}"
        );
    }

    #[test]
    fn out_of_range_value_names_the_key() {
        let e = load("[map]\npath = \"../maps/tight_64.map\"\n[robots]\nradius_m = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("robots.radius_m") && e.contains("> 0"), "{e}");
        let e = load("[map]\npath = \"../maps/tight_64.map\"\n[tasks]\nwindow = 65\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("tasks.window"), "{e}");
        let magic =
            load("[map]\npath = \"../maps/tight_64.map\"\n[policy]\nname = \"magic\"\n").unwrap();
        let e = magic
            .check_policy(|name, _| Err(PolicyProblem::Name(format!("unknown policy {name:?}"))))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("policy.name") && e.contains("magic") && e.contains("x.toml"),
            "{e}"
        );
    }

    #[test]
    fn missing_map_names_the_map_file() {
        let e = load("[map]\npath = \"nope.map\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope.map"), "{e}");
        let e = load("seed = 3\n").unwrap_err().to_string();
        assert!(e.contains("map.path"), "{e}");
    }

    #[test]
    fn hotspot_outside_the_map_is_named() {
        let e = load("[map]\npath = \"../maps/empty-32-32.map\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("tasks.hotspots") && e.contains("32x32"), "{e}");
    }

    #[test]
    fn overrides_win_over_the_file() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
        let o = Overrides {
            agents: Some(7),
            seed: Some(42),
            policy: Some("regret".into()),
            mode: Some(Mode::Realtime),
            weights: None,
        };
        let s = Scenario::from_toml("[map]\npath = \"../maps/open_64.map\"\n", &path, &o).unwrap();
        assert_eq!(s.file.robots.count, 7);
        assert_eq!(s.file.seed, 42);
        assert_eq!(s.file.policy.name, "regret");
        assert_eq!(s.file.sim.mode, Mode::Realtime);
    }

    #[test]
    fn a_weights_override_is_what_the_policy_check_sees() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
        let text = "[map]\npath = \"../maps/open_64.map\"\n\
                    [policy]\nname = \"attention\"\nweights = \"missing.safetensors\"\n";
        let s = Scenario::from_toml(text, &path, &Overrides::default()).unwrap();
        assert_eq!(
            s.file.policy.weights,
            path.parent().unwrap().join("missing.safetensors")
        );
        let other = Overrides {
            weights: Some("/nonexistent/w.safetensors".into()),
            ..Overrides::default()
        };
        let s = Scenario::from_toml(text, &path, &other).unwrap();
        let e = s
            .check_policy(|_, w| {
                Err(PolicyProblem::Weights(format!(
                    "{}: missing",
                    w.unwrap().display()
                )))
            })
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/w.safetensors") && e.contains("policy.weights"),
            "{e}"
        );
    }
}
