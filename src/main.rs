//! `dcmrta`: parses flags, calls the library, maps errors to an exit code.
//!
//! Exit codes: 0 the episode completed; 1 it ended otherwise (timed out, no robots left,
//! interrupted); 2 bad input or a runtime error (one line on stderr says why).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context as _;
use clap::{Args, Parser, Subcommand};
use scenario::{Mode, Overrides, Scenario};

#[derive(Parser)]
#[command(
    name = "dcmrta",
    version,
    about = "Decentralized multi-robot task allocation and navigation (DC-MRTA): one OS process per robot over iceoryx2 shared memory",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run an episode as real processes: one world and N agents over iceoryx2.
    Run {
        #[command(flatten)]
        common: Common,
        /// Tick pacing: `lockstep` (deterministic, as fast as possible) or `realtime` (one tick
        /// per dt of wall-clock time; late agents keep their last command).
        #[arg(long, value_parser = parse_mode)]
        mode: Option<Mode>,
    },
    /// Run an episode in this one process (same brain and referee code, no shared memory).
    ///
    /// A goal scenario (a `[goals]` table: RVO2's Circle or Blocks, fixed goals, no tasks) runs
    /// the crowd stepper instead and reports steps to all-at-goal and the minimum separation.
    Sim {
        #[command(flatten)]
        common: Common,
        /// Threads for the velocity phase of goal scenarios (results are identical for any
        /// count); task scenarios run on one thread.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=64))]
        threads: u64,
    },
    /// The world process of a run (started by `run` or `scripts/launch`).
    World {
        #[command(flatten)]
        common: Common,
        /// Tick pacing, as for `run`.
        #[arg(long, value_parser = parse_mode)]
        mode: Option<Mode>,
        /// The run id shared by the world and its agents (a-z, 0-9, '-'; at most 24).
        #[arg(long)]
        run_id: String,
        /// Machine-readable progress lines on stderr, for `run`'s progress bar.
        #[arg(long, hide = true)]
        progress_lines: bool,
    },
    /// One agent (robot) process of a run.
    Agent {
        #[command(flatten)]
        common: Common,
        /// Tick pacing, as for `run` (must match the world's).
        #[arg(long, value_parser = parse_mode)]
        mode: Option<Mode>,
        /// The run id of the world to join.
        #[arg(long)]
        run_id: String,
        /// This robot's id, 0..robots.count.
        #[arg(long)]
        id: u32,
        /// Leave when the world has been silent this long; seconds.
        #[arg(long, default_value_t = 3.0)]
        world_timeout_s: f64,
    },
    /// Remove shared memory left by crashed runs (all runs without live processes, or one).
    Clean {
        /// Only this run.
        #[arg(long)]
        run_id: Option<String>,
    },
    /// Rebuild DIR/replay.html (a self-contained page to open in a browser) from
    /// DIR/trajectory.bin, the log that `run` and `sim` write.
    Replay {
        /// A results folder: the `--out` of `run` or `sim`.
        dir: PathBuf,
    },
    /// Train the attention policy (REINFORCE, greedy-rollout baseline) on scenario instances.
    Train(TrainArgs),
    /// Evaluate policies over a grid of scenarios x robot counts x policies x seeds in `sim`.
    Eval(EvalArgs),
    /// Place the wait gate's reach for a large fleet in `sim`, on training seeds, after training.
    CalibrateWait(CalibrateArgs),
    /// Turn another tool's problem into a scenario (see docs/interop.md).
    #[command(subcommand)]
    Import(ImportCmd),
    /// Write an episode in another tool's format (see docs/interop.md).
    #[command(subcommand)]
    Export(ExportCmd),
    /// Draw (again) the plots of `train` and `eval` from their CSV files, as SVG and PNG.
    #[command(long_about = PLOT_ABOUT, after_long_help = PLOT_EXAMPLES)]
    Plot(PlotArgs),
}

