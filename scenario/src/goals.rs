//! Goal scenarios: every agent has one fixed goal and no tasks, the setting of the reference
//! ORCA experiments (RVO2's `Circle` and `Blocks` examples). They measure the navigation layer
//! alone: steps until every agent is at its goal, the minimum centre distance over the run, and
//! obstacle penetration.
//!
//! A goal scenario is a TOML file with a `[goals]` table instead of `[map]`/`[tasks]`:
//!
//! ```toml
//! name = "circle-250"
//! seed = 1
//! [goals]
//! layout = "circle"   # or "blocks"
//! agents = 250
//! [agents]            # RVO2's agent defaults
//! neighbor_dist_m = 15.0
//! radius_m = 1.5
//! ```
//!
//! Layouts (all lengths in metres, the plane's origin at the centre):
//! - `circle`: `agents` agents evenly on a circle of radius `200 · agents / 250`, each heading
//!   for its antipode; done when every centre is within `goal_tolerance_m` (default: the radius)
//!   of its goal.
//! - `blocks`: 100 agents in four 5 × 5 groups with 10 m spacing at `(±55..±95, ±55..±95)`, each
//!   heading for the opposite corner `(∓75, ∓75)`; four square obstacles spanning `±10..±40`;
//!   done within `goal_tolerance_m` (default 20 m).

use std::fmt;
use std::path::{Path, PathBuf};

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::config::ScenarioError;

/// The goal scenario file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalScenarioFile {
    /// Short name, used in result folders.
    pub name: String,
    /// Seed of the preferred-velocity perturbation and the stuck recovery.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// `[goals]`.
    pub goals: GoalsSection,
    /// `[agents]`.
    #[serde(default)]
    pub agents: AgentsSection,
}

fn default_seed() -> u64 {
    1
}

/// Which reference layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// RVO2's `Circle`: antipodal swaps on a circle.
    Circle,
    /// RVO2's `Blocks`: four groups crossing between four square obstacles.
    Blocks,
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Layout::Circle => "circle",
            Layout::Blocks => "blocks",
        })
    }
}

/// `[goals]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalsSection {
    /// The layout.
    pub layout: Layout,
    /// Number of agents; `circle`: 2..=100 000 (default 250); `blocks`: 100 only.
    #[serde(default)]
    pub agents: Option<usize>,
    /// Time step; seconds, > 0. RVO2's examples: 0.25.
    #[serde(default = "default_dt")]
    pub dt_s: f32,
    /// The episode ends unfinished after this many steps; >= 1.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// An agent is at its goal within this distance; metres, > 0. Default: `circle`: the
    /// radius; `blocks`: 20.
    #[serde(default)]
    pub goal_tolerance_m: Option<f32>,
    /// Largest random perturbation added to each preferred velocity every step (RVO2's Blocks
    /// uses 0.0001 to break perfect symmetry); m/s, >= 0. Default: `circle` 0, `blocks` 0.0001.
    #[serde(default)]
    pub perturbation_mps: Option<f32>,
    /// An agent not at its goal that moved less than `stuck_fraction · max_speed ·
    /// stuck_window_steps · dt` over the last `stuck_window_steps` steps is stuck and gets a
    /// sideways bias for the next window; steps, >= 1.
    #[serde(default = "default_stuck_window")]
    pub stuck_window_steps: u32,
    /// See `stuck_window_steps`; 0..1.
    #[serde(default = "default_stuck_fraction")]
    pub stuck_fraction: f32,
    /// The stuck recovery above, on (default) or off: off, an agent is never given a sideways
    /// bias and the stepper's only departures from plain ORCA are the safety margin and the
    /// separation guard (`[agents]`).
    #[serde(default = "default_stuck_recovery")]
    pub stuck_recovery: bool,
}

fn default_dt() -> f32 {
    0.25
}
fn default_max_steps() -> u64 {
    200_000
}
fn default_stuck_window() -> u32 {
    40
}
fn default_stuck_fraction() -> f32 {
    0.05
}
fn default_stuck_recovery() -> bool {
    true
}

