//! The referee's own checks: how answers are received around a failure.

use super::*;
use scenario::map::GridMap;
use scenario::{Generator, Scenario, ScenarioFile};

fn world_of_two() -> World {
    let mut f = ScenarioFile {
        name: "unit".into(),
        ..ScenarioFile::default()
    };
    f.robots.count = 2;
    f.tasks.count = 4;
    f.tasks.window = 2;
    f.tasks.generator = Generator::Uniform;
    let map = GridMap::from_rows(&["......", "......", "......"], 1.0).unwrap();
    let s = Scenario::from_parts(f, map).unwrap();
    let mut w = World::new(&s).unwrap();
    w.join(0, 4000).unwrap();
    w.join(1, 4001).unwrap();
    w
}

fn answer(id: u32, pid: u32, tick: u64) -> AgentState {
    AgentState {
        robot_id: id,
        pid,
        tick,
        status: BodyStatus::Idle as u8,
        ..AgentState::default()
    }
}

#[test]
fn a_dead_process_last_word_is_stale_but_a_stranger_is_a_violation() {
    let mut w = world_of_two();
    w.fail(1);
    let tick = w.tick();
    // Queued by robot 1's process just before it died: dropped quietly.
    assert_eq!(w.receive(&answer(1, 4001, tick)), Receipt::Stale);
    assert_eq!(w.metrics().violations_total(), 0);
    // The same failed robot spoken for by another process: counted.
    assert_eq!(
        w.receive(&answer(1, 4999, tick)),
        Receipt::Rejected(Violation::UnknownRobot)
    );
    assert_eq!(w.metrics().violations_total(), 1);
    // The live robot is unaffected.
    assert_eq!(w.receive(&answer(0, 4000, tick)), Receipt::Accepted);
}

#[test]
fn a_busy_robot_that_stands_still_stalls_and_an_idle_one_does_not() {
    let mut w = world_of_two();
    let dt = w.scenario().file.sim.dt_s as f64;
    // Robot 0 claims task 0 and then stands still; robot 1 stays idle and still.
    let claim = |tick| AgentState {
        claim_task: 0,
        claim_eta_s: 1.0,
        claim_tick: 0,
        ..answer(0, 4000, tick)
    };
    for _ in 0..8 {
        let tick = w.tick();
        assert_eq!(w.receive(&claim(tick)), Receipt::Accepted);
        assert_eq!(w.receive(&answer(1, 4001, tick)), Receipt::Accepted);
        w.step();
    }
    assert_eq!(w.robots()[0].status, BodyStatus::ToPickup);
    let m = w.metrics();
    // Booked in the first step, stalled from then on: eight ticks, robot 1 never.
    assert!((m.max_stall_s - 8.0 * dt).abs() < 1e-9, "{m:?}");
    assert!((m.stalled_robot_s - 8.0 * dt).abs() < 1e-9, "{m:?}");
    // Moving at full speed ends the stall; the longest one is kept.
    let tick = w.tick();
    let moving = AgentState {
        cmd_velocity: [0.5, 0.0],
        ..claim(tick)
    };
    assert_eq!(w.receive(&moving), Receipt::Accepted);
    assert_eq!(w.receive(&answer(1, 4001, tick)), Receipt::Accepted);
    w.step();
    assert_eq!(w.robots()[0].stall_s, 0.0);
    assert!((w.metrics().max_stall_s - 8.0 * dt).abs() < 1e-9);
}

#[test]
fn the_command_watchdog_brakes_a_silent_robot_after_its_timeout_and_flags_it_stale() {
    let mut w = world_of_two();
    w.scenario.file.sim.command_timeout_s = 0.5; // two ticks of 0.25 s
    w.scenario.file.robots.max_decel_mps2 = 2.0; // 0.5 m/s less per tick
    let tick = w.tick();
    let moving = |tick| AgentState {
        cmd_velocity: [1.0, 0.0],
        ..answer(0, 4000, tick)
    };
    assert_eq!(w.receive(&moving(tick)), Receipt::Accepted);
    assert_eq!(w.receive(&answer(1, 4001, tick)), Receipt::Accepted);
    w.step();
    assert!(!w.robots()[0].stale);
    // Robot 0 falls silent: its last command stands for the timeout, then it brakes.
    let mut speeds = Vec::new();
    for _ in 0..5 {
        let tick = w.tick();
        assert_eq!(w.receive(&answer(1, 4001, tick)), Receipt::Accepted);
        w.step();
        assert!(w.robots()[0].stale && !w.robots()[1].stale);
        speeds.push(w.robots()[0].velocity.length());
    }
    assert_eq!(speeds, vec![1.0, 1.0, 0.5, 0.0, 0.0]);
    assert_eq!(w.metrics().deadline_misses, 5);
    // It answers again: no longer stale.
    let tick = w.tick();
    assert_eq!(w.receive(&answer(0, 4000, tick)), Receipt::Accepted);
    assert_eq!(w.receive(&answer(1, 4001, tick)), Receipt::Accepted);
    w.step();
    assert!(!w.robots()[0].stale);
}

