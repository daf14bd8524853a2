//! League of Robot Runners (LoRR) problem files (<https://github.com/MAPF-Competition/Start-Kit>,
//! `Input_Output_Format.md`).
//!
//! A problem is a JSON object; the keys read here are `mapFile`, `agentFile`, `taskFile` (paths
//! relative to the JSON file), `teamSize` and `numTasksReveal` (default 1); other keys
//! (`taskAssignmentStrategy`, delay settings, ...) are ignored. The map is a MovingAI grid. The
//! agent and task files start with a count line, then one entry per line; lines starting with
//! `#` are skipped. A location is linearised, `row × width + col`.
//!
//! - Agent file: one location per line, the start of agent *i* on line *i*; the first
//!   `teamSize` are used (the file may hold more).
//! - Task file, 2023 format: one location per line, a task is "visit this cell".
//!   2024 format: a comma-separated list of errand locations, to be visited in order.
//!
//! [`Problem::pickup_delivery`] maps tasks to DC-MRTA pickup-and-delivery pairs: a task of two or
//! more errands `e0, e1, …, ek` becomes pickup at `e0`, delivery at `ek` (intermediate errands are
//! dropped: a DC-MRTA task has exactly two points); a single-location task becomes, per
//! [`SingleLocation`], a visit (pickup and delivery at the same cell) or is paired with the next
//! one.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::import::FileError;
use crate::map::{Cell, GridMap, MapError};

/// The problem JSON as read; other keys are ignored.
#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct ProblemJson {
    map_file: PathBuf,
    agent_file: PathBuf,
    task_file: PathBuf,
    team_size: usize,
    #[serde(default = "one")]
    num_tasks_reveal: f64,
    /// 2026 format: the robots' size in cells (the import keeps the scenario's radius).
    #[serde(default)]
    agent_size: Option<f64>,
    /// 2026 format: random pauses of the robots (mapped to `[delays]`).
    #[serde(default)]
    delay_config: Option<DelayConfig>,
}

/// The 2026 format's `delayConfig` (the import maps it to the scenario's `[delays]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct DelayConfig {
    /// Probability that a robot starts a pause in a step.
    #[serde(default)]
    pub p_delay: Option<f64>,
    /// Shortest pause; steps.
    #[serde(default)]
    pub min_delay: Option<f64>,
    /// Longest pause; steps.
    #[serde(default)]
    pub max_delay: Option<f64>,
    /// `bernoulli` (each agent, each step, with `pDelay`) or `poisson` (a fleet-wide rate of
    /// `teamSize * pDelay` per step).
    #[serde(default)]
    pub event_model: Option<String>,
    /// `uniform` or `gaussian` pause lengths.
    #[serde(default)]
    pub duration_model: Option<String>,
    /// `gaussian`: the mean's place in `[minDelay, maxDelay]`.
    #[serde(default)]
    pub gauss_mean_ratio: Option<f64>,
    /// `gaussian`: the standard deviation as a fraction of `maxDelay - minDelay`.
    #[serde(default)]
    pub gauss_std_ratio: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// One LoRR task: its errand cells in order, and where it was read.
#[derive(Clone, Debug, PartialEq)]
pub struct LorrTask {
    /// 1-based line in the task file.
    pub line: usize,
    /// Errand cells `(col, row)`, to be visited in order; at least one.
    pub errands: Vec<Cell>,
}

/// A loaded LoRR problem, every location checked against the map.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The problem JSON.
    pub path: PathBuf,
    /// The map file (resolved against the JSON's folder).
    pub map_path: PathBuf,
    /// The map.
    pub map: GridMap,
    /// The robots imported: `teamSize`, or fewer when capped ([`Problem::load`]).
    pub team_size: usize,
    /// `teamSize` as the problem file gives it.
    pub problem_team_size: usize,
    /// `numTasksReveal`: the revealed task pool is `numTasksReveal × teamSize` tasks.
    pub num_tasks_reveal: f64,
    /// `agentSize` of the 2026 format (robots' size in cells), if given.
    pub agent_size: Option<f64>,
    /// `delayConfig` of the 2026 format, if given.
    pub delay_config: Option<DelayConfig>,
    /// Start cells of the first `teamSize` agents.
    pub starts: Vec<Cell>,
    /// The agent file.
    pub agent_path: PathBuf,
    /// Every task of the task file, in order.
    pub tasks: Vec<LorrTask>,
    /// The task file.
    pub task_path: PathBuf,
}