/// `[agents]`: RVO2's per-agent parameters, shared by every agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentsSection {
    /// Neighbours farther than this (centre to centre) are ignored; metres, > 0.
    pub neighbor_dist_m: f32,
    /// At most this many nearest neighbours; 1..=64.
    pub max_neighbors: usize,
    /// Time horizon against agents; seconds, > 0.
    pub time_horizon_s: f32,
    /// Time horizon against obstacles; seconds, >= dt.
    pub time_horizon_obst_s: f32,
    /// Radius; metres, > 0.
    pub radius_m: f32,
    /// Top speed; m/s, > 0.
    pub max_speed_mps: f32,
    /// Preferred speed towards the goal (RVO2's examples: 1, i.e. the unit vector); m/s, > 0
    /// and <= `max_speed_mps`.
    pub preferred_speed_mps: f32,
    /// Added to the radius inside ORCA only (not when measuring separation), so that the small
    /// overlaps ORCA allows when its constraints are infeasible stay clear of real contact;
    /// metres, >= 0 and < the radius. Default 0.1.
    pub safety_margin_m: f32,
    /// After ORCA, limit each velocity so that no step closes more than half of the gap to any
    /// neighbour (bodies then never overlap at a step); false: plain ORCA as in RVO2.
    pub separation_guard: bool,
}

impl Default for AgentsSection {
    fn default() -> Self {
        Self {
            neighbor_dist_m: 15.0,
            max_neighbors: 10,
            time_horizon_s: 10.0,
            time_horizon_obst_s: 10.0,
            radius_m: 1.5,
            max_speed_mps: 2.0,
            preferred_speed_mps: 1.0,
            safety_margin_m: 0.1,
            separation_guard: true,
        }
    }
}

/// A checked goal scenario with its agents placed.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalScenario {
    /// The file it came from.
    pub source: PathBuf,
    /// The file's values.
    pub file: GoalScenarioFile,
    /// Start of every agent; metres.
    pub starts: Vec<Vec2>,
    /// Goal of every agent; metres.
    pub goals: Vec<Vec2>,
    /// Solid obstacle polygons (counter-clockwise in the `(x, y)` plane); metres.
    pub obstacles: Vec<Vec<Vec2>>,
    /// Goal tolerance in effect; metres.
    pub goal_tolerance_m: f32,
    /// Perturbation in effect; m/s.
    pub perturbation_mps: f32,
}

/// True when the TOML text is a goal scenario (has a top-level `[goals]` table).
pub fn is_goal_scenario(text: &str) -> bool {
    toml::from_str::<toml::Table>(text)
        .map(|t| t.contains_key("goals"))
        .unwrap_or(false)
}

impl GoalScenario {
    /// Reads and checks the goal scenario at `path`; `agents` and `seed` override the file.
    pub fn load(
        path: &Path,
        agents: Option<usize>,
        seed: Option<u64>,
    ) -> Result<Self, ScenarioError> {
        let text = crate::text_file::read_text(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path, agents, seed)
    }

