//! One decision: the observation the policy reads (task views with path distance `k` and
//! length `l`, the other robots, the path oracle) and the job it proposes ([`Decider`]). A
//! [`Decider`] holds the policy and what one robot's decisions keep between them; the brain runs
//! it in the tick, or beside the tick in a thread of its own ([`super::beside`]).

use std::collections::BTreeMap;
use std::sync::Arc;

use allocator::refine::{DecisionContext, choose_refining};
use allocator::{Policy, RobotView, TaskView};
use glam::Vec2;
use ipc_schema::{BodyStatus, WorldSnapshot};

use super::nav_context::{FieldPaths, NavContext, SharedField, lock};
use super::tasks::{Job, claimed_before};
use crate::nav::path::path_distance;

/// What a robot's decisions need of its configuration.
#[derive(Clone, Copy, Debug)]
pub(super) struct DecisionConfig {
    /// The robot's id.
    pub(super) id: u32,
    /// Its max speed; m/s (the claim's travel-time estimate).
    pub(super) max_speed: f32,
    /// Grid navigation: path distances from the shared origin fields instead of A*.
    pub(super) grid: bool,
}

/// The policy of one robot and what its decisions keep: task lengths, exact pickup distances
/// from the cell it stands on, and the buffers of the observation.
pub(super) struct Decider {
    cfg: DecisionConfig,
    nav: Arc<NavContext>,
    policy: Box<dyn Policy>,
    task_length: BTreeMap<u32, f32>,
    open_ids: Vec<u32>,
    claimed_ids: Vec<u32>,
    /// Exact pickup distances `task -> (robot cell, k)`, valid while the robot stays in that
    /// cell (idle robots decide every tick from the same spot).
    pickup_cache: BTreeMap<u32, (scenario::map::Cell, f32)>,
    exact: Vec<bool>,
    origins: Vec<Vec2>,
    views: Vec<TaskView>,
    others: Vec<RobotView>,
    /// The distance fields of the snapshot's tasks, for the observation's path oracle
    /// ([`allocator::Observation::paths`]).
    reach_fields: Vec<Option<SharedField>>,
}

impl Decider {
    /// A decider for the robot of `cfg` choosing with `policy` over the maps of `nav`.
    pub(super) fn new(cfg: DecisionConfig, nav: Arc<NavContext>, policy: Box<dyn Policy>) -> Self {
        Self {
            cfg,
            nav,
            policy,
            task_length: BTreeMap::new(),
            open_ids: Vec::new(),
            claimed_ids: Vec::new(),
            pickup_cache: BTreeMap::new(),
            exact: Vec::new(),
            origins: Vec::new(),
            views: Vec::new(),
            others: Vec::new(),
            reach_fields: Vec::new(),
        }
    }

    /// Warms the policy up before the first tick ([`Policy::warm_up`]).
    pub(super) fn warm_up(&mut self) {
        self.policy.warm_up();
    }