/// What becomes of a task with a single location (the 2023 format).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SingleLocation {
    /// Pickup and delivery at that cell: the task is one visit, as in LoRR, and the number of
    /// tasks is kept (the default).
    Visit,
    /// Consecutive single-location tasks `2j`, `2j+1` become one task, pickup at the first and
    /// delivery at the second (an odd last one is dropped); the number of tasks halves.
    Pair,
}

/// Why a LoRR problem could not be loaded.
#[derive(Debug)]
pub enum LorrError {
    /// A problem, agent or task file is bad.
    File(FileError),
    /// The map is bad.
    Map(MapError),
}

impl std::fmt::Display for LorrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LorrError::File(e) => write!(f, "{e}"),
            LorrError::Map(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for LorrError {}

impl From<FileError> for LorrError {
    fn from(e: FileError) -> Self {
        LorrError::File(e)
    }
}

impl From<MapError> for LorrError {
    fn from(e: MapError) -> Self {
        LorrError::Map(e)
    }
}

impl Problem {
    /// Loads the problem at `path` with its map, agents and tasks; `cell_size_m` is the map's
    /// cell edge (metres, > 0), which only matters to the map this returns.
    pub fn load(path: &Path, cell_size_m: f32, robots: Option<usize>) -> Result<Self, LorrError> {
        Self::load_starting(path, cell_size_m, robots, None)
    }

    /// [`Problem::load`], but with `random_starts = Some(seed)` the robots start on distinct
    /// free cells of the map's largest region drawn with `seed` instead of the agent file's
    /// cells (which is then not read: the 2024 kit's `warehouse_large_5000` ships without it).
    pub fn load_starting(
        path: &Path,
        cell_size_m: f32,
        robots: Option<usize>,
        random_starts: Option<u64>,
    ) -> Result<Self, LorrError> {
        const KIND: &str = "lorr problem";
        let text = FileError::read(KIND, path)?;
        let json: ProblemJson = serde_json::from_str(&text).map_err(|e| {
            let full = e.to_string();
            let message = full
                .rfind(" at line ")
                .map_or(full.as_str(), |i| &full[..i])
                .to_owned();
            FileError::at(KIND, path, e.line(), None, message)
        })?;
        let team = robots.map_or(json.team_size, |n| n.min(json.team_size));
        if team == 0 || team > ipc_schema::MAX_ROBOTS {
            let hint = if robots.is_none() && json.team_size > ipc_schema::MAX_ROBOTS {
                format!(
                    "; keep the first N agents with --robots N (N <= {})",
                    ipc_schema::MAX_ROBOTS
                )
            } else {
                String::new()
            };
            return Err(FileError::at(
                KIND,
                path,
                0,
                Some(if robots.is_some() {
                    "--robots"
                } else {
                    "teamSize"
                }),
                format!(
                    "must be in 1..={} (the runtime's robots), got {team}{hint}",
                    ipc_schema::MAX_ROBOTS,
                ),
            )
            .into());
        }
        if !(json.num_tasks_reveal.is_finite() && json.num_tasks_reveal > 0.0) {
            return Err(FileError::at(
                KIND,
                path,
                0,
                Some("numTasksReveal"),
                format!("must be a number > 0, got {}", json.num_tasks_reveal),
            )
            .into());
        }
        let base = path.parent().unwrap_or(Path::new("."));
        let map_path = base.join(&json.map_file);
        let agent_path = base.join(&json.agent_file);
        let task_path = base.join(&json.task_file);
        let map = GridMap::load(&map_path, cell_size_m)?;
        let mut reachable = vec![false; map.width * map.height];
        for (c, r) in map.largest_component() {
            reachable[r * map.width + c] = true;
        }
        let locator = Locator {
            map: &map,
            reachable: &reachable,
        };

        let starts = match random_starts {
            Some(seed) => random_cells(&map, team, seed).ok_or_else(|| {
                FileError::at(
                    KIND,
                    path,
                    0,
                    Some("teamSize"),
                    format!(
                        "{team} robots do not fit on the free cells of the map's largest region"
                    ),
                )
            })?,
            None => Self::agent_starts(&locator, &agent_path, path, team)?,
        };

        let task_lines = counted_lines("lorr tasks", &task_path)?;
        let tasks = task_lines
            .iter()
            .map(|(n, line)| {
                let errands = line
                    .split(',')
                    .map(str::trim)
                    .filter(|t| !t.is_empty())
                    .map(|t| locator.cell("lorr tasks", &task_path, *n, t))
                    .collect::<Result<Vec<_>, _>>()?;
                if errands.is_empty() {
                    return Err(FileError::at(
                        "lorr tasks",
                        &task_path,
                        *n,
                        Some("location"),
                        "a task needs at least one location",
                    ));
                }
                Ok(LorrTask { line: *n, errands })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            path: path.to_path_buf(),
            map_path,
            map,
            team_size: team,
            problem_team_size: json.team_size,
            num_tasks_reveal: json.num_tasks_reveal,
            agent_size: json.agent_size,
            delay_config: json.delay_config,
            starts,
            agent_path,
            tasks,
            task_path,
        })
    }

    /// The first `team` starts of the agent file `agent_path` of the problem at `path`.
    fn agent_starts(
        locator: &Locator,
        agent_path: &Path,
        path: &Path,
        team: usize,
    ) -> Result<Vec<Cell>, LorrError> {
        let map = locator.map;
        let agent_lines = counted_lines("lorr agents", agent_path)?;
        if agent_lines.len() < team {
            return Err(FileError::at(
                "lorr agents",
                agent_path,
                0,
                None,
                format!(
                    "has {} agents, teamSize in {} is {}",
                    agent_lines.len(),
                    path.display(),
                    team
                ),
            )
            .into());
        }
        let mut starts = Vec::with_capacity(team);
        let mut taken = vec![0usize; map.width * map.height];
        for (n, line) in &agent_lines[..team] {
            let token = line.split(',').next().unwrap_or("").trim();
            let cell = locator.cell("lorr agents", agent_path, *n, token)?;
            let idx = cell.1 * map.width + cell.0;
            if taken[idx] > 0 {
                return Err(FileError::at(
                    "lorr agents",
                    agent_path,
                    *n,
                    Some("location"),
                    format!("{token} is also the start on line {}", taken[idx]),
                )
                .into());
            }
            taken[idx] = *n;
            starts.push(cell);
        }

        Ok(starts)
    }

    /// The tasks as `(origin, destination)` cells, in task-file order (see the module doc).
    pub fn pickup_delivery(&self, single: SingleLocation) -> Vec<(Cell, Cell)> {
        let mut out = Vec::with_capacity(self.tasks.len());
        let mut held: Option<Cell> = None;
        for t in &self.tasks {
            match (t.errands.as_slice(), single) {
                ([only], SingleLocation::Visit) => out.push((*only, *only)),
                ([only], SingleLocation::Pair) => match held.take() {
                    Some(first) => out.push((first, *only)),
                    None => held = Some(*only),
                },
                (errands, _) => out.push((errands[0], errands[errands.len() - 1])),
            }
        }
        out
    }

    /// True when every task has a single location (the 2023 task format).
    pub fn single_location_tasks(&self) -> bool {
        self.tasks.iter().all(|t| t.errands.len() == 1)
    }

    /// The revealed task pool as LoRR sizes it: `ceil(numTasksReveal × teamSize)`.
    pub fn revealed_tasks(&self) -> usize {
        (self.num_tasks_reveal * self.team_size as f64).ceil() as usize
    }
}

/// Decodes and checks linearised locations.
struct Locator<'a> {
    map: &'a GridMap,
    reachable: &'a [bool],
}

