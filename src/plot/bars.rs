//! Bar charts of `dcmrta eval`'s summary (`summary.csv`): for each scenario and robot count one
//! row of three panels — mean makespan, mean TTD and mean collisions (robot–robot plus
//! robot–obstacle) per policy — each bar with its 95 % confidence interval (Student t over the
//! seeds; none drawn for a single seed, whose interval is NaN).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::Table;
use super::figure::{DrawResult, Figure, number_label, policy_color, text, zero_based};

/// One bar: a mean and the half-width of its 95 % interval (NaN: unknown).
pub type Bar = (f64, f64);

/// One policy in one group.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyFigures {
    /// Policy name.
    pub policy: String,
    /// Runs behind the means.
    pub runs: usize,
    /// Makespan; seconds.
    pub makespan_s: Bar,
    /// Total travel delay; seconds.
    pub ttd_s: Bar,
    /// Collisions per run.
    pub collisions: Bar,
}

/// The policies evaluated on one scenario with one robot count.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// Scenario name.
    pub scenario: String,
    /// Robots.
    pub agents: usize,
    /// Its policies, in the summary's order.
    pub policies: Vec<PolicyFigures>,
}

/// The bar charts of a summary.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyBars {
    /// One row of panels per group, in the summary's order.
    pub groups: Vec<Group>,
}

/// One panel of a row: caption, y axis, which figure.
type Metric = (&'static str, &'static str, fn(&PolicyFigures) -> Bar);

/// The three panels of a row.
const METRICS: [Metric; 3] = [
    ("makespan", "makespan (s)", |p| p.makespan_s),
    ("total travel delay", "TTD (s)", |p| p.ttd_s),
    ("collisions", "collisions per run", |p| p.collisions),
];

impl PolicyBars {
    /// The bars of `summary.csv` (columns `scenario`, `agents`, `policy`, `runs`,
    /// `makespan_mean_s`, `makespan_ci95_s`, `ttd_mean_s`, `ttd_ci95_s`, `collisions_mean`,
    /// `collisions_ci95`).
    pub fn from_table(t: &Table) -> anyhow::Result<Self> {
        let c = |n| t.column(n);
        let (scenario, agents, policy, runs) =
            (c("scenario")?, c("agents")?, c("policy")?, c("runs")?);
        let cols = [
            (c("makespan_mean_s")?, c("makespan_ci95_s")?),
            (c("ttd_mean_s")?, c("ttd_ci95_s")?),
            (c("collisions_mean")?, c("collisions_ci95")?),
        ];
        let mut groups: Vec<Group> = Vec::new();
        for r in 0..t.len() {
            let bar = |(m, h): (usize, usize)| -> anyhow::Result<Bar> {
                Ok((t.required(r, m)?, t.number(r, h)?.unwrap_or(f64::NAN)))
            };
            let figures = PolicyFigures {
                policy: t.text(r, policy).to_string(),
                runs: t.required(r, runs)? as usize,
                makespan_s: bar(cols[0])?,
                ttd_s: bar(cols[1])?,
                collisions: bar(cols[2])?,
            };
            let (s, a) = (t.text(r, scenario), t.required(r, agents)? as usize);
            match groups.iter_mut().find(|g| g.scenario == s && g.agents == a) {
                Some(g) => g.policies.push(figures),
                None => groups.push(Group {
                    scenario: s.to_string(),
                    agents: a,
                    policies: vec![figures],
                }),
            }
        }
        if groups.is_empty() {
            anyhow::bail!("{}: no rows to plot", t.path().display());
        }
        Ok(Self { groups })
    }
}

impl Figure for PolicyBars {
    fn size(&self) -> (u32, u32) {
        (1200, 60 + 330 * self.groups.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let runs: Vec<usize> = self
            .groups
            .iter()
            .flat_map(|g| g.policies.iter().map(|p| p.runs))
            .collect();
        let runs = match (runs.iter().min(), runs.iter().max()) {
            (Some(a), Some(b)) if a == b => format!("{a} seeds"),
            (Some(a), Some(b)) => format!("{a}–{b} seeds"),
            _ => String::new(),
        };
        let root = root.titled(
            &format!("dcmrta eval: mean per policy with 95 % interval ({runs})"),
            text(24),
        )?;
        let cells = root.split_evenly((self.groups.len(), METRICS.len()));
        for (g, group) in self.groups.iter().enumerate() {
            for (m, (caption, y_desc, figure)) in METRICS.iter().enumerate() {
                draw_panel(
                    &cells[g * METRICS.len() + m],
                    group,
                    caption,
                    y_desc,
                    *figure,
                )?;
            }
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    group: &Group,
    caption: &str,
    y_desc: &str,
    figure: fn(&PolicyFigures) -> Bar,
) -> DrawResult<DB> {
    let n = group.policies.len();
    let top = |b: Bar| b.0 + if b.1.is_finite() { b.1 } else { 0.0 };
    let hi = group
        .policies
        .iter()
        .map(|p| top(figure(p)))
        .fold(0.0, f64::max);
    // The x axis counts hundredths of a slot (plotters formats integer axes with key points
    // of our choosing, not float ones): policy i's bar spans [100 i + 15, 100 i + 85] and its
    // name labels the axis at 100 i + 50.
    let centers: Vec<i32> = (0..n as i32).map(|i| 100 * i + 50).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("{}, {} robots: {caption}", group.scenario, group.agents),
            text(15),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((0..100 * n as i32).with_key_points(centers), zero_based(hi))?;
    let names: Vec<&str> = group.policies.iter().map(|p| p.policy.as_str()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_label_formatter(&|x| {
            let i = (*x).max(0) as usize / 100;
            names.get(i).copied().unwrap_or("").to_string()
        })
        .y_label_formatter(&number_label)
        .x_desc("policy")
        .y_desc(y_desc)
        .label_style(text(13))
        .axis_desc_style(text(14))
        .draw()?;
    chart.draw_series(group.policies.iter().enumerate().map(|(i, p)| {
        let x = 100 * i as i32;
        Rectangle::new(
            [(x + 15, 0.0), (x + 85, figure(p).0)],
            policy_color(&p.policy, i).filled(),
        )
    }))?;
    chart.draw_series(group.policies.iter().enumerate().filter_map(|(i, p)| {
        let (mean, half) = figure(p);
        half.is_finite().then(|| {
            ErrorBar::new_vertical(
                100 * i as i32 + 50,
                (mean - half).max(0.0),
                mean,
                mean + half,
                BLACK.stroke_width(2),
                12,
            )
        })
    }))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_group_by_scenario_and_robots_and_nan_is_no_interval() {
        let csv = "scenario,agents,policy,runs,makespan_mean_s,makespan_ci95_s,ttd_mean_s,ttd_ci95_s,collisions_mean,collisions_ci95\n\
                   a,10,nearest,1,100,NaN,50,NaN,2,NaN\n\
                   a,10,regret,1,90,NaN,40,NaN,1,NaN\n\
                   a,20,nearest,1,80,NaN,30,NaN,0,NaN\n";
        let b = PolicyBars::from_table(&Table::parse("s.csv", csv).unwrap()).unwrap();
        assert_eq!(b.groups.len(), 2);
        assert_eq!(b.groups[0].policies.len(), 2);
        assert_eq!(b.groups[0].policies[1].ttd_s.0, 40.0);
        assert!(b.groups[1].policies[0].makespan_s.1.is_nan());
    }
}
