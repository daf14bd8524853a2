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