    /// Asks the policy for a task, from `snap` with the robot at `pos`: the job to claim, or
    /// `None` (nothing available, or the policy waits).
    pub(super) fn decide(&mut self, snap: &WorldSnapshot, pos: Vec2) -> Option<Job> {
        let nav = Arc::clone(&self.nav);
        let lazy = self.policy.lazy_distances();
        self.open_ids.clear();
        self.open_ids.extend(snap.tasks().iter().map(|t| t.id));
        self.open_ids.sort_unstable();
        let open = &self.open_ids;
        self.pickup_cache
            .retain(|id, _| open.binary_search(id).is_ok());
        if self.task_length.len() > 4 * ipc_schema::MAX_OPEN_TASKS {
            self.task_length
                .retain(|id, _| open.binary_search(id).is_ok());
        }
        // Tasks with a competing claim of another robot made before now: such a claim beats
        // any claim we could make (one pass over the bodies, not one per task).
        self.claimed_ids.clear();
        for b in snap.bodies() {
            if let Some(task) = claimed_before(b, self.cfg.id, snap.tick)
                && self.open_ids.binary_search(&task).is_ok()
            {
                self.claimed_ids.push(task);
            }
        }
        self.claimed_ids.sort_unstable();
        let my_cell = nav.grid.cell_of(pos);
        // Grid navigation reads path distances from the process's shared fields of the open
        // tasks' origins (one lookup each, no search per robot); free navigation plans each
        // with A* and string pulling, as the paper's robots do.
        let by_field = self.cfg.grid;
        let along_path = self.policy.wants_paths();
        // A policy that reads every task's distances gets every field; one that refines only
        // what it chooses (nearest, regret) asks for those fields alone: where a field is not
        // in the world's files yet, each one asked is a search here.
        let origins = snap.tasks().iter().map(|t| t.origin);
        self.reach_fields.clear();
        if along_path || (by_field && !lazy) {
            self.reach_fields = nav.origin_fields(origins);
        } else if by_field {
            nav.keep_origins(origins);
        }
        self.views.clear();
        self.exact.clear();
        self.origins.clear();
        for (i, t) in snap.tasks().iter().enumerate() {
            let origin = Vec2::from(t.origin);
            let destination = Vec2::from(t.destination);
            // `k`: exact if known from this cell, else the straight line (a lower bound).
            let (k, exact) = match self.pickup_cache.get(&t.id) {
                Some(&(cell, k)) if Some(cell) == my_cell => (k, true),
                _ => (pos.distance(origin), false),
            };
            let l = if lazy {
                origin.distance(destination)
            } else {
                let field = self.reach_fields.get(i).cloned().flatten();
                self.task_length_of(t.id, origin, destination, field.as_ref())
            };
            self.views.push(TaskView {
                id: t.id,
                origin: t.origin,
                destination: t.destination,
                pickup_distance_m: k,
                length_m: l,
                claimed: self.claimed_ids.binary_search(&t.id).is_ok(),
            });
            self.exact.push(exact);
            self.origins.push(origin);
        }
        self.others.clear();
        for b in snap.bodies() {
            let active = BodyStatus::from_u8(b.status).is_some_and(|s| s.is_active());
            if active && b.id != self.cfg.id {
                self.others.push(RobotView {
                    id: b.id,
                    position: b.position,
                    busy_s: b.busy_s,
                });
            }
        }
        let oracle = FieldPaths {
            fields: &self.reach_fields,
            grid: &nav.grid,
            me: pos.into(),
            others: &self.others,
        };
        let ctx = DecisionContext {
            me: RobotView::idle(self.cfg.id, pos.into()),
            max_speed: self.cfg.max_speed,
            time_s: snap.time_s,
            others: &self.others,
            paths: along_path.then_some(&oracle as &dyn allocator::PathOracle),
        };
        let (cache, origins, fields) = (&mut self.pickup_cache, &self.origins, &self.reach_fields);
        let mut planner = (!by_field).then(|| nav.planner());
        // Views are in snapshot order, so task i of the views is task i of the snapshot.
        let tasks = snap.tasks();
        let choice = choose_refining(
            self.policy.as_mut(),
            ctx,
            &mut self.views,
            &mut self.exact,
            |i| {
                let k = match planner.as_mut() {
                    Some(planner) => {
                        path_distance(planner, &nav.grid, pos, origins[i]).unwrap_or(f32::INFINITY)
                    }
                    None => fields
                        .get(i)
                        .cloned()
                        .flatten()
                        .or_else(|| nav.origin_field(tasks[i].origin))
                        .map_or(f32::INFINITY, |f| {
                            lock(&f).distance_from(&nav.grid, pos.into())
                        }),
                };
                if let Some(cell) = my_cell {
                    cache.insert(tasks[i].id, (cell, k));
                }
                k
            },
        );
        let task = choice?;
        let Some(v) = self
            .views
            .iter()
            .zip(&self.exact)
            .find(|(v, exact)| v.id == task && **exact && v.is_available())
            .map(|(v, _)| *v)
        else {
            return None; // a policy bug must not become a bad claim
        };
        let field = tasks
            .iter()
            .position(|t| t.id == task)
            .and_then(|i| self.reach_fields.get(i).cloned().flatten())
            .or_else(|| by_field.then(|| nav.origin_field(v.origin)).flatten());
        let length_m = self.task_length_of(
            task,
            Vec2::from(v.origin),
            Vec2::from(v.destination),
            field.as_ref(),
        );
        // A claim ends the decisions until the robot is free again: let go of the fields.
        self.reach_fields.clear();
        Some(Job {
            task,
            origin: Vec2::from(v.origin),
            destination: Vec2::from(v.destination),
            length_m,
            claim_tick: snap.tick,
            eta_s: v.pickup_distance_m / self.cfg.max_speed,
        })
    }

    /// Path length from a task's origin to its destination, computed once per task: read from
    /// the origin's shared `field` in grid navigation, planned with A* otherwise.
    fn task_length_of(
        &mut self,
        task: u32,
        origin: Vec2,
        destination: Vec2,
        field: Option<&SharedField>,
    ) -> f32 {
        if let Some(&l) = self.task_length.get(&task) {
            return l;
        }
        let l = match field {
            Some(f) if self.cfg.grid => lock(f).distance_from(&self.nav.grid, destination.into()),
            _ => path_distance(&mut self.nav.planner(), &self.nav.grid, origin, destination)
                .unwrap_or(f32::INFINITY),
        };
        self.task_length.insert(task, l);
        l
    }
}
