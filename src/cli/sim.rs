//! `dcmrta sim`: an episode in this one process; a goal scenario on the crowd stepper.

use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

use super::common::{Common, finished};

/// `dcmrta sim`.
#[derive(Args)]
pub struct SimArgs {
    #[command(flatten)]
    common: Common,
    /// Threads for the velocity phase of goal scenarios (results are identical for any
    /// count); task scenarios run on one thread.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=64))]
    threads: u64,
}

/// Simulates the scenario, writes the results and prints the summary.
pub fn command(a: SimArgs) -> anyhow::Result<ExitCode> {
    let SimArgs { common, threads } = a;
    let text = scenario::text_file::read_text(&common.scenario)
        .with_context(|| format!("{}: cannot read", common.scenario.display()))?;
    if scenario::goals::is_goal_scenario(&text) {
        return goals(&common, threads as usize, &text);
    }
    let (scenario, out) = common.load(None)?;
    world::results::check_writable(&out).context("--out")?;
    let (world, summary) = crate::sim::simulate_logged(&scenario, common.progress(), Some(&out))?;
    world::results::write_all(&out, &world, &summary)?;
    crate::replay::build_or_warn(&out);
    println!("{}", summary.human());
    println!("  results   {}", out.display());
    Ok(finished(&summary.outcome))
}

/// `dcmrta sim` on a goal scenario.
fn goals(common: &Common, threads: usize, text: &str) -> anyhow::Result<ExitCode> {
    if common.policy.is_some() {
        anyhow::bail!(
            "{}: --policy: a goal scenario has no tasks to allocate",
            common.scenario.display()
        );
    }
    let scenario = scenario::goals::GoalScenario::from_toml(
        text,
        &common.scenario,
        common.agents,
        common.seed,
    )?;
    let out = common
        .out
        .clone()
        .unwrap_or_else(|| crate::outdir::default_out(&scenario.file.name, scenario.file.seed));
    let (summary, crowd) = crate::goal_sim::simulate_goals(&scenario, threads, common.progress());
    crate::goal_sim::write_goal_results(&out, &scenario, &summary, &crowd)?;
    println!("{}", summary.human());
    println!("  results   {}", out.display());
    Ok(finished(&summary.outcome))
}
