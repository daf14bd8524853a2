//! The scenario file as written: its sections, keys, units and defaults (the DC-MRTA paper's
//! setup). Every key is listed in `docs/scenario.md`.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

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
    /// How robots move between cells: free ORCA or the grid protocol.
    pub navigation: NavigationSection,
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
    /// Robots that pause on their own (LoRR 2026's execution delays).
    pub delays: DelaysSection,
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
    /// Number of robots (agent processes); 1..=`ipc_schema::MAX_ROBOTS` (16 384).
    pub count: usize,
    /// Disc radius; metres, > 0 and < 2 cells. Paper: 0.125.
    pub radius_m: f32,
    /// Max speed; m/s, > 0. Paper: 1.
    pub max_speed_mps: f32,
    /// How hard the world brakes a robot whose agent fell silent (`sim.command_timeout_s`);
    /// m/s², > 0. Default 4: a robot at 1 m/s stops within one 0.25 s tick.
    pub max_decel_mps2: f32,
    /// Robots farther than this are not perceived (ORCA's neighbour distance); metres, > 0.
    /// Paper: 7.5.
    pub sensing_radius_m: f32,
    /// MovingAI `.scen` file whose first `count` starts are the robots' start cells (see
    /// [`crate::import::scen`]); relative paths are relative to the scenario file. Empty (the
    /// default): start cells drawn from the seed.
    pub scen: PathBuf,
}

/// How robots navigate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NavMode {
    /// An A* path through free space, followed with ORCA (the paper's navigation; for open
    /// layouts).
    Free,
    /// The decentralized grid protocol (PIBT with a pull rule for dead ends) from cell to
    /// cell, with ORCA as the safety layer (`agent::grid`; for narrow and crowded maps).
    Grid,
}

impl fmt::Display for NavMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NavMode::Free => "free",
            NavMode::Grid => "grid",
        })
    }
}

/// `[navigation]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavigationSection {
    /// `free` (the default) or `grid`. `grid` needs cells wide enough that diagonal
    /// neighbours keep clear: `cell_size_m / √2 > 2 · radius_m`.
    pub mode: NavMode,
}

impl Default for NavigationSection {
    fn default() -> Self {
        Self {
            mode: NavMode::Free,
        }
    }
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
    /// The command watchdog: a robot whose agent has not answered for longer than this keeps
    /// its last command no more and brakes at `robots.max_decel_mps2` to a stop (each miss is
    /// counted in `deadline_misses`); seconds, 0..=60. 0: brake at the first late answer.
    pub command_timeout_s: f64,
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

/// `[delays]`: robots that stop on their own for a while, as the League of Robot Runners 2026
/// delays its agents (`delayConfig`). Every tick each active robot that is not paused starts a
/// pause with probability `1 - exp(-rate_per_s * dt)`; the pause's length is drawn from
/// `min_s..=max_s` (`duration`), and while it lasts the world holds the robot still whatever its
/// agent commands. Draws come from the episode's seed on a stream of their own, in robot order,
/// so lockstep `run` and `sim` pause the same robots at the same ticks. Off by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DelaysSection {
    /// Pauses a robot starts per second of simulated time (a Poisson rate); >= 0, 0 = off.
    pub rate_per_s: f64,
    /// Shortest pause; seconds, >= 0.
    pub min_s: f64,
    /// Longest pause; seconds, >= `min_s` (> 0 when `rate_per_s` > 0), at most 3600.
    pub max_s: f64,
    /// How a pause's length is drawn: `uniform` over `min_s..=max_s`, or `gaussian` (LoRR's
    /// `durationModel`).
    pub duration: PauseDuration,
    /// `gaussian`: the mean, as a fraction of the way from `min_s` to `max_s`; 0..=1.
    pub mean_ratio: f64,
    /// `gaussian`: the standard deviation, as a fraction of `max_s - min_s`; >= 0. Draws are
    /// clamped to `min_s..=max_s`.
    pub std_ratio: f64,
}

/// How a pause's length is drawn (`[delays] duration`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PauseDuration {
    /// Uniform over `min_s..=max_s`.
    Uniform,
    /// Normal around `min_s + mean_ratio * (max_s - min_s)` with standard deviation
    /// `std_ratio * (max_s - min_s)`, clamped to `min_s..=max_s`.
    Gaussian,
}

impl DelaysSection {
    /// Whether robots pause at all.
    pub fn enabled(&self) -> bool {
        self.rate_per_s > 0.0
    }
}

impl Default for DelaysSection {
    fn default() -> Self {
        Self {
            rate_per_s: 0.0,
            min_s: 0.0,
            max_s: 0.0,
            duration: PauseDuration::Uniform,
            mean_ratio: 0.5,
            std_ratio: 0.22,
        }
    }
}

impl Default for ScenarioFile {
    fn default() -> Self {
        Self {
            name: "unnamed".into(),
            seed: 1,
            map: MapSection::default(),
            robots: RobotsSection::default(),
            navigation: NavigationSection::default(),
            orca: OrcaSection::default(),
            sim: SimSection::default(),
            tasks: TasksSection::default(),
            policy: PolicySection::default(),
            failure: FailureSection::default(),
            delays: DelaysSection::default(),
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
            max_decel_mps2: 4.0,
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
            command_timeout_s: 0.0,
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
