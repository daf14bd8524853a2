//! `dcmrta train`: the attention policy trained by REINFORCE, its flags merged into the
//! training config.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

/// `dcmrta train`.
#[derive(Args)]
pub struct TrainArgs {
    /// Scenario files; training instances cycle through them (layout and robot count).
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Output folder (curve.csv, checkpoints, best/last weights).
    #[arg(long, default_value = "results/train")]
    pub out: PathBuf,
    /// Gradient steps in total (also when resuming).
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Training instances per step.
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Tasks per training episode.
    #[arg(long, default_value_t = 100)]
    pub episode_tasks: usize,
    /// Seed of weights, instances and sampling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// `coupled` (-Time(p_i, o_i): total travel delay) or `decoupled` (1 per task delivered
    /// before the horizon).
    #[arg(long, default_value = "coupled", value_parser = parse_reward)]
    pub reward: attention::train::reinforce::Reward,
    /// `fast` (travel time = path length / speed) or `sim` (full ORCA simulator).
    #[arg(long, default_value = "fast", value_parser = parse_env)]
    pub env: crate::train::EnvKind,
    /// AdamW learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Rollout threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Save a checkpoint every this many steps.
    #[arg(long, default_value_t = 10)]
    pub checkpoint_every: usize,
    /// Validate (greedy vs nearest on fixed instances) every this many steps; 0: never.
    #[arg(long, default_value_t = 10)]
    pub validate_every: usize,
    /// Validation instances.
    #[arg(long, default_value_t = 8)]
    pub validate_instances: usize,
    /// Continue from OUT/checkpoint.safetensors and OUT/state.json.
    #[arg(long)]
    pub resume: bool,
    /// Start from these weights instead of random ones (fine-tuning; the file's config must
    /// match the model's shape). Not with --resume.
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// Give the model the two look-ahead priors of the `lookahead` policy (chaining distance,
    /// lateness behind the soonest other robot) besides the distance prior.
    #[arg(long)]
    pub lookahead_prior: bool,
    /// Give the model a wait slot: it may claim nothing while every available task has a robot
    /// that would reach it sooner, and decide again later.
    #[arg(long)]
    pub wait_action: bool,
    /// Coupled reward with a wait slot: cost per second a robot waits by choice, in seconds of
    /// travel delay (0 would pay robots to wait for ever; 0.5 already games TTD with 100 robots,
    /// docs/lab.md).
    #[arg(long, default_value_t = 1.0)]
    pub wait_cost: f64,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Trains the attention policy and prints the report as JSON.
pub fn command(a: TrainArgs) -> anyhow::Result<ExitCode> {
    // The model's shape: the --init file's config, else the default one.
    let mut model = match &a.init {
        Some(w) => {
            let path = attention::model::config_path(w);
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("--init: cannot read {}", path.display()))?;
            serde_json::from_str::<attention::model::AttentionConfig>(&text)
                .with_context(|| format!("--init: {}", path.display()))?
        }
        None => attention::model::AttentionConfig::default(),
    };
    model.lookahead_prior |= a.lookahead_prior;
    model.wait_action |= a.wait_action;
    anyhow::ensure!(
        a.wait_cost.is_finite() && a.wait_cost >= 0.0,
        "--wait-cost: must be a finite number >= 0, got {}",
        a.wait_cost
    );
    let report = crate::train::run(&crate::train::TrainOptions {
        scenarios: a.scenarios,
        out: a.out,
        episode_tasks: a.episode_tasks,
        env: a.env,
        threads: a.threads,
        checkpoint_every: a.checkpoint_every,
        resume: a.resume,
        init: a.init,
        quiet: a.quiet,
        train: attention::train::reinforce::TrainConfig {
            model,
            seed: a.seed,
            steps: a.steps,
            batch: a.batch,
            lr: a.lr,
            reward: a.reward,
            wait_cost: a.wait_cost,
            validate_every: a.validate_every,
            validate_instances: a.validate_instances,
            ..Default::default()
        },
    })?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(ExitCode::SUCCESS)
}

fn parse_reward(s: &str) -> Result<attention::train::reinforce::Reward, String> {
    match s {
        "coupled" => Ok(attention::train::reinforce::Reward::Coupled),
        "decoupled" => Ok(attention::train::reinforce::Reward::Decoupled),
        _ => Err(format!("`{s}`: expected coupled or decoupled")),
    }
}

fn parse_env(s: &str) -> Result<crate::train::EnvKind, String> {
    match s {
        "fast" => Ok(crate::train::EnvKind::Fast),
        "sim" => Ok(crate::train::EnvKind::Sim),
        _ => Err(format!("`{s}`: expected fast or sim")),
    }
}