impl Locator<'_> {
    /// The cell of location `token` (`row × width + col`), free and in the largest region.
    fn cell(
        &self,
        kind: &'static str,
        path: &Path,
        line: usize,
        token: &str,
    ) -> Result<Cell, FileError> {
        let err = |message: String| FileError::at(kind, path, line, Some("location"), message);
        let loc: usize = token
            .parse()
            .map_err(|_| err(format!("not a whole number: {token:?}")))?;
        let (w, h) = (self.map.width, self.map.height);
        if loc >= w * h {
            return Err(err(format!(
                "{loc} is outside the {w}x{h} map (locations are row*{w}+col, < {})",
                w * h
            )));
        }
        let cell = (loc % w, loc / w);
        if !self.map.is_free(cell) {
            return Err(err(format!(
                "{loc} = cell (col {}, row {}) is a blocked cell of the map",
                cell.0, cell.1
            )));
        }
        if !self.reachable[loc] {
            return Err(err(format!(
                "{loc} = cell (col {}, row {}) is free but not connected to the map's largest free region",
                cell.0, cell.1
            )));
        }
        Ok(cell)
    }
}

/// The entry lines of a counted file: `(line number, text)` of the `count` lines after the
/// count line, comments (`#`) and blank lines skipped.
fn counted_lines(kind: &'static str, path: &Path) -> Result<Vec<(usize, String)>, FileError> {
    let text = FileError::read(kind, path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((n, first)) = lines.next() else {
        return Err(FileError::at(
            kind,
            path,
            0,
            Some("count"),
            "the file is empty",
        ));
    };
    let token = first.split(',').next().unwrap_or("").trim();
    let count: usize = token.parse().map_err(|_| {
        FileError::at(
            kind,
            path,
            n,
            Some("count"),
            format!("not a whole number: {token:?}"),
        )
    })?;
    let entries: Vec<(usize, String)> = lines.take(count).map(|(n, l)| (n, l.to_owned())).collect();
    if entries.len() < count {
        return Err(FileError::at(
            kind,
            path,
            n,
            Some("count"),
            format!("says {count} entries, the file has {}", entries.len()),
        ));
    }
    Ok(entries)
}

/// `n` distinct cells of `map`'s largest free region, drawn with `seed` (a seeded shuffle);
/// `None` when the region has fewer.
fn random_cells(map: &GridMap, n: usize, seed: u64) -> Option<Vec<Cell>> {
    use rand::seq::SliceRandom;
    let mut cells = map.largest_component();
    if cells.len() < n {
        return None;
    }
    cells.shuffle(&mut crate::rng::rng_for(seed, RANDOM_STARTS_STREAM));
    cells.truncate(n);
    Some(cells)
}

/// The RNG stream of [`random_cells`].
const RANDOM_STARTS_STREAM: u64 = 0x1077_57a7;

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dcmrta-lorr-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("maps")).unwrap();
        d
    }

    /// A 5x3 map, blocked cell (col 2, row 1) = location 7.
    fn problem(dir: &Path, team: usize, agents: &str, tasks: &str) -> PathBuf {
        std::fs::write(
            dir.join("maps/m.map"),
            "type octile\nheight 3\nwidth 5\nmap\n.....\n..@..\n.....\n",
        )
        .unwrap();
        std::fs::write(dir.join("a.agents"), agents).unwrap();
        std::fs::write(dir.join("t.tasks"), tasks).unwrap();
        let p = dir.join("p.json");
        std::fs::write(
            &p,
            format!(
                "{{\"mapFile\": \"maps/m.map\", \"agentFile\": \"a.agents\", \"taskFile\": \"t.tasks\",\n \"teamSize\": {team}, \"numTasksReveal\": 1.5, \"taskAssignmentStrategy\": \"roundrobin\"}}\n"
            ),
        )
        .unwrap();
        p
    }

    #[test]
    fn locations_are_row_major_and_errands_map_first_to_last() {
        let d = scratch("2024");
        let p = problem(&d, 2, "3\n0\n14\n5\n", "# 2024\n3\n1,13\n10,11,4\n6\n");
        let pr = Problem::load(&p, 0.5, None).unwrap();
        assert_eq!(pr.starts, vec![(0, 0), (4, 2)]);
        assert_eq!(pr.tasks[1].errands, vec![(0, 2), (1, 2), (4, 0)]);
        assert_eq!(pr.tasks[1].line, 4);
        assert_eq!(pr.revealed_tasks(), 3);
        assert!(!pr.single_location_tasks());
        assert_eq!(
            pr.pickup_delivery(SingleLocation::Visit),
            vec![((1, 0), (3, 2)), ((0, 2), (4, 0)), ((1, 1), (1, 1))]
        );
        // --robots keeps the first agents, and the revealed pool shrinks with the team.
        let capped = Problem::load(&p, 0.5, Some(1)).unwrap();
        assert_eq!(capped.starts, vec![(0, 0)]);
        assert_eq!((capped.team_size, capped.problem_team_size), (1, 2));
        assert_eq!(capped.revealed_tasks(), 2);
    }

    #[test]
    fn single_location_tasks_visit_or_pair() {
        let d = scratch("2023");
        let p = problem(&d, 1, "1\n0\n", "3\n1\n13\n4\n");
        let pr = Problem::load(&p, 0.5, None).unwrap();
        assert!(pr.single_location_tasks());
        assert_eq!(
            pr.pickup_delivery(SingleLocation::Visit),
            vec![((1, 0), (1, 0)), ((3, 2), (3, 2)), ((4, 0), (4, 0))]
        );
        assert_eq!(
            pr.pickup_delivery(SingleLocation::Pair),
            vec![((1, 0), (3, 2))]
        );
    }

    #[test]
    fn errors_name_the_file_line_and_field() {
        let d = scratch("errors");
        let load = |team, agents: &str, tasks: &str| {
            let p = problem(&d, team, agents, tasks);
            Problem::load(&p, 0.5, None).unwrap_err().to_string()
        };
        let e = load(1, "1\n7\n", "1\n0\n");
        assert!(
            e.contains("a.agents:2: field `location`: 7 = cell (col 2, row 1) is a blocked"),
            "{e}"
        );
        let e = load(1, "1\n0\n", "2\n1\n15\n");
        assert!(
            e.contains("t.tasks:3: field `location`: 15 is outside the 5x3 map"),
            "{e}"
        );
        let e = load(1, "1\n0\n", "3\n1\n2\n");
        assert!(
            e.contains("t.tasks:1: field `count`: says 3 entries, the file has 2"),
            "{e}"
        );
        let e = load(3, "2\n0\n1\n", "1\n0\n");
        assert!(e.contains("a.agents: has 2 agents, teamSize"), "{e}");
        let e = load(2, "2\n0\n0\n", "1\n0\n");
        assert!(
            e.contains("a.agents:3") && e.contains("also the start on line 2"),
            "{e}"
        );
        let e = load(0, "1\n0\n", "1\n0\n");
        assert!(
            e.contains("p.json: field `teamSize`: must be in 1..=16384"),
            "{e}"
        );
        let e = load(20000, "1\n0\n", "1\n0\n");
        assert!(
            e.contains("got 20000; keep the first N agents with --robots N"),
            "{e}"
        );
        std::fs::write(
            d.join("bad.json"),
            "{\"mapFile\": \"m\",\n \"teamSize\": \"x\"}",
        )
        .unwrap();
        let e = Problem::load(&d.join("bad.json"), 0.5, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("lorr problem ") && e.contains("bad.json:2: invalid type"),
            "{e}"
        );
    }
}