    /// Parses goal scenario text; `path` names the file in errors.
    pub fn from_toml(
        text: &str,
        path: &Path,
        agents: Option<usize>,
        seed: Option<u64>,
    ) -> Result<Self, ScenarioError> {
        let mut file: GoalScenarioFile =
            toml::from_str(text).map_err(|e| ScenarioError::Parse {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        if let Some(n) = agents {
            file.goals.agents = Some(n);
        }
        if let Some(s) = seed {
            file.seed = s;
        }
        Self::from_file(file, path)
    }

    /// Checks `file` and places its agents.
    pub fn from_file(file: GoalScenarioFile, path: &Path) -> Result<Self, ScenarioError> {
        let bad = |key: &'static str, message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key,
            message,
        };
        let a = &file.agents;
        let g = &file.goals;
        let positive = |x: f32| x.is_finite() && x > 0.0;
        if !positive(g.dt_s) {
            return Err(bad("goals.dt_s", format!("must be > 0 s, got {}", g.dt_s)));
        }
        if g.max_steps == 0 {
            return Err(bad("goals.max_steps", "must be >= 1".into()));
        }
        if g.stuck_window_steps == 0 {
            return Err(bad("goals.stuck_window_steps", "must be >= 1".into()));
        }
        if !(g.stuck_fraction.is_finite() && (0.0..1.0).contains(&g.stuck_fraction)) {
            return Err(bad(
                "goals.stuck_fraction",
                format!("must be in [0, 1), got {}", g.stuck_fraction),
            ));
        }
        for (key, v) in [
            ("agents.neighbor_dist_m", a.neighbor_dist_m),
            ("agents.time_horizon_s", a.time_horizon_s),
            ("agents.radius_m", a.radius_m),
            ("agents.max_speed_mps", a.max_speed_mps),
            ("agents.preferred_speed_mps", a.preferred_speed_mps),
        ] {
            if !positive(v) {
                return Err(bad(key, format!("must be > 0, got {v}")));
            }
        }
        if !(a.time_horizon_obst_s.is_finite() && a.time_horizon_obst_s >= g.dt_s) {
            return Err(bad(
                "agents.time_horizon_obst_s",
                format!(
                    "must be >= goals.dt_s ({} s), got {}",
                    g.dt_s, a.time_horizon_obst_s
                ),
            ));
        }
        if a.preferred_speed_mps > a.max_speed_mps {
            return Err(bad(
                "agents.preferred_speed_mps",
                format!(
                    "must be <= agents.max_speed_mps ({}), got {}",
                    a.max_speed_mps, a.preferred_speed_mps
                ),
            ));
        }
        if !(1..=64).contains(&a.max_neighbors) {
            return Err(bad(
                "agents.max_neighbors",
                format!("must be in 1..=64, got {}", a.max_neighbors),
            ));
        }
        if !(a.safety_margin_m.is_finite()
            && a.safety_margin_m >= 0.0
            && a.safety_margin_m < a.radius_m)
        {
            return Err(bad(
                "agents.safety_margin_m",
                format!(
                    "must be >= 0 and < agents.radius_m ({}), got {}",
                    a.radius_m, a.safety_margin_m
                ),
            ));
        }
        if let Some(t) = g.goal_tolerance_m
            && !positive(t)
        {
            return Err(bad(
                "goals.goal_tolerance_m",
                format!("must be > 0 m, got {t}"),
            ));
        }
        if let Some(p) = g.perturbation_mps
            && !(p.is_finite() && p >= 0.0)
        {
            return Err(bad(
                "goals.perturbation_mps",
                format!("must be >= 0 m/s, got {p}"),
            ));
        }
        let (starts, goals, obstacles, tolerance, perturbation) = match g.layout {
            Layout::Circle => {
                let n = g.agents.unwrap_or(250);
                if !(2..=100_000).contains(&n) {
                    return Err(bad(
                        "goals.agents",
                        format!("circle takes 2..=100000 agents, got {n}"),
                    ));
                }
                let (s, e) = circle(n);
                (s, e, Vec::new(), a.radius_m, 0.0)
            }
            Layout::Blocks => {
                if let Some(n) = g.agents
                    && n != 100
                {
                    return Err(bad(
                        "goals.agents",
                        format!("blocks has exactly 100 agents, got {n}"),
                    ));
                }
                let (s, e, o) = blocks();
                (s, e, o, 20.0, 1e-4)
            }
        };
        let goal_tolerance_m = g.goal_tolerance_m.unwrap_or(tolerance);
        let perturbation_mps = g.perturbation_mps.unwrap_or(perturbation);
        Ok(Self {
            source: path.to_path_buf(),
            file,
            starts,
            goals,
            obstacles,
            goal_tolerance_m,
            perturbation_mps,
        })
    }

    /// Number of agents.
    pub fn agent_count(&self) -> usize {
        self.starts.len()
    }
}

/// RVO2's Circle: `n` agents on a circle of radius `200 · n / 250` m, goals at the antipodes.
pub fn circle(n: usize) -> (Vec<Vec2>, Vec<Vec2>) {
    let r = 200.0 * n as f32 / 250.0;
    let starts: Vec<Vec2> = (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n as f64;
            Vec2::new((r as f64 * a.cos()) as f32, (r as f64 * a.sin()) as f32)
        })
        .collect();
    let goals = starts.iter().map(|p| -*p).collect();
    (starts, goals)
}

