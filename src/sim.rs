//! `dcmrta sim`: the whole episode in one process — the same referee (`world::referee::World`)
//! and the same brains (`agent::brain::Brain`) as the multi-process runtime, called in one loop
//! instead of over shared memory. Lockstep by construction.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Result;
use scenario::Scenario;
use world::progress::EpisodeProgress;
use world::referee::World;
use world::results::{RunInfo, Summary};
use world::trajectory::Recorder;

use crate::host::InProcess;
use crate::progress::{Display, Reporter, episode_status};

/// Runs `scenario` to its end in this process; progress on stderr when `progress_every_s` is
/// given (a bar on a terminal, else a line every `progress_every_s` seconds).
pub fn simulate(scenario: &Scenario, progress_every_s: Option<f64>) -> Result<(World, Summary)> {
    simulate_logged(scenario, progress_every_s, None)
}

/// [`simulate`], also writing the trajectory log (`world::trajectory`) into `log_dir` if given.
pub fn simulate_logged(
    scenario: &Scenario,
    progress_every_s: Option<f64>,
    log_dir: Option<&Path>,
) -> Result<(World, Summary)> {
    let f = &scenario.file;
    let mut episode = InProcess::new(scenario, None, |_| {
        attention::build(&f.policy.name, f.policy.weights_path())
    })?;
    let started = Instant::now();
    let mut progress = progress_every_s.map(|every| {
        let total = episode.world.book().total() as u64;
        Reporter::new(Display::choose(false), "sim", "tasks", total, 0)
            .lines_every(Duration::from_secs_f64(every.max(0.0)))
    });
    let mut tick_ms = Vec::new();
    let mut log = Recorder::open(log_dir, &episode.world, "sim");
    while episode.running() {
        let tick_start = Instant::now();
        episode.tick();
        tick_ms.push(tick_start.elapsed().as_secs_f64() * 1e3);
        log.record(&episode.world);
        if let Some(progress) = &mut progress {
            progress.update(false, || {
                episode_status(
                    "sim",
                    &EpisodeProgress::of(&episode.world, started.elapsed().as_secs_f64()),
                )
            });
        }
    }
    drop(progress);
    let world = episode.world;
    log.finish(&world);
    let summary = Summary::of(
        &world,
        &RunInfo {
            mode: "sim".into(),
            run_id: "sim".into(),
            wall_s: started.elapsed().as_secs_f64(),
            agents: f.robots.count,
            tick_ms,
        },
    );
    Ok((world, summary))
}
