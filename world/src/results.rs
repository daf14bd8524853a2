//! Result files of an episode: `summary.json` (one object, keys documented in
//! `docs/outputs.md`) and `tasks.csv` (one row per task). Both hosts write them with this code,
//! so `sim` and `run` results compare byte for byte where they should (the task table and the
//! final positions), and differ only in wall-clock figures.

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::metrics::Violation;
use crate::referee::{Outcome, World};

/// The git revision the binary was built from.
pub const GIT_REV: &str = env!("DCMRTA_GIT_REV");

/// How the episode was hosted and how fast it went.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    /// `sim`, `lockstep` or `realtime`.
    pub mode: String,
    /// The run id (`sim` for in-process runs).
    pub run_id: String,
    /// Wall-clock duration of the tick loop; seconds.
    pub wall_s: f64,
    /// Number of agent processes (or in-process robots) admitted at start.
    pub agents: usize,
    /// Wall-clock duration of every tick (publish → step); milliseconds.
    pub tick_ms: Vec<f64>,
}

/// The `q`-quantile (0..=1) of `v` by nearest rank; 0 for an empty slice.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len());
    s[rank - 1]
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// Scenario name and file.
    pub scenario: String,
    /// The scenario file.
    pub scenario_file: String,
    /// The episode's seed.
    pub seed: u64,
    /// Task-allocation policy.
    pub policy: String,
    /// `sim`, `lockstep` or `realtime`.
    pub mode: String,
    /// Robots in the scenario.
    pub agents: usize,
    /// The map file.
    pub map: String,
    /// `completed`, `timed_out` or `no_robots`.
    pub outcome: String,
    /// Tasks in the episode.
    pub tasks_total: usize,
    /// Delivered tasks.
    pub tasks_delivered: usize,
    /// Tasks unaccounted for (must be 0).
    pub tasks_lost: usize,
    /// Tasks not delivered but still booked (open/booked/carried) at the end.
    pub tasks_undelivered: usize,
    /// Re-openings after a robot failed or released its task.
    pub tasks_reopened: u64,
    /// Time until all tasks were delivered; seconds (null when not completed).
    pub makespan_s: Option<f64>,
    /// Total travel delay: sum over tasks of pickup − claim; seconds.
    pub ttd_s: f64,
    /// Total pickup delay: sum over tasks of pickup − the order's release time (TTD plus the
    /// time tasks waited unclaimed, in the window and before); seconds. Absent (0) in summaries
    /// written before it existed.
    #[serde(default)]
    pub pickup_delay_s: f64,
    /// Delivered tasks per minute of simulated time.
    pub throughput_per_min: f64,
    /// Robot–robot collisions (contact episodes).
    pub collisions_agent_agent: u64,
    /// Robot–map collisions (contact episodes).
    pub collisions_agent_obstacle: u64,
    /// Smallest centre distance of two robots; metres (null if never two were near).
    pub min_separation_m: Option<f32>,
    /// Deepest robot–map overlap; metres.
    pub max_obstacle_penetration_m: f32,
    /// The longest time one busy robot (driving to a pickup or carrying) moved slower than
    /// 0.05 m/s without a break; seconds. Absent (0) in summaries written before it existed.
    #[serde(default)]
    pub max_stall_s: f64,
    /// Robot-seconds busy robots spent slower than 0.05 m/s, summed over robots. Absent (0) in
    /// summaries written before it existed.
    #[serde(default)]
    pub stalled_robot_s: f64,
    /// Pauses robots started on their own (`[delays]`; 0 when off). Absent (0) in summaries
    /// written before it existed.
    #[serde(default)]
    pub pauses: u64,
    /// Robot-seconds robots stood paused (`[delays]`). Absent (0) in summaries written before
    /// it existed.
    #[serde(default)]
    pub paused_robot_s: f64,
    /// Agent answers that missed their deadline.
    pub deadline_misses: u64,
    /// Realtime ticks skipped after the world was stalled. Absent (0) in summaries written
    /// before it existed.
    #[serde(default)]
    pub ticks_skipped: u64,
    /// Violations by kind.
    pub violations: std::collections::BTreeMap<String, u64>,
    /// Robots that failed.
    pub robots_failed: u32,
    /// Mean brain time per tick reported by agents; microseconds.
    pub decision_us_mean: f64,
    /// Ticks simulated.
    pub ticks: u64,
    /// Simulated time; seconds.
    pub sim_time_s: f64,
    /// Wall-clock time of the tick loop; seconds.
    pub wall_s: f64,
    /// Ticks per wall-clock second.
    pub ticks_per_s: f64,
    /// Median wall-clock duration of a tick; milliseconds.
    pub tick_ms_p50: f64,
    /// 99th percentile of the wall-clock duration of a tick; milliseconds.
    pub tick_ms_p99: f64,
    /// The run id.
    pub run_id: String,
    /// Git revision of the binary.
    pub git_rev: String,
}

