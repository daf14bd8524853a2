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
