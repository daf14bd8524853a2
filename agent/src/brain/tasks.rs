//! The brain's task side: settling a pending claim against the world's booking and the relayed
//! claims, and the claim it answers with (the decision itself is `decision.rs`).

use allocator::claims::competes;
use allocator::{Claim, resolve};
use glam::Vec2;
use ipc_schema::{AgentState, Body, BodyStatus, NO_TASK, WorldSnapshot};

use super::Brain;

/// A task the robot claims or works on, as it saw it in the open window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Job {
    pub(super) task: u32,
    pub(super) origin: Vec2,
    pub(super) destination: Vec2,
    pub(super) length_m: f32,
    pub(super) claim_tick: u64,
    pub(super) eta_s: f32,
}

impl Job {
    /// Where the robot drives: the origin until it picked the task up, then the destination.
    pub(super) fn goal(&self, status: BodyStatus) -> Vec2 {
        if status == BodyStatus::ToDelivery {
            self.destination
        } else {
            self.origin
        }
    }
}

/// The claim `b` relays for `task`, if it competes for it under the claim rule
/// ([`competes`]).
pub(super) fn competing_claim(b: &Body, task: u32) -> Option<Claim> {
    let active = BodyStatus::from_u8(b.status).is_some_and(|s| s.is_active());
    competes(task, b.claim_task, b.task_id, active).then_some(Claim {
        robot: b.id,
        tick: b.claim_tick,
        eta_s: b.claim_eta_s,
    })
}

/// The task `b` claims before `tick` in competition with robot `me`, if any: such a claim
/// beats any claim `me` makes at `tick` (the rule's earliest tick goes first).
pub(super) fn claimed_before(b: &Body, me: u32, tick: u64) -> Option<u32> {
    (b.id != me && competing_claim(b, b.claim_task).is_some_and(|c| c.tick < tick))
        .then_some(b.claim_task)
}

impl Brain {
    /// Who wins `task` by the claim rule, from the claims relayed in `snap` — the same
    /// computation the world makes when it books.
    pub fn claim_winner(snap: &WorldSnapshot, task: u32) -> Option<u32> {
        resolve(
            snap.bodies()
                .iter()
                .filter_map(|b| competing_claim(b, task)),
        )
        .map(|c| c.robot)
    }

    /// Reconciles the job with the world's booking and settles a pending claim by the rule.
    pub(super) fn settle_task(&mut self, snap: &WorldSnapshot, me: &Body, status: BodyStatus) {
        if me.task_id != NO_TASK {
            match self.job {
                Some(j) if j.task == me.task_id => {}
                _ => {
                    // Booked to a task we do not know (we never claimed it): release it.
                    self.job = None;
                }
            }
            return;
        }
        let Some(j) = self.job else {
            return;
        };
        if status != BodyStatus::Idle {
            return;
        }
        let open = snap.tasks().iter().any(|t| t.id == j.task);
        if open {
            // Not booked yet: the world has not seen our claim (we were late). Keep it.
            return;
        }
        // The task left the window without being booked to us: delivered by us last tick
        // (then our relayed claim is gone), or won by another robot.
        let winner = Self::claim_winner(snap, j.task);
        if winner != Some(self.cfg.id) && me.claim_task == j.task {
            self.claims_lost += 1;
        }
        self.job = None;
        self.path = None;
    }