/// `dcmrta import`.
#[derive(Subcommand)]
enum ImportCmd {
    /// Import a League of Robot Runners problem as a scenario.
    ///
    /// The problem (JSON naming map, agent and task files) becomes OUT.toml with OUT.scen (the
    /// robots' starts) and OUT.tasks.csv (the task list) beside it; the map is referenced (or
    /// copied with --copy-map). A task of errands e0,...,ek is pickup at e0, delivery at ek;
    /// see --single for one-location (2023-format) tasks. The window of open tasks is
    /// ceil(numTasksReveal x teamSize), at most 64. The result is loaded back as a check.
    Lorr {
        /// The problem JSON (its file paths are relative to it).
        problem: PathBuf,
        /// The scenario to write, e.g. scenarios/lorr-warehouse.toml.
        #[arg(long)]
        out: PathBuf,
        /// Keep only the first N tasks (default: all, at most 100000).
        #[arg(long)]
        tasks: Option<usize>,
        /// A single-location (2023-format) task becomes a `visit` (pickup and delivery at its
        /// cell) or consecutive ones are paired (`pair`: pickup at task 2j, delivery at 2j+1).
        #[arg(long, default_value = "visit", value_parser = parse_single)]
        single: scenario::import::lorr::SingleLocation,
        /// Copy the map beside the scenario as OUT.map instead of referencing it.
        #[arg(long)]
        copy_map: bool,
    },
}

/// `dcmrta export`.
#[derive(Subcommand)]
enum ExportCmd {
    /// Export DIR/trajectory.bin as a plan for Kei18/mapf-visualizer.
    ///
    /// Writes DIR/mapf-visualizer.txt, one line `t:(x,y),(x,y),...,` per logged tick with x the
    /// column and y the row of the cell holding each robot's centre (a centre inside an obstacle
    /// becomes the nearest free cell), and DIR/mapf-visualizer.map, the map as the log has it;
    /// prints the command that opens them.
    MapfVisualizer {
        /// A results folder: the `--out` of `run` or `sim`.
        dir: PathBuf,
    },
}

fn parse_single(s: &str) -> Result<scenario::import::lorr::SingleLocation, String> {
    match s {
        "visit" => Ok(scenario::import::lorr::SingleLocation::Visit),
        "pair" => Ok(scenario::import::lorr::SingleLocation::Pair),
        _ => Err(format!("`{s}`: expected visit or pair")),
    }
}

const PLOT_ABOUT: &str =
    "Draw (again) the plots of `train` and `eval` from their CSV files, as SVG and PNG.

Which plot a CSV gets is told by its header:
  curve.csv          (train)  the learning curve: greedy-rollout TTD per step and validation TTD
                              vs nearest
  summary.csv        (eval)   bar charts of mean makespan, TTD and collisions per policy with
                              95 % intervals, one row per scenario and robot count
  throughput-*.csv   (eval)   tasks delivered over simulated time, one line per run

Each picture is named after its CSV (curve.csv -> curve.svg, curve.png) and written next to it
unless --out names a folder. Text uses the font embedded in the binary (DejaVu Sans), so the
pictures look the same on every machine. `train` and `eval` draw these plots themselves at the
end; this command is for drawing them again, e.g. from edited or merged CSVs.";

const PLOT_EXAMPLES: &str = "Examples:
  dcmrta plot models/attention-curve.csv --out assets/readme --format png
  dcmrta plot results/eval/summary.csv results/eval/throughput-*.csv
  dcmrta plot results/train/curve.csv --format png";

/// `dcmrta plot`.
#[derive(Args)]
struct PlotArgs {
    /// CSV files written by `train` (curve.csv) or `eval` (summary.csv, throughput-*.csv).
    #[arg(required = true, value_name = "CSV")]
    csv: Vec<PathBuf>,
    /// Folder for the pictures (created if missing); default: next to each CSV.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Picture formats, comma-separated: svg, png.
    #[arg(long, value_delimiter = ',', default_value = "svg,png", value_parser = dcmrta::plot::Format::parse)]
    format: Vec<dcmrta::plot::Format>,
}

