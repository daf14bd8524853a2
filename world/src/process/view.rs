//! [`RunView`]: the run's view file, written by the world before its first tick.

use crate::referee::World;

/// The run's view file (`ipc_transport::VIEW_FILE`): what viewers (`dcmrta watch`) and
/// robots written in other languages (the Python example brain) need beside the snapshots: the
/// trajectory log's header (map rows, every task's points by id, radius, dt, scenario, seed)
/// and the limits a robot must keep.
#[derive(serde::Serialize)]
pub(super) struct RunView {
    #[serde(flatten)]
    header: crate::trajectory::Header,
    /// `robots.max_speed_mps`: a faster command is clamped and counted as a violation.
    max_speed_mps: f32,
    /// `tasks.arrival_tolerance_m`: how close a robot's centre must come to a task's point.
    arrival_tolerance_m: f32,
    /// `robots.sensing_radius_m`.
    sensing_radius_m: f32,
}

impl RunView {
    pub(super) fn of(world: &World, mode: &str) -> Self {
        let f = &world.scenario().file;
        let stride = crate::trajectory::default_stride(world.robots().len());
        Self {
            header: crate::trajectory::header_of(world, mode, stride),
            max_speed_mps: f.robots.max_speed_mps,
            arrival_tolerance_m: f.tasks.arrival_tolerance_m,
            sensing_radius_m: f.robots.sensing_radius_m,
        }
    }

    pub(super) fn json(&self) -> String {
        serde_json::to_string(self).expect("the view is plain data")
    }
}