impl Summary {
    /// The summary of `world` at its current state.
    pub fn of(world: &World, info: &RunInfo) -> Self {
        let s = world.scenario();
        let m = world.metrics();
        let t = world.task_figures();
        let outcome = match world.outcome() {
            Outcome::Running => "interrupted".to_string(),
            o => o.name().to_string(),
        };
        Self {
            scenario: s.file.name.clone(),
            scenario_file: s.source.display().to_string(),
            seed: s.file.seed,
            policy: s.file.policy.name.clone(),
            mode: info.mode.clone(),
            agents: s.file.robots.count,
            map: s.file.map.path.display().to_string(),
            outcome,
            tasks_total: world.book().total(),
            tasks_delivered: t.delivered,
            tasks_lost: t.lost,
            tasks_undelivered: t.undelivered,
            tasks_reopened: m.tasks_reopened,
            makespan_s: t.makespan_s,
            ttd_s: t.ttd_s,
            pickup_delay_s: t.pickup_delay_s,
            throughput_per_min: t.throughput_per_min,
            collisions_agent_agent: m.collisions_agent_agent,
            collisions_agent_obstacle: m.collisions_agent_obstacle,
            min_separation_m: m.min_separation_m.is_finite().then_some(m.min_separation_m),
            max_obstacle_penetration_m: m.max_obstacle_penetration_m,
            max_stall_s: m.max_stall_s,
            stalled_robot_s: m.stalled_robot_s,
            pauses: m.pauses,
            paused_robot_s: m.paused_robot_s,
            deadline_misses: m.deadline_misses,
            ticks_skipped: m.ticks_skipped,
            violations: Violation::ALL
                .iter()
                .map(|v| (v.name().to_string(), m.violations[*v as usize]))
                .collect(),
            robots_failed: m.robots_failed,
            decision_us_mean: if m.decisions > 0 {
                m.decision_us_sum as f64 / m.decisions as f64
            } else {
                0.0
            },
            ticks: world.tick(),
            sim_time_s: world.time_s(),
            wall_s: info.wall_s,
            ticks_per_s: if info.wall_s > 0.0 {
                world.tick() as f64 / info.wall_s
            } else {
                0.0
            },
            tick_ms_p50: quantile(&info.tick_ms, 0.5),
            tick_ms_p99: quantile(&info.tick_ms, 0.99),
            run_id: info.run_id.clone(),
            git_rev: GIT_REV.to_string(),
        }
    }

    /// A short human summary, a few lines.
    pub fn human(&self) -> String {
        let mut s = String::new();
        let makespan = self
            .makespan_s
            .map_or("-".to_string(), |m| format!("{m:.2} s"));
        let _ = writeln!(
            s,
            "{} ({}, {} robots, policy {}, seed {}): {}",
            self.scenario, self.mode, self.agents, self.policy, self.seed, self.outcome
        );
        let _ = writeln!(
            s,
            "  tasks     {}/{} delivered, {} lost, {} re-opened",
            self.tasks_delivered, self.tasks_total, self.tasks_lost, self.tasks_reopened
        );
        let _ = writeln!(
            s,
            "  makespan  {makespan}   TTD {:.1} s   pickup delay {:.1} s   throughput {:.2} tasks/min",
            self.ttd_s, self.pickup_delay_s, self.throughput_per_min
        );
        let _ = writeln!(
            s,
            "  safety    {} robot-robot, {} robot-obstacle collisions, min separation {}",
            self.collisions_agent_agent,
            self.collisions_agent_obstacle,
            self.min_separation_m
                .map_or("-".to_string(), |m| format!("{m:.3} m"))
        );
        let _ = writeln!(
            s,
            "  flow      longest stall {:.1} s, {:.1} stalled robot-s (busy robots below 0.05 m/s){}",
            self.max_stall_s,
            self.stalled_robot_s,
            if self.pauses > 0 {
                format!(
                    "; {} pauses ([delays]), {:.1} paused robot-s",
                    self.pauses, self.paused_robot_s
                )
            } else {
                String::new()
            }
        );
        let violations: u64 = self.violations.values().sum();
        let _ = write!(
            s,
            "  runtime   {} ticks in {:.2} s ({:.0} ticks/s, tick p50 {:.2} ms, p99 {:.2} ms), {} deadline misses, {} violations, {} failed",
            self.ticks,
            self.wall_s,
            self.ticks_per_s,
            self.tick_ms_p50,
            self.tick_ms_p99,
            self.deadline_misses,
            violations,
            self.robots_failed
        );
        if self.ticks_skipped > 0 {
            let _ = write!(s, ", {} ticks skipped", self.ticks_skipped);
        }
        s
    }
}

