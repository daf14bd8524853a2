//! Snapshot pieces the brain's tests build.

use glam::Vec2;
use ipc_schema::{Body, BodyStatus, NO_TASK, TaskEntry};

/// An idle robot `id` at `p`, with no task and no claim.
pub fn idle_body(id: u32, p: Vec2) -> Body {
    Body {
        id,
        status: BodyStatus::Idle as u8,
        position: p.into(),
        radius: 0.125,
        task_id: NO_TASK,
        claim_task: NO_TASK,
        ..Body::default()
    }
}

/// Open task `id` from `origin` to `destination`, released at 0.
pub fn task(id: u32, origin: Vec2, destination: Vec2) -> TaskEntry {
    TaskEntry {
        id,
        origin: origin.into(),
        destination: destination.into(),
        reserved: 0,
        release_s: 0.0,
        reserved2: 0,
    }
}
