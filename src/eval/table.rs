//! The tables of `dcmrta eval`: one row per run (`runs.csv`), and the summary per scenario,
//! robot count and policy (`summary.csv`, `summary.md`) with its 95 % intervals and changes
//! versus `nearest`, over completed runs only.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// One run's figures (one row of `runs.csv`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRow {
    /// Scenario name.
    pub scenario: String,
    /// Map file.
    pub map: String,
    /// Robots.
    pub agents: usize,
    /// Policy.
    pub policy: String,
    /// Episode seed.
    pub seed: u64,
    /// `completed`, `timed_out`, ...
    pub outcome: String,
    /// Tasks delivered.
    pub delivered: usize,
    /// Tasks in the episode.
    pub tasks: usize,
    /// Makespan; seconds (the simulated time at the end when not completed).
    pub makespan_s: f64,
    /// Total travel delay (pickup − claim); seconds.
    pub ttd_s: f64,
    /// Total pickup delay (pickup − the order's release); seconds. NaN in rows written before it
    /// existed.
    pub pickup_delay_s: f64,
    /// Tasks per minute.
    pub throughput_per_min: f64,
    /// Robot–robot collisions.
    pub collisions_agent_agent: u64,
    /// Robot–obstacle collisions.
    pub collisions_agent_obstacle: u64,
    /// Smallest separation; metres (NaN when never two robots were near).
    pub min_separation_m: f32,
    /// Mean brain time per robot tick; microseconds.
    pub decision_us_mean: f64,
    /// Wall-clock time of the run; seconds.
    pub wall_s: f64,
    /// Git revision of the binary.
    pub git_rev: String,
    /// The longest stall of a busy robot (slower than 0.05 m/s); seconds. NaN in rows written
    /// before it existed.
    pub max_stall_s: f64,
    /// Robot-seconds busy robots spent slower than 0.05 m/s. NaN in rows written before it
    /// existed.
    pub stalled_robot_s: f64,
}

pub(super) const RUN_HEADER: &str = "scenario,map,agents,policy,seed,outcome,delivered,tasks,makespan_s,ttd_s,throughput_per_min,collisions_agent_agent,collisions_agent_obstacle,min_separation_m,decision_us_mean,wall_s,git_rev,pickup_delay_s,max_stall_s,stalled_robot_s";

impl RunRow {
    /// True when the run delivered every task: only such runs enter the means.
    pub fn completed(&self) -> bool {
        self.outcome == "completed"
    }

    pub(super) fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{:.3},{:.3},{:.4},{},{},{:.4},{:.2},{:.3},{},{:.3},{:.3},{:.3}",
            self.scenario,
            self.map,
            self.agents,
            self.policy,
            self.seed,
            self.outcome,
            self.delivered,
            self.tasks,
            self.makespan_s,
            self.ttd_s,
            self.throughput_per_min,
            self.collisions_agent_agent,
            self.collisions_agent_obstacle,
            self.min_separation_m,
            self.decision_us_mean,
            self.wall_s,
            self.git_rev,
            self.pickup_delay_s,
            self.max_stall_s,
            self.stalled_robot_s
        )
    }

    /// Parses a row written by `RunRow::csv` (or by a build before `pickup_delay_s` or the
    /// stall columns, whose 17 or 18 columns lack them: they are NaN then).
    pub fn parse(line: &str) -> Option<Self> {
        let f: Vec<&str> = line.split(',').collect();
        if ![17, 18, 20].contains(&f.len()) {
            return None;
        }
        let optional = |i: usize| -> Option<f64> {
            match f.get(i) {
                Some(v) => v.parse().ok(),
                None => Some(f64::NAN),
            }
        };
        Some(Self {
            scenario: f[0].into(),
            map: f[1].into(),
            agents: f[2].parse().ok()?,
            policy: f[3].into(),
            seed: f[4].parse().ok()?,
            outcome: f[5].into(),
            delivered: f[6].parse().ok()?,
            tasks: f[7].parse().ok()?,
            makespan_s: f[8].parse().ok()?,
            ttd_s: f[9].parse().ok()?,
            pickup_delay_s: optional(17)?,
            max_stall_s: optional(18)?,
            stalled_robot_s: optional(19)?,
            throughput_per_min: f[10].parse().ok()?,
            collisions_agent_agent: f[11].parse().ok()?,
            collisions_agent_obstacle: f[12].parse().ok()?,
            min_separation_m: f[13].parse().ok()?,
            decision_us_mean: f[14].parse().ok()?,
            wall_s: f[15].parse().ok()?,
            git_rev: f[16].into(),
        })
    }
}

