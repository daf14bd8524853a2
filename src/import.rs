//! `dcmrta import lorr`: a League of Robot Runners problem becomes a DC-MRTA scenario.
//!
//! The problem is read and checked by `scenario::import::lorr`; this writes three files side by
//! side and loads the result back as a scenario, so an import that succeeds is a scenario that
//! loads:
//!
//! - `OUT.toml`: `map.path` (the problem's map, referenced by a path relative to `OUT.toml`, or
//!   copied beside it as `OUT.map` with `--copy-map`), `robots.count = teamSize`,
//!   `robots.scen`, `tasks.count`, `tasks.window` and `tasks.file`; every other key keeps its
//!   default (`docs/scenario.md`);
//! - `OUT.scen`: the first `teamSize` agent locations as a MovingAI `.scen` (goal = start);
//! - `OUT.tasks.csv`: the tasks as an explicit list (`scenario::task_list`), all released at 0 s:
//!   errands `e0, …, ek` become pickup `e0` → delivery `ek`; single-location (2023) tasks
//!   become visits or pairs (`--single`).
//!
//! `tasks.window`, the open tasks visible at once, is LoRR's revealed pool
//! `ceil(numTasksReveal × teamSize)`, clamped to the runtime's 1..=64.

use std::path::{Component, Path, PathBuf};

use anyhow::{Context, Result, bail};
use scenario::import::lorr::{Problem, SingleLocation};
use scenario::import::scen;
use scenario::{Overrides, Scenario};

/// Most tasks a scenario may hold (`tasks.count`).
pub const MAX_TASKS: usize = 100_000;

/// What to import and where.
#[derive(Clone, Debug)]
pub struct LorrImport {
    /// The problem JSON.
    pub problem: PathBuf,
    /// The scenario to write (`.toml`); the `.scen` and `.tasks.csv` go beside it.
    pub out: PathBuf,
    /// Keep only the first this many tasks (after mapping); `None`: all, up to [`MAX_TASKS`].
    pub tasks: Option<usize>,
    /// What a single-location task becomes.
    pub single: SingleLocation,
    /// Copy the map beside the scenario instead of referencing it.
    pub copy_map: bool,
    /// Keep only the first this many agents; `None`: all `teamSize` (at most `MAX_ROBOTS`).
    pub robots: Option<usize>,
    /// Start the robots on seeded random free cells instead of the agent file's.
    pub random_starts: Option<u64>,
}

/// What [`lorr`] wrote.
#[derive(Clone, Debug)]
pub struct LorrReport {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The `.scen` of start cells.
    pub scen: PathBuf,
    /// The task list.
    pub task_list: PathBuf,
    /// The map as `map.path` names it (relative to the scenario's folder, or absolute).
    pub map: PathBuf,
    /// Robots (`teamSize`).
    pub robots: usize,
    /// Tasks written.
    pub tasks: usize,
    /// Tasks in the problem's task file.
    pub problem_tasks: usize,
    /// `tasks.window`.
    pub window: usize,
    /// Things the user should know (truncations, clamps, dropped errands).
    pub notes: Vec<String>,
}

impl LorrReport {
    /// A few lines for the terminal.
    pub fn human(&self) -> String {
        let mut s = format!(
            "wrote {} ({} robots, {} of {} tasks, window {}, map {})\n  starts  {}\n  tasks   {}",
            self.scenario.display(),
            self.robots,
            self.tasks,
            self.problem_tasks,
            self.window,
            self.map.display(),
            self.scen.display(),
            self.task_list.display()
        );
        for n in &self.notes {
            s.push_str("\n  note    ");
            s.push_str(n);
        }
        s.push_str(&format!(
            "\n  run it  dcmrta sim {}",
            self.scenario.display()
        ));
        s
    }
}