    /// Writes the job into the answer: the claim (task, first tick, travel-time estimate) and
    /// the time until the robot is free.
    pub(super) fn answer_job(&self, out: &mut AgentState, status: BodyStatus, pos: Vec2) {
        let Some(j) = self.job else {
            return;
        };
        out.claim_task = j.task;
        out.claim_tick = j.claim_tick;
        out.claim_eta_s = j.eta_s;
        let remaining = match status {
            BodyStatus::ToDelivery => pos.distance(j.destination),
            _ => pos.distance(j.origin) + j.length_m,
        };
        out.busy_s = remaining / self.cfg.max_speed;
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;

    use super::*;
    use crate::brain::fixtures::{idle_body, task};
    use crate::brain::{BrainConfig, NavContext};
    use crate::nav::field::DistanceField;
    use allocator::Policy;
    use ipc_schema::SnapshotBuffer;
    use scenario::{Overrides, Scenario};

    /// A body relaying `claim_task` with status `status`, booked to `task_id`.
    fn relaying(id: u32, status: BodyStatus, task_id: u32, claim_task: u32, tick: u64) -> Body {
        Body {
            id,
            status: status as u8,
            task_id,
            claim_task,
            claim_tick: tick,
            claim_eta_s: 1.0,
            ..Body::default()
        }
    }

    #[test]
    fn the_winner_is_found_among_competing_claims_only() {
        let mut snap = SnapshotBuffer::new(4);
        snap.header.n_bodies = 4;
        // The oldest claim is a failed robot's, the next one a robot's booked elsewhere: both
        // stay out, and the task's holder beats the newer claim of a free robot.
        snap.bodies[0] = relaying(0, BodyStatus::Failed, NO_TASK, 7, 1);
        snap.bodies[1] = relaying(1, BodyStatus::ToPickup, 3, 7, 2);
        snap.bodies[2] = relaying(2, BodyStatus::Idle, NO_TASK, 7, 5);
        snap.bodies[3] = relaying(3, BodyStatus::ToPickup, 7, 7, 4);
        assert_eq!(Brain::claim_winner(&snap.view(), 7), Some(3));
        snap.bodies[3].claim_task = 8;
        assert_eq!(Brain::claim_winner(&snap.view(), 7), Some(2));
        assert_eq!(Brain::claim_winner(&snap.view(), 9), None);
    }

    /// Records the answers of every observation's path oracle, every pair asked; claims nothing.
    struct PathRecorder {
        wants_paths: bool,
        seen: Arc<std::sync::Mutex<Vec<Option<Vec<f32>>>>>,
    }

    impl Policy for PathRecorder {
        fn name(&self) -> &'static str {
            "path-recorder"
        }

        fn choose(&mut self, obs: &allocator::Observation) -> Option<u32> {
            // Every pair asked, in the table's layout.
            let table = obs.paths.map(|p| {
                (0..obs.tasks.len())
                    .flat_map(|t| {
                        std::iter::once(None)
                            .chain((0..obs.others.len()).map(Some))
                            .map(move |who| p.path_m(t, who))
                    })
                    .collect()
            });
            self.seen.lock().unwrap().push(table);
            None
        }

        fn wants_paths(&self) -> bool {
            self.wants_paths
        }
    }

    #[test]
    fn a_policy_that_wants_paths_gets_every_robots_path_distance_to_every_origin() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/tight-10.toml");
        let s = Scenario::load(&file, &Overrides::default()).unwrap();
        let nav = Arc::new(NavContext::new(&s.map, s.file.robots.radius_m));
        let grid = &nav.grid;
        // Four free cells far apart: the two robots and the two origins.
        let free: Vec<Vec2> = (0..grid.height())
            .flat_map(|r| (0..grid.width()).map(move |c| (c, r)))
            .filter(|&c| grid.is_free(c))
            .map(|c| grid.cell_center(c))
            .collect();
        let pick = |f: f32| free[((free.len() - 1) as f32 * f) as usize];
        let (me, other) = (pick(0.1), pick(0.9));
        let origins = [pick(0.35), pick(0.6)];
        let mut snap = SnapshotBuffer::new(2);
        snap.header.tick = 1;
        snap.header.dt = 0.25;
        snap.header.n_bodies = 2;
        for (id, p) in [(0u32, me), (1, other)] {
            snap.bodies[id as usize] = idle_body(id, p);
        }
        snap.header.n_tasks = 2;
        for (i, o) in origins.iter().enumerate() {
            snap.header.tasks[i] = task(5 + i as u32, *o, me);
        }
        for want_table in [true, false] {
            let seen = Arc::new(std::sync::Mutex::new(Vec::new()));
            let policy = Box::new(PathRecorder {
                wants_paths: want_table,
                seen: Arc::clone(&seen),
            });
            let mut brain = Brain::new(
                BrainConfig::from_scenario(&s.file, 0),
                Arc::clone(&nav),
                policy,
            );
            brain.decide(&snap.view(), me);
            brain.decide(&snap.view(), me); // the second decision reads the kept fields
            let seen = seen.lock().unwrap();
            assert_eq!(seen.len(), 2);
            for table in seen.iter() {
                if !want_table {
                    assert!(table.is_none(), "no table wanted");
                    continue;
                }
                let table = table
                    .as_ref()
                    .expect("a table for a policy that wants paths");
                assert_eq!(table.len(), 2 * 2);
                for (i, o) in origins.iter().enumerate() {
                    let mut field = DistanceField::new(grid, (*o).into()).unwrap();
                    for (j, p) in [me, other].iter().enumerate() {
                        let d = table[i * 2 + j];
                        assert_eq!(d, field.distance_from(grid, (*p).into()));
                        assert!(d.is_finite() && d >= o.distance(*p) - 1e-4);
                    }
                }
            }
        }
    }
}
