//! Throughput over time: tasks delivered so far against simulated time, one line per run,
//! coloured by policy. `dcmrta eval` writes one `throughput-<scenario>-<N>robots.csv` per
//! scenario and robot count (header [`HEADER`]: a row at time 0, then one row per delivery) and
//! draws it beside.

use std::fmt::Write as _;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::Table;
use super::figure::{DrawResult, Figure, legend, number_label, policy_color, text, zero_based};

/// The header of a throughput CSV.
pub const HEADER: &str = "scenario,agents,policy,seed,time_s,delivered";

/// The deliveries of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Scenario name.
    pub scenario: String,
    /// Robots.
    pub agents: usize,
    /// Policy.
    pub policy: String,
    /// Episode seed.
    pub seed: u64,
    /// Simulated times of the deliveries, ascending; seconds.
    pub deliveries_s: Vec<f64>,
}

impl Series {
    /// The series of a run whose tasks were delivered at `deliveries_s` (any order; tasks
    /// never delivered are simply absent).
    pub fn new(
        scenario: &str,
        agents: usize,
        policy: &str,
        seed: u64,
        mut deliveries_s: Vec<f64>,
    ) -> Self {
        deliveries_s.retain(|t| t.is_finite());
        deliveries_s.sort_by(f64::total_cmp);
        Self {
            scenario: scenario.to_string(),
            agents,
            policy: policy.to_string(),
            seed,
            deliveries_s,
        }
    }

    /// (time; s, tasks delivered so far) as a staircase from (0, 0): each delivery is a
    /// vertical step.
    pub fn staircase(&self) -> Vec<(f64, f64)> {
        let mut pts = Vec::with_capacity(2 * self.deliveries_s.len() + 1);
        pts.push((0.0, 0.0));
        for (i, &t) in self.deliveries_s.iter().enumerate() {
            pts.push((t, i as f64));
            pts.push((t, (i + 1) as f64));
        }
        pts
    }
}

/// The CSV of `series`: [`HEADER`], then per run a row at time 0 with 0 delivered and one row
/// per delivery with the count so far.
pub fn csv(series: &[Series]) -> String {
    let mut s = String::from(HEADER);
    s.push('\n');
    for r in series {
        let mut row = |t: f64, n: usize| {
            let _ = writeln!(
                s,
                "{},{},{},{},{t:.3},{n}",
                r.scenario, r.agents, r.policy, r.seed
            );
        };
        row(0.0, 0);
        for (i, &t) in r.deliveries_s.iter().enumerate() {
            row(t, i + 1);
        }
    }
    s
}

/// The throughput plot of a set of runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Throughput {
    /// The runs, in the order first seen.
    pub series: Vec<Series>,
}

impl Throughput {
    /// The runs in a CSV written by [`csv`]; rows with `delivered` 0 only start a run.
    pub fn from_table(t: &Table) -> anyhow::Result<Self> {
        let c = |n| t.column(n);
        let (scenario, agents, policy, seed) =
            (c("scenario")?, c("agents")?, c("policy")?, c("seed")?);
        let (time, delivered) = (c("time_s")?, c("delivered")?);
        let mut series: Vec<Series> = Vec::new();
        for r in 0..t.len() {
            let key = (
                t.text(r, scenario),
                t.required(r, agents)? as usize,
                t.text(r, policy),
                t.required(r, seed)? as u64,
            );
            let i = match series
                .iter()
                .position(|s| (s.scenario.as_str(), s.agents, s.policy.as_str(), s.seed) == key)
            {
                Some(i) => i,
                None => {
                    series.push(Series::new(key.0, key.1, key.2, key.3, Vec::new()));
                    series.len() - 1
                }
            };
            if t.required(r, delivered)? > 0.0 {
                series[i].deliveries_s.push(t.required(r, time)?);
            }
        }
        if series.is_empty() {
            anyhow::bail!("{}: no rows to plot", t.path().display());
        }
        for s in &mut series {
            s.deliveries_s.sort_by(f64::total_cmp);
        }
        Ok(Self { series })
    }

    fn title(&self) -> String {
        let first = &self.series[0];
        let one_group = self
            .series
            .iter()
            .all(|s| s.scenario == first.scenario && s.agents == first.agents);
        let runs = self.series.len();
        if one_group {
            format!(
                "tasks delivered over time: {}, {} robots ({runs} runs)",
                first.scenario, first.agents
            )
        } else {
            format!("tasks delivered over time ({runs} runs)")
        }
    }
}

impl Figure for Throughput {
    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let t_max = self
            .series
            .iter()
            .filter_map(|s| s.deliveries_s.last().copied())
            .fold(1.0, f64::max);
        let n_max = self
            .series
            .iter()
            .map(|s| s.deliveries_s.len())
            .max()
            .unwrap_or(0);
        let mut chart = ChartBuilder::on(root)
            .caption(self.title(), text(20))
            .margin(14)
            .margin_right(30)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_max * 1.02, zero_based(n_max as f64))?;
        chart
            .configure_mesh()
            .x_desc("simulated time (s)")
            .y_desc("tasks delivered")
            .x_label_formatter(&number_label)
            .y_label_formatter(&number_label)
            .label_style(text(13))
            .axis_desc_style(text(15))
            .draw()?;
        let mut policies: Vec<&str> = Vec::new();
        for s in &self.series {
            let index = match policies.iter().position(|p| *p == s.policy) {
                Some(i) => i,
                None => {
                    policies.push(&s.policy);
                    policies.len() - 1
                }
            };
            let color = policy_color(&s.policy, index);
            let first_of_policy = self
                .series
                .iter()
                .position(|o| o.policy == s.policy)
                .is_some_and(|i| std::ptr::eq(&self.series[i], s));
            let drawn = chart.draw_series(LineSeries::new(s.staircase(), color.mix(0.75)))?;
            if first_of_policy {
                drawn.label(s.policy.clone()).legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
        }
        legend(&mut chart)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_including_runs_without_deliveries() {
        let runs = vec![
            Series::new("s", 4, "nearest", 1, vec![3.0, 1.5, f64::NAN]),
            Series::new("s", 4, "regret", 1, vec![]),
        ];
        let text = csv(&runs);
        assert!(text.starts_with(HEADER));
        assert!(text.contains("s,4,nearest,1,1.500,1\ns,4,nearest,1,3.000,2\n"));
        let back = Throughput::from_table(&Table::parse("t.csv", &text).unwrap()).unwrap();
        assert_eq!(back.series, runs);
        assert_eq!(
            runs[0].staircase(),
            vec![(0.0, 0.0), (1.5, 0.0), (1.5, 1.0), (3.0, 1.0), (3.0, 2.0)]
        );
    }
}