/// Imports `opts.problem` into `opts.out` (see the module doc).
pub fn lorr(opts: &LorrImport) -> Result<LorrReport> {
    if opts.out.extension().and_then(|e| e.to_str()) != Some("toml") {
        bail!(
            "--out {}: the scenario file must end in .toml",
            opts.out.display()
        );
    }
    let defaults = scenario::ScenarioFile::default();
    let problem = Problem::load_starting(
        &opts.problem,
        defaults.map.cell_size_m,
        opts.robots,
        opts.random_starts,
    )?;
    let mut notes = Vec::new();
    if let Some(seed) = opts.random_starts {
        notes.push(format!(
            "starts drawn at random (--random-starts {seed}), not the problem's: {} was not read",
            problem.agent_path.display()
        ));
    }
    if problem.team_size < problem.problem_team_size {
        notes.push(format!(
            "robots capped by --robots: the first {} of teamSize {}",
            problem.team_size, problem.problem_team_size
        ));
    }
    if let Some(size) = problem.agent_size {
        notes.push(format!(
            "agentSize = {size} cells is not used: robots have the scenario's radius ({} m on {} m cells)",
            defaults.robots.radius_m, defaults.map.cell_size_m
        ));
    }
    let delays = match &problem.delay_config {
        Some(d) => delays_section(d, &defaults, &mut notes)?,
        None => String::new(),
    };
    let mut pairs = problem.pickup_delivery(opts.single);
    let problem_tasks = problem.tasks.len();
    if problem.single_location_tasks() {
        notes.push(match opts.single {
            SingleLocation::Visit => {
                "single-location (2023) tasks: each is a visit, pickup and delivery at its cell".into()
            }
            SingleLocation::Pair => format!(
                "single-location (2023) tasks: paired consecutively, {} tasks from {problem_tasks} locations",
                pairs.len()
            ),
        });
    }
    let keep = opts.tasks.unwrap_or(MAX_TASKS).min(MAX_TASKS);
    if keep == 0 {
        bail!("--tasks must be at least 1");
    }
    if pairs.len() > keep {
        notes.push(format!(
            "kept the first {keep} of {} tasks{}",
            pairs.len(),
            if opts.tasks.is_none() {
                " (the most a scenario holds; --tasks N keeps fewer)"
            } else {
                ""
            }
        ));
        pairs.truncate(keep);
    }
    // Counted over the tasks kept (a multi-errand task gives one pair; single-location tasks
    // have no intermediate errands).
    let dropped_errands: usize = problem
        .tasks
        .iter()
        .take(pairs.len())
        .map(|t| t.errands.len().saturating_sub(2))
        .sum();
    if dropped_errands > 0 {
        notes.push(format!(
            "{dropped_errands} intermediate errands dropped (a task is pickup at its first errand, delivery at its last)"
        ));
    }
    if pairs.is_empty() {
        bail!(
            "{}: no pickup-and-delivery task results from its {problem_tasks} tasks",
            problem.task_path.display()
        );
    }
    let revealed = problem.revealed_tasks();
    let window = revealed.clamp(1, ipc_schema::MAX_OPEN_TASKS);
    if window != revealed {
        notes.push(format!(
            "tasks.window = {window}: LoRR reveals {revealed} tasks, the runtime shows at most {}",
            ipc_schema::MAX_OPEN_TASKS
        ));
    }

    let dir = match opts.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stem = opts
        .out
        .file_stem()
        .and_then(|s| s.to_str())
        .context("--out needs a file name")?
        .to_owned();
    let scen_path = dir.join(format!("{stem}.scen"));
    let tasks_path = dir.join(format!("{stem}.tasks.csv"));
    let map_ref = if opts.copy_map {
        let copy = dir.join(format!("{stem}.map"));
        std::fs::copy(&problem.map_path, &copy).with_context(|| {
            format!(
                "cannot copy {} to {}",
                problem.map_path.display(),
                copy.display()
            )
        })?;
        PathBuf::from(format!("{stem}.map"))
    } else {
        relative_path(&problem.map_path, &dir)
    };
    let map = &problem.map;
    let map_name = problem
        .map_path
        .file_name()
        .map_or_else(|| "map".into(), |n| n.to_string_lossy().into_owned());
    let agents: Vec<_> = problem.starts.iter().map(|&c| (c, c, 0.0)).collect();
    write(
        &scen_path,
        &scen::render(&map_name, map.width, map.height, &agents),
    )?;
    let listed: Vec<_> = pairs.iter().map(|&(o, d)| (o, d, 0.0)).collect();
    let comment = format!(
        "Tasks of the League of Robot Runners problem {} (task file {}), imported by `dcmrta import lorr`.\nCells (col, row); LoRR location = row*{}+col.",
        problem.path.display(),
        problem.task_path.display(),
        map.width
    );
    write(&tasks_path, &scenario::task_list::render(&comment, &listed))?;
    let toml = format!(
        "# Imported by `dcmrta import lorr` from the League of Robot Runners problem\n\
         # {problem} (see docs/interop.md). Every key not set here keeps its default\n\
         # (docs/scenario.md).\n\
         name = {name}\n\
         seed = 1\n\
         \n\
         [map]\n\
         path = {map}\n\
         \n\
         [robots]\n\
         # teamSize; the first teamSize locations of {agents}\n\
         count = {robots}\n\
         scen = {scen}\n\
         \n\
         [navigation]\n\
         # A grid world: robots move cell to cell on the grid protocol (docs/navigation.md).\n\
         mode = \"grid\"\n\
         \n\
         [tasks]\n\
         count = {count}\n\
         # ceil(numTasksReveal x teamSize) = {revealed}, clamped to 1..=64\n\
         window = {window}\n\
         file = {file}\n{delays}",
        problem = problem.path.display(),
        name = toml_string(&stem),
        map = toml_string(&map_ref.to_string_lossy()),
        agents = problem.agent_path.display(),
        robots = problem.team_size,
        scen = toml_string(&format!("{stem}.scen")),
        count = pairs.len(),
        file = toml_string(&format!("{stem}.tasks.csv")),
    );
    write(&opts.out, &toml)?;
    // An import that succeeds is a scenario that loads.
    Scenario::load(&opts.out, &Overrides::default())
        .with_context(|| format!("the imported scenario {} does not load", opts.out.display()))?;
    Ok(LorrReport {
        scenario: opts.out.clone(),
        scen: scen_path,
        task_list: tasks_path,
        map: map_ref,
        robots: problem.team_size,
        tasks: pairs.len(),
        problem_tasks,
        window,
        notes,
    })
}