/// Mean and half-width of the 95 % confidence interval (Student t).
pub fn mean_ci95(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, f64::NAN);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    // Two-sided 97.5 % quantiles of Student's t for 1..=30 degrees of freedom.
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    let t = T.get(n - 2).copied().unwrap_or(1.96);
    (mean, t * (var / n as f64).sqrt())
}

/// One line of the summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Scenario name.
    pub scenario: String,
    /// Robots.
    pub agents: usize,
    /// Policy.
    pub policy: String,
    /// Runs.
    pub runs: usize,
    /// Runs that delivered every task. Only these enter the means and the changes vs
    /// `nearest`: a run that hit its time limit has no makespan, and its TTD counts only the
    /// tasks it delivered, so it could only flatter a mean.
    pub completed: usize,
    /// Mean makespan and CI half-width; seconds.
    pub makespan_s: (f64, f64),
    /// Mean TTD and CI half-width; seconds.
    pub ttd_s: (f64, f64),
    /// Mean collisions (robot–robot + robot–obstacle) and CI half-width.
    pub collisions: (f64, f64),
    /// Change of mean makespan vs nearest; percent.
    pub makespan_vs_nearest_pct: f64,
    /// Change of mean TTD vs nearest; percent.
    pub ttd_vs_nearest_pct: f64,
    /// Seeds where this policy's TTD is below nearest's (of the seeds both ran).
    pub ttd_wins: usize,
    /// Mean total pickup delay (pickup − the order's release) and CI half-width; seconds.
    pub pickup_delay_s: (f64, f64),
    /// Change of mean pickup delay vs nearest; percent.
    pub pickup_delay_vs_nearest_pct: f64,
    /// Mean brain time per robot tick; microseconds.
    pub decision_us_mean: f64,
    /// Mean longest stall of a busy robot and CI half-width; seconds.
    pub max_stall_s: (f64, f64),
    /// The longest stall of a busy robot in any run, completed or not; seconds.
    pub worst_stall_s: f64,
    /// Mean stalled robot-seconds and CI half-width.
    pub stalled_robot_s: (f64, f64),
}

impl SummaryRow {
    /// Runs left out of the means (they did not complete).
    pub fn not_completed(&self) -> usize {
        self.runs - self.completed
    }
}

/// Summarises `rows` per (scenario, agents, policy), in the order first seen. Means and the
/// changes vs `nearest` (on the same seeds, both completed) are over completed runs only.
pub fn summarize(rows: &[RunRow]) -> Vec<SummaryRow> {
    let mut groups: BTreeMap<(String, usize, String), Vec<&RunRow>> = BTreeMap::new();
    let mut order: Vec<(String, usize, String)> = Vec::new();
    for r in rows {
        let key = (r.scenario.clone(), r.agents, r.policy.clone());
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(r);
    }
    order.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
    let mut out = Vec::new();
    for key in order {
        let all = &groups[&key];
        let g: Vec<&RunRow> = all.iter().copied().filter(|r| r.completed()).collect();
        let nearest = groups.get(&(key.0.clone(), key.1, "nearest".to_string()));
        let col = |f: &dyn Fn(&RunRow) -> f64| -> Vec<f64> { g.iter().map(|r| f(r)).collect() };
        let makespan = mean_ci95(&col(&|r| r.makespan_s));
        let ttd = mean_ci95(&col(&|r| r.ttd_s));
        let collisions = mean_ci95(&col(&|r| {
            (r.collisions_agent_agent + r.collisions_agent_obstacle) as f64
        }));
        let pickup_delay = mean_ci95(&col(&|r| r.pickup_delay_s));
        let max_stall = mean_ci95(&col(&|r| r.max_stall_s));
        let stalled = mean_ci95(&col(&|r| r.stalled_robot_s));
        let (mut dm, mut dt, mut dp, mut wins) = (f64::NAN, f64::NAN, f64::NAN, 0);
        if let Some(n) = nearest {
            // Same seeds only.
            let paired: Vec<(&RunRow, &RunRow)> = g
                .iter()
                .filter_map(|r| {
                    n.iter()
                        .find(|m| m.seed == r.seed && m.completed())
                        .map(|m| (*r, *m))
                })
                .collect();
            if !paired.is_empty() {
                let k = paired.len() as f64;
                let mine_m = paired.iter().map(|p| p.0.makespan_s).sum::<f64>() / k;
                let near_m = paired.iter().map(|p| p.1.makespan_s).sum::<f64>() / k;
                let mine_t = paired.iter().map(|p| p.0.ttd_s).sum::<f64>() / k;
                let near_t = paired.iter().map(|p| p.1.ttd_s).sum::<f64>() / k;
                let mine_p = paired.iter().map(|p| p.0.pickup_delay_s).sum::<f64>() / k;
                let near_p = paired.iter().map(|p| p.1.pickup_delay_s).sum::<f64>() / k;
                dm = 100.0 * (mine_m / near_m - 1.0);
                dt = 100.0 * (mine_t / near_t - 1.0);
                dp = 100.0 * (mine_p / near_p - 1.0);
                wins = paired.iter().filter(|p| p.0.ttd_s < p.1.ttd_s).count();
            }
        }
        out.push(SummaryRow {
            scenario: key.0.clone(),
            agents: key.1,
            policy: key.2.clone(),
            runs: all.len(),
            completed: g.len(),
            makespan_s: makespan,
            ttd_s: ttd,
            collisions,
            makespan_vs_nearest_pct: dm,
            ttd_vs_nearest_pct: dt,
            ttd_wins: wins,
            pickup_delay_s: pickup_delay,
            pickup_delay_vs_nearest_pct: dp,
            decision_us_mean: all.iter().map(|r| r.decision_us_mean).sum::<f64>()
                / all.len() as f64,
            max_stall_s: max_stall,
            worst_stall_s: all.iter().map(|r| r.max_stall_s).fold(f64::NAN, f64::max),
            stalled_robot_s: stalled,
        });
    }
    out
}

