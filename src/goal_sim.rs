//! `dcmrta sim` on a goal scenario (`scenario::goals`: RVO2's Circle and Blocks): the crowd
//! stepper `agent::crowd::Crowd` runs until every agent is at its goal, and `summary.json` gets
//! the steps taken (`ticks`), the minimum centre distance over the run, the deepest obstacle
//! penetration and the speed in agent-steps per CPU-second.

use std::io::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

use agent::crowd::{Crowd, CrowdConfig};
use agent::orca::OrcaParams;
use anyhow::{Context as _, Result};
use scenario::goals::GoalScenario;
use serde::{Deserialize, Serialize};

use crate::progress::{Display, Reporter, Status};

/// `summary.json` of a goal scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalSummary {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub source: String,
    /// `circle` or `blocks`.
    pub layout: String,
    /// Seed of the perturbation and the stuck recovery.
    pub seed: u64,
    /// Agents.
    pub agents: usize,
    /// Threads of phase 1.
    pub threads: usize,
    /// `completed` (every agent at its goal) or `timed_out` (`goals.max_steps` reached).
    pub outcome: String,
    /// Steps taken: to all-at-goal when completed.
    pub ticks: u64,
    /// Simulated time; seconds.
    pub sim_time_s: f64,
    /// Minimum centre distance between two agents at any step; metres.
    pub min_separation_m: f64,
    /// `min_separation_m` over twice the radius (1: touching, below 1: overlapping).
    pub min_separation_ratio: f64,
    /// Body radius; metres.
    pub radius_m: f64,
    /// Margin added inside ORCA; metres.
    pub safety_margin_m: f64,
    /// Whether the separation guard was on.
    pub separation_guard: bool,
    /// Deepest penetration of an agent into a solid obstacle; metres.
    pub max_obstacle_penetration_m: f64,
    /// Agents at their goal at the end.
    pub agents_at_goal: usize,
    /// Agent-steps in which ORCA was infeasible and used LP3.
    pub lp3_agent_steps: u64,
    /// Times an agent was found stuck and recovered.
    pub stuck_recoveries: u64,
    /// Wall time of the stepping; seconds.
    pub wall_s: f64,
    /// CPU time of this process over the stepping (all threads); seconds.
    pub cpu_s: f64,
    /// Agent-steps per CPU-second.
    pub agent_steps_per_cpu_s: f64,
    /// Agent-steps per wall-clock second.
    pub agent_steps_per_wall_s: f64,
}

impl GoalSummary {
    /// A few lines for the terminal.
    pub fn human(&self) -> String {
        format!(
            "{} ({} agents, seed {}): {} in {} steps ({:.1} s simulated)\n  \
             min separation {:.4} m ({:.4} of 2r)   max obstacle penetration {:.4} m\n  \
             at goal {}/{}   LP3 agent-steps {}   stuck recoveries {}\n  \
             {:.2} M agent-steps per CPU-second, {:.2} M per wall second on {} thread(s)",
            self.scenario,
            self.agents,
            self.seed,
            self.outcome,
            self.ticks,
            self.sim_time_s,
            self.min_separation_m,
            self.min_separation_ratio,
            self.max_obstacle_penetration_m,
            self.agents_at_goal,
            self.agents,
            self.lp3_agent_steps,
            self.stuck_recoveries,
            self.agent_steps_per_cpu_s / 1e6,
            self.agent_steps_per_wall_s / 1e6,
            self.threads,
        )
    }
}

/// The crowd configuration of a goal scenario.
pub fn crowd_config(s: &GoalScenario) -> CrowdConfig {
    let a = &s.file.agents;
    let g = &s.file.goals;
    CrowdConfig {
        orca: OrcaParams {
            neighbor_dist: a.neighbor_dist_m,
            max_neighbors: a.max_neighbors,
            time_horizon: a.time_horizon_s,
            time_horizon_obst: a.time_horizon_obst_s,
            radius: a.radius_m,
            max_speed: a.max_speed_mps,
        },
        safety_margin_m: a.safety_margin_m,
        preferred_speed: a.preferred_speed_mps,
        dt: g.dt_s,
        goal_tolerance: s.goal_tolerance_m,
        perturbation: s.perturbation_mps,
        seed: s.file.seed,
        stuck_window: g.stuck_window_steps,
        stuck_fraction: g.stuck_fraction,
        stuck_recovery: g.stuck_recovery,
        separation_guard: a.separation_guard,
    }
}