/// RVO2's Blocks: four 5 × 5 groups (10 m spacing) at `(±55..±95, ±55..±95)` heading for the
/// opposite corner, and four squares spanning `±10..±40`.
pub fn blocks() -> (Vec<Vec2>, Vec<Vec2>, Vec<Vec<Vec2>>) {
    let mut starts = Vec::with_capacity(100);
    let mut goals = Vec::with_capacity(100);
    for i in 0..5 {
        for j in 0..5 {
            let (x, y) = (55.0 + i as f32 * 10.0, 55.0 + j as f32 * 10.0);
            for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                starts.push(Vec2::new(sx * x, sy * y));
                goals.push(Vec2::new(-sx * 75.0, -sy * 75.0));
            }
        }
    }
    let square = |sx: f32, sy: f32| {
        let (lo, hi) = (10.0, 40.0);
        // Counter-clockwise in (x, y) before the sign flips; re-oriented by the consumer.
        let mut p = vec![
            Vec2::new(sx * lo, sy * lo),
            Vec2::new(sx * hi, sy * lo),
            Vec2::new(sx * hi, sy * hi),
            Vec2::new(sx * lo, sy * hi),
        ];
        if sx * sy < 0.0 {
            p.reverse();
        }
        p
    };
    let obstacles = vec![
        square(1.0, 1.0),
        square(-1.0, 1.0),
        square(1.0, -1.0),
        square(-1.0, -1.0),
    ];
    (starts, goals, obstacles)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<GoalScenario, ScenarioError> {
        GoalScenario::from_toml(text, Path::new("g.toml"), None, None)
    }

    #[test]
    fn circle_places_antipodal_goals() {
        let s = parse("name = \"c\"\n[goals]\nlayout = \"circle\"\nagents = 8\n").unwrap();
        assert_eq!(s.agent_count(), 8);
        let r = 200.0 * 8.0 / 250.0;
        for (a, b) in s.starts.iter().zip(&s.goals) {
            assert!((a.length() - r).abs() < 1e-4);
            assert!((*a + *b).length() < 1e-4);
        }
        assert_eq!(s.goal_tolerance_m, 1.5);
        assert_eq!(s.perturbation_mps, 0.0);
    }

    #[test]
    fn blocks_has_four_groups_and_four_squares() {
        let s = parse("name = \"b\"\n[goals]\nlayout = \"blocks\"\n").unwrap();
        assert_eq!(s.agent_count(), 100);
        assert_eq!(s.obstacles.len(), 4);
        for (a, b) in s.starts.iter().zip(&s.goals) {
            assert_eq!(a.x.signum(), -b.x.signum());
            assert_eq!(a.y.signum(), -b.y.signum());
            assert!((55.0..=95.0).contains(&a.x.abs()) && (55.0..=95.0).contains(&a.y.abs()));
        }
        assert_eq!(s.goal_tolerance_m, 20.0);
    }

    #[test]
    fn errors_name_the_key() {
        let e = parse("name = \"b\"\n[goals]\nlayout = \"blocks\"\nagents = 7\n").unwrap_err();
        assert!(e.to_string().contains("goals.agents"), "{e}");
        let e = parse("name = \"c\"\n[goals]\nlayout = \"circle\"\n[agents]\nradius_m = -1\n")
            .unwrap_err();
        assert!(e.to_string().contains("agents.radius_m"), "{e}");
        let e = parse("name = \"c\"\n[goals]\nlayout = \"circle\"\nspeed = 1\n").unwrap_err();
        assert!(e.to_string().contains("speed"), "{e}");
    }

    #[test]
    fn detects_goal_scenarios() {
        assert!(is_goal_scenario(
            "name = \"c\"\n[goals]\nlayout = \"circle\"\n"
        ));
        assert!(!is_goal_scenario("name = \"c\"\n[map]\npath = \"x.map\"\n"));
    }
}