/// The summary as a Markdown table.
pub fn summary_markdown(s: &[SummaryRow]) -> String {
    let mut t = String::from(
        "| scenario | robots | policy | runs (completed) | makespan s (95 % CI) | Δ makespan vs nearest | TTD s (95 % CI) | Δ TTD vs nearest | TTD wins | Δ pickup delay vs nearest | collisions (95 % CI) | longest stall s (worst) | brain µs/tick |\n|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let mut flagged = 0;
    for r in s {
        let pct = |x: f64| {
            if x.is_nan() {
                "—".to_string()
            } else {
                format!("{x:+.1} %")
            }
        };
        let flag = if r.not_completed() > 0 {
            flagged += 1;
            format!(" ⚠ {} out", r.not_completed())
        } else {
            String::new()
        };
        // A mean over no completed run is "—", not NaN; one run has no interval.
        let ci = |(m, h): (f64, f64), digits: usize| {
            if m.is_nan() {
                "—".to_string()
            } else if h.is_nan() {
                format!("{m:.digits$} (1 run)")
            } else {
                format!("{m:.digits$} ± {h:.digits$}")
            }
        };
        let one = |x: f64| {
            if x.is_nan() {
                "—".to_string()
            } else {
                format!("{x:.1}")
            }
        };
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} ({}){} | {} | {} | {} | {} | {}/{} | {} | {} | {} ({}) | {:.0} |",
            r.scenario,
            r.agents,
            r.policy,
            r.runs,
            r.completed,
            flag,
            ci(r.makespan_s, 1),
            pct(r.makespan_vs_nearest_pct),
            ci(r.ttd_s, 0),
            pct(r.ttd_vs_nearest_pct),
            r.ttd_wins,
            r.runs,
            pct(r.pickup_delay_vs_nearest_pct),
            ci(r.collisions, 1),
            one(r.max_stall_s.0),
            one(r.worst_stall_s),
            r.decision_us_mean
        );
    }
    if flagged > 0 {
        t.push_str(
            "\n⚠ runs that did not complete (time limit, no robots left) are counted in `runs` and left out of every mean and Δ; the worst stall counts them.\n",
        );
    }
    t
}

