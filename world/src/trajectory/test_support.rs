//! What the trajectory tests share: a scratch folder, a small world, a step with chosen
//! velocities, and a whole log read back.

use std::path::{Path, PathBuf};

use glam::Vec2;
use ipc_schema::{AgentState, BodyStatus, SCHEMA_VERSION};

use super::{Frame, Header, TrajectoryReader};
use crate::referee::World;
use scenario::map::GridMap;
use scenario::{Generator, Scenario, ScenarioFile};

/// An empty folder of its own for the test `name`.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dcmrta-traj-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 10×5 map with a 2-cell wall, five tasks, and `robots` joined robots.
pub fn world(robots: usize) -> World {
    let mut f = ScenarioFile {
        name: "unit".into(),
        ..ScenarioFile::default()
    };
    f.robots.count = robots;
    f.tasks.count = 5;
    f.tasks.window = 3;
    f.tasks.generator = Generator::Uniform;
    let map = GridMap::from_rows(
        &[
            "..........",
            "..........",
            "....@@....",
            "..........",
            "..........",
        ],
        1.0,
    )
    .unwrap();
    let s = Scenario::from_parts(f, map).unwrap();
    let mut w = World::new(&s).unwrap();
    for id in 0..robots as u32 {
        w.join(id, 0).unwrap();
    }
    w
}

/// Answers every active robot with the velocity `v(id, position)`, then steps.
pub fn step_with(w: &mut World, v: impl Fn(u32, Vec2) -> Vec2) {
    let answers: Vec<AgentState> = w
        .robots()
        .iter()
        .enumerate()
        .filter(|(_, r)| r.status.is_active())
        .map(|(id, r)| AgentState {
            schema_version: SCHEMA_VERSION,
            robot_id: id as u32,
            tick: w.tick(),
            status: BodyStatus::Idle as u8,
            cmd_velocity: v(id as u32, r.position).into(),
            ..AgentState::default()
        })
        .collect();
    for a in &answers {
        w.receive(a);
    }
    w.step();
}

/// The header, every frame and the truncation flag of the log at `path`.
pub fn read_all(path: &Path) -> (Header, Vec<Frame>, bool) {
    let mut r = TrajectoryReader::open(path).unwrap();
    let mut frames = Vec::new();
    let mut f = Frame::default();
    while r.next_frame(&mut f).unwrap() {
        frames.push(f.clone());
    }
    (r.header().clone(), frames, r.truncated())
}