/// CPU time of this process so far (user + system, all threads); seconds.
fn cpu_seconds() -> f64 {
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes into the struct we own; RUSAGE_SELF is always valid.
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) } != 0 {
        return 0.0;
    }
    let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 * 1e-6;
    t(usage.ru_utime) + t(usage.ru_stime)
}

/// Runs `scenario` to its end on `threads` threads; progress on stderr when `progress_every_s`
/// is given (a bar on a terminal, else a line every `progress_every_s` seconds). Returns the summary and the crowd at the end.
pub fn simulate_goals(
    scenario: &GoalScenario,
    threads: usize,
    progress_every_s: Option<f64>,
) -> (GoalSummary, Crowd) {
    let cfg = crowd_config(scenario);
    let mut crowd = Crowd::new(
        cfg.clone(),
        &scenario.starts,
        &scenario.goals,
        &scenario.obstacles,
    );
    let n = crowd.len();
    let started = Instant::now();
    let cpu0 = cpu_seconds();
    let tol_sq = cfg.goal_tolerance * cfg.goal_tolerance;
    let goals = scenario.goals.clone();
    let mut progress = progress_every_s.map(|every| {
        Reporter::new(Display::choose(false), "sim", "agents at goal", n as u64, 0)
            .lines_every(Duration::from_secs_f64(every.max(0.0)))
    });
    let completed = crowd.run(threads, scenario.file.goals.max_steps, |stats, pos| {
        if let Some(progress) = &mut progress {
            progress.update(false, || {
                let at = pos
                    .iter()
                    .zip(&goals)
                    .filter(|(p, g)| p.distance_squared(**g) <= tol_sq)
                    .count();
                let rate = stats.steps as f64 / started.elapsed().as_secs_f64();
                Status {
                    position: at as u64,
                    length: n as u64,
                    message: format!(
                        "step {} · min separation {:.3} m · {:.0} steps/s",
                        stats.steps, stats.min_separation, rate
                    ),
                    line: format!(
                        "[sim] step {} at goal {at}/{n} min separation {:.3} m {:.0} steps/s",
                        stats.steps, stats.min_separation, rate
                    ),
                }
            });
        }
        true
    });
    drop(progress);
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = cpu_seconds() - cpu0;
    let st = crowd.stats().clone();
    let agent_steps = st.steps as f64 * n as f64;
    let radius = cfg.orca.radius as f64;
    let summary = GoalSummary {
        scenario: scenario.file.name.clone(),
        source: scenario.source.display().to_string(),
        layout: scenario.file.goals.layout.to_string(),
        seed: scenario.file.seed,
        agents: n,
        threads: threads.max(1),
        outcome: if completed { "completed" } else { "timed_out" }.into(),
        ticks: st.steps,
        sim_time_s: st.steps as f64 * cfg.dt as f64,
        min_separation_m: st.min_separation as f64,
        min_separation_ratio: st.min_separation as f64 / (2.0 * radius),
        radius_m: radius,
        safety_margin_m: cfg.safety_margin_m as f64,
        separation_guard: cfg.separation_guard,
        max_obstacle_penetration_m: st.max_penetration as f64,
        agents_at_goal: crowd.at_goal(),
        lp3_agent_steps: st.lp3_agent_steps,
        stuck_recoveries: st.stuck_recoveries,
        wall_s,
        cpu_s,
        agent_steps_per_cpu_s: if cpu_s > 0.0 {
            agent_steps / cpu_s
        } else {
            0.0
        },
        agent_steps_per_wall_s: if wall_s > 0.0 {
            agent_steps / wall_s
        } else {
            0.0
        },
    };
    (summary, crowd)
}

/// Writes `out/summary.json` and `out/final_positions.csv` (agent, x, y, goal_x, goal_y).
pub fn write_goal_results(
    out: &Path,
    scenario: &GoalScenario,
    summary: &GoalSummary,
    crowd: &Crowd,
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(summary)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    let path = out.join("final_positions.csv");
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&path).with_context(|| format!("writing {}", path.display()))?,
    );
    writeln!(f, "agent,x,y,goal_x,goal_y")?;
    for (i, (p, g)) in crowd.positions().iter().zip(&scenario.goals).enumerate() {
        writeln!(f, "{i},{:.4},{:.4},{:.4},{:.4}", p.x, p.y, g.x, g.y)?;
    }
    f.flush()?;
    Ok(())
}