pub(super) fn summary_csv(s: &[SummaryRow]) -> String {
    let mut t = String::from(
        "scenario,agents,policy,runs,completed,makespan_mean_s,makespan_ci95_s,ttd_mean_s,ttd_ci95_s,collisions_mean,collisions_ci95,makespan_vs_nearest_pct,ttd_vs_nearest_pct,ttd_wins,decision_us_mean,pickup_delay_mean_s,pickup_delay_ci95_s,pickup_delay_vs_nearest_pct,max_stall_mean_s,max_stall_ci95_s,worst_stall_s,stalled_robot_mean_s,stalled_robot_ci95_s\n",
    );
    for r in s {
        let _ = writeln!(
            t,
            "{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{:.2},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}",
            r.scenario,
            r.agents,
            r.policy,
            r.runs,
            r.completed,
            r.makespan_s.0,
            r.makespan_s.1,
            r.ttd_s.0,
            r.ttd_s.1,
            r.collisions.0,
            r.collisions.1,
            r.makespan_vs_nearest_pct,
            r.ttd_vs_nearest_pct,
            r.ttd_wins,
            r.decision_us_mean,
            r.pickup_delay_s.0,
            r.pickup_delay_s.1,
            r.pickup_delay_vs_nearest_pct,
            r.max_stall_s.0,
            r.max_stall_s.1,
            r.worst_stall_s,
            r.stalled_robot_s.0,
            r.stalled_robot_s.1
        );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ci_of_constant_is_zero_and_t_quantile_used() {
        let (m, h) = mean_ci95(&[2.0, 2.0, 2.0]);
        assert_eq!((m, h), (2.0, 0.0));
        let (m, h) = mean_ci95(&[1.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((h - 12.706 * 1.0).abs() < 1e-9);
        assert!(mean_ci95(&[]).0.is_nan());
    }

    #[test]
    fn csv_round_trip_and_change_vs_nearest() {
        let row = |policy: &str, seed, ttd| RunRow {
            scenario: "s".into(),
            map: "m.map".into(),
            agents: 10,
            policy: policy.into(),
            seed,
            outcome: "completed".into(),
            delivered: 5,
            tasks: 5,
            makespan_s: 100.0,
            ttd_s: ttd,
            pickup_delay_s: ttd + 20.0,
            throughput_per_min: 3.0,
            collisions_agent_agent: 1,
            collisions_agent_obstacle: 0,
            min_separation_m: 0.3,
            decision_us_mean: 12.0,
            wall_s: 0.5,
            git_rev: "abc".into(),
            max_stall_s: 4.0,
            stalled_robot_s: 9.5,
        };
        let r = row("nearest", 1, 50.0);
        let back = RunRow::parse(&r.csv()).unwrap();
        assert_eq!((back.ttd_s, back.pickup_delay_s), (50.0, 70.0));
        assert_eq!((back.max_stall_s, back.stalled_robot_s), (4.0, 9.5));
        // Rows of builds before the stall columns (18 columns) and before pickup_delay_s
        // (17): what they lack is unknown.
        let cut = |csv: &str, n: usize| csv.split(',').take(n).collect::<Vec<_>>().join(",");
        let back = RunRow::parse(&cut(&r.csv(), 18)).unwrap();
        assert!(back.max_stall_s.is_nan() && back.pickup_delay_s == 70.0);
        let back = RunRow::parse(&cut(&r.csv(), 17)).unwrap();
        assert!(back.pickup_delay_s.is_nan() && back.ttd_s == 50.0);
        let rows = vec![
            row("nearest", 1, 50.0),
            row("nearest", 2, 70.0),
            row("attention", 1, 45.0),
            row("attention", 2, 75.0),
        ];
        let s = summarize(&rows);
        let a = s.iter().find(|r| r.policy == "attention").unwrap();
        assert!((a.ttd_vs_nearest_pct - 0.0).abs() < 1e-9);
        assert_eq!(a.ttd_wins, 1);
        assert!(summary_markdown(&s).contains("| s | 10 | attention |"));
        assert!(!summary_markdown(&s).contains('⚠'));

        // A run that hit its time limit is counted, flagged and kept out of every mean: here
        // its TTD (the delivered tasks only) would have lowered attention's mean.
        let timed_out = RunRow {
            outcome: "timed_out".into(),
            delivered: 2,
            makespan_s: 7200.0,
            max_stall_s: 6000.0,
            ..row("attention", 3, 5.0)
        };
        let mut with = rows.clone();
        with.push(row("nearest", 3, 60.0));
        with.push(timed_out);
        let s = summarize(&with);
        let a = s.iter().find(|r| r.policy == "attention").unwrap();
        assert_eq!((a.runs, a.completed, a.not_completed()), (3, 2, 1));
        assert_eq!(a.ttd_s.0, 60.0, "the mean of the two completed runs");
        assert_eq!(a.makespan_s.0, 100.0);
        assert_eq!(a.max_stall_s.0, 4.0);
        assert_eq!(a.worst_stall_s, 6000.0, "the worst stall counts every run");
        // Seed 3 has no completed attention run: Δ is over seeds 1 and 2 as before.
        assert!((a.ttd_vs_nearest_pct - 0.0).abs() < 1e-9);
        let md = summary_markdown(&s);
        assert!(md.contains("3 (2) ⚠ 1 out"), "{md}");
        assert!(md.contains("left out of every mean"), "{md}");
        // A row none of whose runs completed shows "—" for its means, never NaN.
        let none = summarize(&[RunRow {
            outcome: "timed_out".into(),
            ..row("nearest", 1, 5.0)
        }]);
        let md = summary_markdown(&none);
        assert!(md.contains("1 (0) ⚠ 1 out | — |"), "{md}");
        assert!(!md.contains("NaN"), "{md}");
        // One completed run: its value, without an interval.
        let one = summarize(&[row("nearest", 1, 5.0)]);
        let md = summary_markdown(&one);
        assert!(md.contains("(1 run)"), "{md}");
        assert!(!md.contains("NaN"), "{md}");
    }
}