/// `tasks.csv`: header and one row per task, times in seconds with 3 decimals (empty when the
/// event did not happen), points in metres.
pub fn tasks_csv(world: &World) -> String {
    let mut s = String::from(
        "id,origin_x,origin_y,destination_x,destination_y,release_s,claim_s,pickup_s,delivery_s,robot,reopened\n",
    );
    let t = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.3}"));
    for r in world.book().records() {
        let _ = writeln!(
            s,
            "{},{:.3},{:.3},{:.3},{:.3},{},{},{},{},{},{}",
            r.spec.id,
            r.spec.origin.x,
            r.spec.origin.y,
            r.spec.destination.x,
            r.spec.destination.y,
            t(r.release_s),
            t(r.claim_s),
            t(r.pickup_s),
            t(r.delivery_s),
            r.robot.map_or(String::new(), |x| x.to_string()),
            r.reopened
        );
    }
    s
}

/// `positions.csv`: the final pose of every robot (id, status, x, y, vx, vy), full precision,
/// for the lockstep-equivalence check.
pub fn positions_csv(world: &World) -> String {
    let mut s = String::from("id,status,x,y,vx,vy\n");
    for (id, r) in world.robots().iter().enumerate() {
        let _ = writeln!(
            s,
            "{id},{:?},{:?},{:?},{:?},{:?}",
            r.status, r.position.x, r.position.y, r.velocity.x, r.velocity.y
        );
    }
    s
}

/// A result file that could not be written.
#[derive(Debug)]
pub struct WriteError {
    /// The file (or folder) at fault.
    pub path: PathBuf,
    /// The system's reason.
    pub source: io::Error,
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write {}", self.path.display())
    }
}

impl std::error::Error for WriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// Writes `bytes` to `path` as a whole or not at all: into a temporary file beside it, then
/// renamed over it, so a full or read-only disk never leaves a truncated result behind.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(
        ".{}.{}.tmp",
        name.unwrap_or_default(),
        std::process::id()
    ));
    let fail = |source| WriteError {
        path: path.to_path_buf(),
        source,
    };
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        use std::io::Write as _;
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    Ok(())
}

/// Writes `summary.json`, `tasks.csv` and `positions.csv` into `dir` (created if missing),
/// each atomically ([`write_atomically`]).
pub fn write_all(dir: &Path, world: &World, summary: &Summary) -> Result<(), WriteError> {
    std::fs::create_dir_all(dir).map_err(|source| WriteError {
        path: dir.to_path_buf(),
        source,
    })?;
    let json = serde_json::to_string_pretty(summary).expect("a summary serializes");
    write_atomically(&dir.join("summary.json"), (json + "\n").as_bytes())?;
    write_atomically(&dir.join("tasks.csv"), tasks_csv(world).as_bytes())?;
    write_atomically(&dir.join("positions.csv"), positions_csv(world).as_bytes())?;
    Ok(())
}

/// Checks before an episode that `dir` (created if missing) takes files: an episode is not run
/// to its end only to find that its results cannot be kept.
pub fn check_writable(dir: &Path) -> Result<(), WriteError> {
    std::fs::create_dir_all(dir).map_err(|source| WriteError {
        path: dir.to_path_buf(),
        source,
    })?;
    let probe = dir.join(format!(".write-check.{}", std::process::id()));
    write_atomically(&probe, b"ok").map_err(|e| WriteError {
        path: dir.to_path_buf(),
        source: e.source,
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_atomic_write_replaces_the_file_whole_or_leaves_it_alone() {
        let dir = std::env::temp_dir().join(format!("dcmrta-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        write_atomically(&path, b"first").unwrap();
        write_atomically(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        // A folder in the way of the rename: the write fails naming the file, the old content
        // stays, no temporary file is left.
        let blocked = dir.join("blocked");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        let e = write_atomically(&blocked, b"x").unwrap_err();
        assert_eq!(e.path, blocked);
        assert!(e.to_string().contains("cannot write"), "{e}");
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(!names.iter().any(|n| n.ends_with(".tmp")), "{names:?}");
        assert!(check_writable(&dir.join("new")).is_ok());
        assert!(check_writable(Path::new("/proc/1/dcmrta-out")).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
