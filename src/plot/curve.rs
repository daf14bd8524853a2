//! The learning curve of `dcmrta train`, from its `curve.csv`: above, the mean TTD of the
//! greedy rollouts on each step's training instances (noisy, since every step draws new
//! instances, so with a moving mean over [`SMOOTHING`] steps); below, the validation: mean TTD
//! of the greedy policy and of `nearest` on the same fixed instances, every `validate_every`
//! steps. Both in seconds of simulated time, both axes from zero.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::Table;
use super::figure::{
    DrawResult, Figure, PALETTE, legend, number_label, policy_color, text, zero_based,
};

/// Steps in the moving mean of the training panel.
pub const SMOOTHING: usize = 20;

/// The learning curve.
#[derive(Clone, Debug, PartialEq)]
pub struct LearningCurve {
    /// (step, mean greedy-rollout TTD; s) of each training step.
    pub train: Vec<(f64, f64)>,
    /// (step, policy's mean validation TTD; s, nearest's; s) of each validation.
    pub validation: Vec<(f64, f64, f64)>,
}

impl LearningCurve {
    /// The curve in `curve.csv` (columns `step`, `ttd_greedy_s`, `decisions`, `val_ttd_s`,
    /// `val_nearest_ttd_s`). The row of step 0, the validation before training, has no
    /// training figures (0 decisions) and only counts as a validation.
    pub fn from_table(t: &Table) -> anyhow::Result<Self> {
        let (step, ttd) = (t.column("step")?, t.column("ttd_greedy_s")?);
        let decisions = t.column("decisions")?;
        let (val, near) = (t.column("val_ttd_s")?, t.column("val_nearest_ttd_s")?);
        let mut curve = Self {
            train: Vec::new(),
            validation: Vec::new(),
        };
        for r in 0..t.len() {
            let s = t.required(r, step)?;
            if t.number(r, decisions)?.unwrap_or(0.0) > 0.0
                && let Some(y) = t.number(r, ttd)?
            {
                curve.train.push((s, y));
            }
            if let (Some(v), Some(n)) = (t.number(r, val)?, t.number(r, near)?) {
                curve.validation.push((s, v, n));
            }
        }
        Ok(curve)
    }

    /// The moving mean of the training TTD over the last [`SMOOTHING`] steps.
    pub fn smoothed(&self) -> Vec<(f64, f64)> {
        let mut sum = 0.0;
        let mut out = Vec::with_capacity(self.train.len());
        for (i, &(s, y)) in self.train.iter().enumerate() {
            sum += y;
            if i >= SMOOTHING {
                sum -= self.train[i - SMOOTHING].1;
            }
            out.push((s, sum / (i + 1).min(SMOOTHING) as f64));
        }
        out
    }

    fn last_step(&self) -> f64 {
        let t = self.train.iter().map(|p| p.0);
        let v = self.validation.iter().map(|p| p.0);
        t.chain(v).fold(1.0, f64::max)
    }
}

impl Figure for LearningCurve {
    fn size(&self) -> (u32, u32) {
        (1000, 720)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let root = root.titled("dcmrta train: learning curve", text(24))?;
        let panels = root.split_evenly((2, 1));
        let steps = 0.0..self.last_step();
        let attention = policy_color("attention", 0);
        let nearest = policy_color("nearest", 0);

        let hi = self.train.iter().map(|p| p.1).fold(0.0, f64::max);
        let mut chart = ChartBuilder::on(&panels[0])
            .caption(
                "training: mean TTD of the greedy rollouts per step (new instances each step)",
                text(17),
            )
            .margin(12)
            .margin_right(30)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(steps.clone(), zero_based(hi))?;
        chart
            .configure_mesh()
            .x_desc("step")
            .y_desc("TTD (s)")
            .x_label_formatter(&number_label)
            .y_label_formatter(&number_label)
            .label_style(text(13))
            .axis_desc_style(text(15))
            .draw()?;
        if !self.train.is_empty() {
            chart
                .draw_series(LineSeries::new(
                    self.train.iter().copied(),
                    attention.mix(0.45),
                ))?
                .label("greedy rollout, each step")
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], attention.mix(0.45)));
            chart
                .draw_series(LineSeries::new(self.smoothed(), attention.stroke_width(2)))?
                .label(format!("moving mean of {SMOOTHING} steps"))
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], attention.stroke_width(2))
                });
            legend(&mut chart)?;
        }

        let hi = self
            .validation
            .iter()
            .map(|p| p.1.max(p.2))
            .fold(0.0, f64::max);
        let mut chart = ChartBuilder::on(&panels[1])
            .caption(
                "validation: mean TTD on fixed instances, greedy policy vs nearest",
                text(17),
            )
            .margin(12)
            .margin_right(30)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(steps, zero_based(hi))?;
        chart
            .configure_mesh()
            .x_desc("step")
            .y_desc("validation TTD (s)")
            .x_label_formatter(&number_label)
            .y_label_formatter(&number_label)
            .label_style(text(13))
            .axis_desc_style(text(15))
            .draw()?;
        if self.validation.is_empty() {
            panels[1].draw(&Text::new(
                "no validation rows (trained with --validate-every 0)",
                (120, 120),
                text(15).color(&PALETTE[7]),
            ))?;
            return Ok(());
        }
        for (name, color, pick) in [
            ("attention (greedy)", attention, 1usize),
            ("nearest", nearest, 2),
        ] {
            let points: Vec<(f64, f64)> = self
                .validation
                .iter()
                .map(|&(s, v, n)| (s, if pick == 1 { v } else { n }))
                .collect();
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart.draw_series(
                points
                    .into_iter()
                    .map(|p| Circle::new(p, 3, color.filled())),
            )?;
        }
        legend(&mut chart)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CSV: &str = "step,ttd_greedy_s,decisions,val_ttd_s,val_nearest_ttd_s\n\
                       0,0,0,90,60\n1,100,5,,\n2,80,5,70,60\n";

    #[test]
    fn step_zero_is_a_validation_only() {
        let c = LearningCurve::from_table(&Table::parse("c.csv", CSV).unwrap()).unwrap();
        assert_eq!(c.train, vec![(1.0, 100.0), (2.0, 80.0)]);
        assert_eq!(c.validation, vec![(0.0, 90.0, 60.0), (2.0, 70.0, 60.0)]);
        assert_eq!(c.smoothed(), vec![(1.0, 100.0), (2.0, 90.0)]);
    }

    #[test]
    fn moving_mean_forgets_after_its_window() {
        let c = LearningCurve {
            train: (0..SMOOTHING + 1)
                .map(|i| (i as f64, if i == 0 { 1e6 } else { 1.0 }))
                .collect(),
            validation: vec![],
        };
        assert_eq!(c.smoothed().last().unwrap().1, 1.0);
    }
}