/// Two robots commanded at 0.5 m/s along +x for `ticks` ticks with `[delays]` `d`: the world,
/// and each robot's positions tick by tick.
fn drive_with_delays(
    d: scenario::DelaysSection,
    seed: u64,
    ticks: usize,
) -> (World, Vec<[f32; 2]>) {
    let mut w = world_of_two();
    w.scenario.file.delays = d;
    w.delays = Delays::new(&w.scenario.file.delays, seed, w.scenario.file.sim.dt_s);
    let mut xs = Vec::new();
    for _ in 0..ticks {
        let tick = w.tick();
        for (id, pid) in [(0, 4000), (1, 4001)] {
            let a = AgentState {
                cmd_velocity: [0.5, 0.0],
                ..answer(id, pid, tick)
            };
            assert_eq!(w.receive(&a), Receipt::Accepted);
        }
        w.step();
        xs.push([w.robots()[0].position.x, w.robots()[1].position.x]);
    }
    (w, xs)
}

#[test]
fn paused_robots_stand_still_whatever_they_command_and_the_same_seed_pauses_the_same() {
    let d = scenario::DelaysSection {
        rate_per_s: 0.5,
        min_s: 1.0,
        max_s: 2.0,
        ..Default::default()
    };
    let dt = 0.25;
    let (w, xs) = drive_with_delays(d.clone(), 7, 200);
    let m = w.metrics();
    assert!(m.pauses > 0, "{m:?}");
    // Each pause lasts 1-2 s and nothing else stops the robots: every tick a robot did not
    // move is a paused one, and the paused time is what the pauses add up to.
    let still: usize = (1..xs.len())
        .map(|k| (0..2).filter(|&r| xs[k][r] == xs[k - 1][r]).count())
        .sum();
    assert!(still > 0);
    assert!(
        (m.paused_robot_s - still as f64 * dt).abs() < 1.5 * dt,
        "{m:?}, still {still}"
    );
    assert!(
        m.paused_robot_s >= m.pauses as f64 * (1.0 - dt) - 2.0 * 2.0,
        "{m:?}"
    );
    assert!(m.paused_robot_s <= m.pauses as f64 * (2.0 + dt), "{m:?}");
    // Reproducible from the seed; another seed pauses differently; off means never.
    assert_eq!(drive_with_delays(d.clone(), 7, 200).1, xs);
    assert_ne!(drive_with_delays(d, 8, 200).1, xs);
    let (w, _) = drive_with_delays(scenario::DelaysSection::default(), 7, 200);
    assert_eq!((w.metrics().pauses, w.metrics().paused_robot_s), (0, 0.0));
}

#[test]
fn gaussian_pause_lengths_centre_on_their_mean_ratio_within_the_bounds() {
    let d = scenario::DelaysSection {
        rate_per_s: 1.0,
        min_s: 2.0,
        max_s: 10.0,
        duration: scenario::PauseDuration::Gaussian,
        mean_ratio: 0.25,
        std_ratio: 0.1,
    };
    let mut delays = Delays::new(&d, 3, 0.25).unwrap();
    let lengths: Vec<f64> = (0..4000).map(|_| delays.length()).collect();
    assert!(lengths.iter().all(|l| (2.0..=10.0).contains(l)));
    let mean = lengths.iter().sum::<f64>() / lengths.len() as f64;
    // Mean 2 + 0.25 * 8 = 4, sd 0.8: the sample mean of 4000 is within 0.1 of it.
    assert!((mean - 4.0).abs() < 0.1, "mean {mean}");
}
