//! `dcmrta sim`: the whole episode in one process — the same referee (`world::referee::World`)
//! and the same brains (`agent::brain::Brain`) as the multi-process runtime, called in one loop
//! instead of over shared memory. Lockstep by construction.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use agent::brain::{Brain, BrainConfig, NavContext};
use anyhow::Result;
use ipc_schema::{EpisodeState, WorldSnapshot};
use world::referee::{Outcome, World};
use world::results::{RunInfo, Summary};
use world::scenario::Scenario;
use world::trajectory::Recorder;

/// Runs `scenario` to its end in this process; progress lines on stderr every
/// `progress_every_s` seconds when given.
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
    let mut world = World::new(scenario)?;
    let nav = Arc::new(NavContext::new(&scenario.map, f.robots.radius_m));
    let mut brains = Vec::with_capacity(f.robots.count);
    for id in 0..f.robots.count as u32 {
        world
            .join(id, 0)
            .map_err(|e| anyhow::anyhow!("robot {id} cannot join: {e:?}"))?;
        brains.push(Brain::new(
            BrainConfig::from_scenario(f, id),
            Arc::clone(&nav),
            allocator::build(&f.policy.name, f.policy.weights_path())?,
        ));
    }
    let mut snap: Box<WorldSnapshot> = WorldSnapshot::boxed();
    let started = Instant::now();
    let mut last_progress = Instant::now();
    let mut tick_ms = Vec::new();
    let mut log = Recorder::open(log_dir, &world, "sim");
    while world.outcome() == Outcome::Running {
        let tick_start = Instant::now();
        world.write_snapshot(EpisodeState::Running, &mut snap);
        // Phase 1: every brain computes from the same immutable snapshot; phase 2: the referee
        // commits. Results cannot depend on the order robots are processed in.
        for brain in &mut brains {
            let state = brain.step(&snap);
            world.receive(&state);
        }
        world.step();
        tick_ms.push(tick_start.elapsed().as_secs_f64() * 1e3);
        log.record(&world);
        if let Some(every) = progress_every_s
            && last_progress.elapsed().as_secs_f64() >= every
        {
            let t = world.task_figures();
            eprintln!(
                "[sim] tick {} t={:.1}s delivered {}/{} {:.0} ticks/s",
                world.tick(),
                world.time_s(),
                t.delivered,
                world.book().total(),
                world.tick() as f64 / started.elapsed().as_secs_f64()
            );
            last_progress = Instant::now();
        }
    }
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