/// `dcmrta train`.
#[derive(Args)]
struct TrainArgs {
    /// Scenario files; training instances cycle through them (layout and robot count).
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Output folder (curve.csv, checkpoints, best/last weights).
    #[arg(long, default_value = "results/train")]
    out: PathBuf,
    /// Gradient steps in total (also when resuming).
    #[arg(long, default_value_t = 200)]
    steps: usize,
    /// Training instances per step.
    #[arg(long, default_value_t = 8)]
    batch: usize,
    /// Tasks per training episode.
    #[arg(long, default_value_t = 100)]
    episode_tasks: usize,
    /// Seed of weights, instances and sampling.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// `coupled` (-Time(p_i, o_i): total travel delay) or `decoupled` (1 per task delivered
    /// before the horizon).
    #[arg(long, default_value = "coupled", value_parser = parse_reward)]
    reward: attention::train::reinforce::Reward,
    /// `fast` (travel time = path length / speed) or `sim` (full ORCA simulator).
    #[arg(long, default_value = "fast", value_parser = parse_env)]
    env: dcmrta::train::EnvKind,
    /// AdamW learning rate.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Rollout threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Save a checkpoint every this many steps.
    #[arg(long, default_value_t = 10)]
    checkpoint_every: usize,
    /// Validate (greedy vs nearest on fixed instances) every this many steps; 0: never.
    #[arg(long, default_value_t = 10)]
    validate_every: usize,
    /// Validation instances.
    #[arg(long, default_value_t = 8)]
    validate_instances: usize,
    /// Continue from OUT/checkpoint.safetensors and OUT/state.json.
    #[arg(long)]
    resume: bool,
    /// Start from these weights instead of random ones (fine-tuning; the file's config must
    /// match the model's shape). Not with --resume.
    #[arg(long, conflicts_with = "resume")]
    init: Option<PathBuf>,
    /// Give the model the two look-ahead priors of the `lookahead` policy (chaining distance,
    /// lateness behind the soonest other robot) besides the distance prior.
    #[arg(long)]
    lookahead_prior: bool,
    /// Give the model a wait slot: it may claim nothing while every available task has a robot
    /// that would reach it sooner, and decide again later.
    #[arg(long)]
    wait_action: bool,
    /// Coupled reward with a wait slot: cost per second a robot waits by choice, in seconds of
    /// travel delay (0 would pay robots to wait for ever; 0.5 already games TTD with 100 robots,
    /// docs/lab.md).
    #[arg(long, default_value_t = 1.0)]
    wait_cost: f64,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

/// `dcmrta eval`.
#[derive(Args)]
struct EvalArgs {
    /// Scenario files (one per layout).
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Robot counts, comma-separated (default: each scenario's own).
    #[arg(long, value_delimiter = ',')]
    agents: Vec<usize>,
    /// Policies, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "nearest,regret,auction,lookahead,attention"
    )]
    policies: Vec<String>,
    /// Seeds: a range `A..=B` or a comma-separated list.
    #[arg(long, default_value = "1..=10", value_parser = parse_seeds)]
    seeds: SeedList,
    /// Tasks per episode (default: each scenario's own).
    #[arg(long)]
    tasks: Option<usize>,
    /// Attention weights (.safetensors, config beside it), relative to the working directory.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Output folder (runs.csv, summary.csv, summary.md).
    #[arg(long, default_value = "results/eval")]
    out: PathBuf,
    /// Worker threads (one simulation each).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

/// `dcmrta calibrate-wait`.
#[derive(Args)]
struct CalibrateArgs {
    /// Scenario files, all with the fleet size to calibrate.
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Trained weights with a wait slot (.safetensors, config beside it).
    #[arg(long)]
    weights: PathBuf,
    /// Candidate reaches for the scenarios' fleet size, comma-separated; metres of busy distance.
    #[arg(long, value_delimiter = ',', required = true)]
    reaches: Vec<f64>,
    /// The fleet size whose reach stays as trained.
    #[arg(long, default_value_t = 10)]
    keep_robots: usize,
    /// Seeds: a range `A..=B` or a comma-separated list (training seeds, not evaluation ones).
    #[arg(long, default_value = "101..=110", value_parser = parse_seeds)]
    seeds: SeedList,
    /// Output folder (baselines, one folder and weights file per candidate, best.*).
    #[arg(long, default_value = "results/calibrate-wait")]
    out: PathBuf,
    /// Worker threads (one simulation each).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

#[derive(Clone)]
struct SeedList(Vec<u64>);

fn parse_seeds(s: &str) -> Result<SeedList, String> {
    if let Some((a, b)) = s.split_once("..=") {
        let a: u64 = a.trim().parse().map_err(|e| format!("`{s}`: {e}"))?;
        let b: u64 = b.trim().parse().map_err(|e| format!("`{s}`: {e}"))?;
        if a > b {
            return Err(format!("`{s}`: empty range"));
        }
        return Ok(SeedList((a..=b).collect()));
    }
    s.split(',')
        .map(|x| x.trim().parse::<u64>().map_err(|e| format!("`{x}`: {e}")))
        .collect::<Result<Vec<_>, _>>()
        .map(SeedList)
}

fn parse_reward(s: &str) -> Result<attention::train::reinforce::Reward, String> {
    match s {
        "coupled" => Ok(attention::train::reinforce::Reward::Coupled),
        "decoupled" => Ok(attention::train::reinforce::Reward::Decoupled),
        _ => Err(format!("`{s}`: expected coupled or decoupled")),
    }
}

fn parse_env(s: &str) -> Result<dcmrta::train::EnvKind, String> {
    match s {
        "fast" => Ok(dcmrta::train::EnvKind::Fast),
        "sim" => Ok(dcmrta::train::EnvKind::Sim),
        _ => Err(format!("`{s}`: expected fast or sim")),
    }
}

/// Flags shared by `run` and `sim` (and the role commands); each overrides the scenario file.
#[derive(Args)]
struct Common {
    /// Scenario file (TOML), e.g. scenarios/quick.toml.
    scenario: PathBuf,
    /// Number of robots (agent processes); overrides `robots.count`.
    #[arg(long)]
    agents: Option<usize>,
    /// Seed of every random draw; overrides `seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// Task-allocation policy: nearest, regret, auction, auction-line, lookahead or attention; overrides `policy.name`.
    #[arg(long)]
    policy: Option<String>,
    /// Folder for summary.json, tasks.csv, positions.csv, trajectory.bin, replay.html and logs
    /// (default: a fresh folder under results/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

fn parse_mode(s: &str) -> Result<Mode, String> {
    match s {
        "lockstep" => Ok(Mode::Lockstep),
        "realtime" => Ok(Mode::Realtime),
        _ => Err(format!("`{s}`: expected lockstep or realtime")),
    }
}

impl Common {
    fn overrides(&self, mode: Option<Mode>) -> Overrides {
        Overrides {
            agents: self.agents,
            seed: self.seed,
            policy: self.policy.clone(),
            mode,
            weights: None,
        }
    }