/// The `[delays]` table for LoRR's `delayConfig` `d` (empty when its robots never pause), and
/// a note of how it maps. A kit step is one cell at top speed (`cell_size / max_speed`
/// seconds), so a per-step probability `p` becomes the rate `-ln(1 - p)` per step and pause
/// lengths in steps become seconds. Refuses what it cannot map, naming the key.
fn delays_section(
    d: &scenario::import::lorr::DelayConfig,
    defaults: &scenario::ScenarioFile,
    notes: &mut Vec<String>,
) -> Result<String> {
    let Some(p) = d.p_delay else {
        bail!("delayConfig.pDelay is missing: cannot tell how often robots pause");
    };
    if !(0.0..1.0).contains(&p) {
        bail!("delayConfig.pDelay = {p}: must be a probability in 0..1");
    }
    if p == 0.0 {
        notes.push("delayConfig.pDelay = 0: robots never pause".into());
        return Ok(String::new());
    }
    let (Some(lo), Some(hi)) = (d.min_delay, d.max_delay) else {
        bail!("delayConfig.minDelay and maxDelay are needed when pDelay > 0");
    };
    if !(lo >= 0.0 && hi >= lo && hi > 0.0) {
        bail!(
            "delayConfig: minDelay = {lo}, maxDelay = {hi}: need 0 <= minDelay <= maxDelay, maxDelay > 0"
        );
    }
    let events = d.event_model.as_deref().unwrap_or("bernoulli");
    let per_robot = match events {
        "bernoulli" => "each robot each step",
        "poisson" => "the same mean rate per robot as LoRR's fleet-wide Poisson stream",
        other => bail!("delayConfig.eventModel = {other:?}: expected \"bernoulli\" or \"poisson\""),
    };
    let duration = d.duration_model.as_deref().unwrap_or("uniform");
    let shape = match duration {
        "uniform" => String::new(),
        "gaussian" => format!(
            "duration = \"gaussian\"\nmean_ratio = {}\nstd_ratio = {}\n",
            d.gauss_mean_ratio.unwrap_or(0.5),
            d.gauss_std_ratio.unwrap_or(0.22)
        ),
        other => {
            bail!("delayConfig.durationModel = {other:?}: expected \"uniform\" or \"gaussian\"")
        }
    };
    let step_s = (defaults.map.cell_size_m / defaults.robots.max_speed_mps) as f64;
    let rate = -(1.0 - p).ln() / step_s;
    notes.push(format!(
        "delayConfig mapped to [delays]: a robot pauses with probability {p} a kit step ({per_robot}; a step is {step_s} s here, one cell at top speed: {rate:.6} pauses/s) for {lo}-{hi} steps ({}-{} s, {duration})",
        lo * step_s,
        hi * step_s
    ));
    Ok(format!(
        "\n[delays]\n# LoRR delayConfig: pDelay {p} per step, {lo}-{hi} steps, {events} events, {duration} lengths;\n\
         # one kit step = {step_s} s (docs/interop.md).\n\
         rate_per_s = {rate}\nmin_s = {}\nmax_s = {}\n{shape}",
        lo * step_s,
        hi * step_s
    ))
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// A TOML basic string: JSON's string escapes (`\"`, `\\`, `\n`, `\uXXXX`, …) are all valid
/// TOML escapes.
fn toml_string(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

/// `target` as a path relative to the folder `from` (both resolved); absolute where either
/// cannot be resolved or they share no folder below the root.
fn relative_path(target: &Path, from: &Path) -> PathBuf {
    let (Ok(t), Ok(f)) = (target.canonicalize(), from.canonicalize()) else {
        return std::path::absolute(target).unwrap_or_else(|_| target.to_path_buf());
    };
    let tc: Vec<Component> = t.components().collect();
    let fc: Vec<Component> = f.components().collect();
    let common = tc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    if common <= 1 {
        // Only the root in common: the absolute path says more than a climb to `/`.
        return t;
    }
    let mut out = PathBuf::new();
    for _ in common..fc.len() {
        out.push("..");
    }
    for c in &tc[common..] {
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_path_climbs_to_the_common_folder() {
        let root = std::env::temp_dir().join(format!("dcmrta-rel-{}", std::process::id()));
        std::fs::create_dir_all(root.join("a/b")).unwrap();
        std::fs::create_dir_all(root.join("maps")).unwrap();
        std::fs::write(root.join("maps/m.map"), "").unwrap();
        assert_eq!(
            relative_path(&root.join("maps/m.map"), &root.join("a/b")),
            PathBuf::from("../../maps/m.map")
        );
        assert_eq!(
            relative_path(&root.join("maps/m.map"), &root.join("maps")),
            PathBuf::from("m.map")
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn toml_strings_escape_quotes_and_backslashes() {
        assert_eq!(toml_string(r#"a"b\c"#), r#""a\"b\\c""#);
    }
}