    fn load(&self, mode: Option<Mode>) -> anyhow::Result<(Scenario, PathBuf)> {
        let scenario = dcmrta::load_scenario(&self.scenario, &self.overrides(mode))?;
        let out = self.out.clone().unwrap_or_else(|| {
            dcmrta::outdir::default_out(&scenario.file.name, scenario.file.seed)
        });
        Ok((scenario, out))
    }

    fn progress(&self) -> Option<f64> {
        (!self.quiet).then_some(2.0)
    }
}

/// `dcmrta sim` on a goal scenario.
fn sim_goals(common: &Common, threads: usize, text: &str) -> anyhow::Result<ExitCode> {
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
        .unwrap_or_else(|| dcmrta::outdir::default_out(&scenario.file.name, scenario.file.seed));
    let (summary, crowd) = dcmrta::goal_sim::simulate_goals(&scenario, threads, common.progress());
    dcmrta::goal_sim::write_goal_results(&out, &scenario, &summary, &crowd)?;
    println!("{}", summary.human());
    println!("  results   {}", out.display());
    Ok(finished(&summary.outcome))
}

fn main() -> ExitCode {
    dcmrta::malloc::tune();
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("dcmrta: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn finished(outcome: &str) -> ExitCode {
    if outcome == "completed" {
        ExitCode::SUCCESS
    } else {
        eprintln!("dcmrta: the episode did not complete: {outcome}");
        ExitCode::from(1)
    }
}

fn real_main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    dcmrta::logging::init();
    match cli.command {
        Cmd::Run { common, mode } => {
            // Loading here checks the scenario before any process starts and names the
            // default results folder.
            let (_, out) = common.load(mode)?;
            let report = dcmrta::launch::run(
                &common.scenario,
                &common.overrides(mode),
                &out,
                common.quiet,
            )?;
            println!("{}", report.summary.human());
            println!("  results   {}", out.display());
            if report.agents_killed > 0 {
                eprintln!(
                    "dcmrta: warning: {} agents did not leave on their own and were killed",
                    report.agents_killed
                );
            }
            if !report.leftovers.is_empty() {
                eprintln!(
                    "dcmrta: warning: {} shared-memory files of run {} were left behind (removed)",
                    report.leftovers.len(),
                    report.run_id
                );
            }
            Ok(finished(&report.summary.outcome))
        }
        Cmd::Sim { common, threads } => {
            let text = std::fs::read_to_string(&common.scenario)
                .with_context(|| format!("{}: cannot read", common.scenario.display()))?;
            if scenario::goals::is_goal_scenario(&text) {
                return sim_goals(&common, threads as usize, &text);
            }
            let (scenario, out) = common.load(None)?;
            let (world, summary) =
                dcmrta::sim::simulate_logged(&scenario, common.progress(), Some(&out))?;
            world::results::write_all(&out, &world, &summary)?;
            dcmrta::replay::build_or_warn(&out);
            println!("{}", summary.human());
            println!("  results   {}", out.display());
            Ok(finished(&summary.outcome))
        }
        Cmd::World {
            common,
            mode,
            run_id,
            progress_lines,
        } => {
            let (scenario, out) = common.load(mode)?;
            let report = world::process::run_world(
                &scenario,
                &world::process::WorldOptions {
                    run_id,
                    out: out.clone(),
                    progress_every_s: common.progress(),
                    progress_lines,
                },
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            dcmrta::replay::build_or_warn(&out);
            println!("{}", report.summary.human());
            Ok(finished(&report.summary.outcome))
        }
        Cmd::Agent {
            common,
            mode,
            run_id,
            id,
            world_timeout_s,
        } => {
            let (scenario, _) = common.load(mode)?;
            let f = &scenario.file;
            let policy = attention::build(&f.policy.name, f.policy.weights_path())?;
            let exit = agent::process::run_agent(
                &scenario,
                policy,
                &agent::process::AgentOptions {
                    run_id,
                    id,
                    world_timeout: Duration::from_secs_f64(world_timeout_s.max(0.1)),
                    transport_only: std::env::var(agent::process::TRANSPORT_ONLY_ENV)
                        .is_ok_and(|v| v == "1"),
                },
            )
            .map_err(|e| anyhow::anyhow!("agent {id}: {e}"))?;
            match exit {
                agent::process::AgentExit::WorldGone => Ok(ExitCode::from(3)),
                _ => Ok(ExitCode::SUCCESS),
            }
        }
        Cmd::Train(a) => {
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
            let report = dcmrta::train::run(&dcmrta::train::TrainOptions {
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
        Cmd::Eval(a) => {
            let out = a.out.clone();
            let (_, summary) = dcmrta::eval::run(&dcmrta::eval::EvalOptions {
                scenarios: a.scenarios,
                agents: a.agents,
                policies: a.policies,
                seeds: a.seeds.0,
                tasks: a.tasks,
                weights: a.weights,
                out: a.out,
                threads: a.threads,
                quiet: a.quiet,
            })?;
            print!("{}", dcmrta::eval::summary_markdown(&summary));
            println!("results in {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::CalibrateWait(a) => {
            let out = a.out.clone();
            let report = dcmrta::calibrate::run(&dcmrta::calibrate::CalibrateOptions {
                scenarios: a.scenarios,
                weights: a.weights,
                reaches_m: a.reaches,
                keep_robots: a.keep_robots,
                seeds: a.seeds.0,
                out: a.out,
                threads: a.threads,
                quiet: a.quiet,
            })?;
            print!("{}", report.markdown());
            match report.chosen {
                Some(i) => {
                    println!(
                        "chosen: {:.2} m with {} robots ({:.2} m kept for {}); weights in {}",
                        report.candidates[i].reach_m,
                        report.robots,
                        report.kept_reach_m,
                        a.keep_robots,
                        out.join("best.safetensors").display()
                    );
                    Ok(ExitCode::SUCCESS)
                }
                None => {
                    eprintln!(
                        "calibrate-wait: no candidate reach kept makespan below both nearest's and regret's on every scenario; nothing written to {}",
                        out.join("best.safetensors").display()
                    );
                    Ok(ExitCode::FAILURE)
                }
            }
        }
        Cmd::Plot(a) => {
            for csv in &a.csv {
                for path in dcmrta::plot::plot_file(csv, a.out.as_deref(), &a.format)? {
                    println!("{}", path.display());
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Replay { dir } => {
            let r = dcmrta::replay::build(&dir)?;
            println!(
                "{}: {} of {} logged frames, {} KiB{}",
                r.path.display(),
                r.frames,
                r.log_frames,
                r.bytes.div_ceil(1024),
                if r.truncated { " (log truncated)" } else { "" }
            );
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Import(ImportCmd::Lorr {
            problem,
            out,
            tasks,
            single,
            copy_map,
        }) => {
            let report = dcmrta::import::lorr(&dcmrta::import::LorrImport {
                problem,
                out,
                tasks,
                single,
                copy_map,
            })?;
            println!("{}", report.human());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Export(ExportCmd::MapfVisualizer { dir }) => {
            let report = dcmrta::export::mapf_visualizer(&dir)?;
            println!("{}", report.human());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Clean { run_id } => {
            let report = dcmrta::clean::clean(run_id.as_deref())?;
            for (id, what) in &report {
                match what {
                    dcmrta::clean::Cleaned::Removed(n) => println!("run {id}: removed {n} files"),
                    dcmrta::clean::Cleaned::Alive(n) => {
                        println!("run {id}: {n} live processes, skipped")
                    }
                }
            }
            let removed = report
                .iter()
                .filter(|(_, w)| matches!(w, dcmrta::clean::Cleaned::Removed(_)))
                .count();
            println!("cleaned {removed} runs");
            Ok(ExitCode::SUCCESS)
        }
    }
}
