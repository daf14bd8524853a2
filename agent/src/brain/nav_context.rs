//! What every brain of one map shares: the planning grid, the obstacle edges, the distance
//! fields of the open tasks' origins and A*'s map-sized buffers ([`NavContext`]), and the path
//! oracle a decision reads from those fields ([`FieldPaths`]).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use allocator::RobotView;
use scenario::map::GridMap;
use scenario::planning::shared::MappedField;

use crate::grid::{CellGraph, GridShare};
use crate::nav::astar::AStar;
use crate::nav::field::DistanceField;
use crate::nav::grid::PlanningGrid;
use crate::orca::ObstacleSet;

pub use scenario::planning::PLANNING_MARGIN_M;

/// Static knowledge shared by every brain of one map: built once per process (or once for all
/// robots of an in-process simulation).
#[derive(Debug)]
pub struct NavContext {
    /// Occupancy inflated by the robot radius, for A*.
    pub grid: PlanningGrid,
    /// Obstacle polygons for ORCA.
    pub obstacles: ObstacleSet,
    /// The free cells and their side neighbours, for grid navigation.
    pub cells: CellGraph,
    /// What the brains of this context share in the grid protocol: the tick's steps and the
    /// goal fields ([`GridShare`]).
    pub grid_share: GridShare,
    /// Distance fields of open tasks' origins, shared by the brains that use this context:
    /// one per process in `dcmrta run`, one for the whole fleet in `dcmrta sim`. A field
    /// depends on the origin alone, so sharing it changes no number.
    origin_fields: Mutex<OriginFields>,
    /// A* planners, lent to one brain at a time ([`NavContext::planner`]). A planner's buffers
    /// are map-sized (16 bytes a cell), so one per brain would not fit thousands of brains on a
    /// large map in one `sim` process; a query's answer does not depend on the buffers it used.
    planners: Mutex<Vec<AStar>>,
    /// The run's folder of complete origin fields written by the world
    /// ([`scenario::planning::shared`]), in an agent process of `dcmrta run`.
    shared_fields: OnceLock<PathBuf>,
    /// Origin fields mapped from the world's files, and searched here.
    fields_mapped: AtomicU64,
    fields_searched: AtomicU64,
}

/// An A* planner lent by [`NavContext::planner`]; it goes back to the context when dropped.
pub struct PlannerLease<'a> {
    planner: Option<AStar>,
    home: &'a Mutex<Vec<AStar>>,
}

impl std::ops::Deref for PlannerLease<'_> {
    type Target = AStar;

    fn deref(&self) -> &AStar {
        self.planner
            .as_ref()
            .expect("a lease holds its planner until dropped")
    }
}

impl std::ops::DerefMut for PlannerLease<'_> {
    fn deref_mut(&mut self) -> &mut AStar {
        self.planner
            .as_mut()
            .expect("a lease holds its planner until dropped")
    }
}

impl Drop for PlannerLease<'_> {
    fn drop(&mut self) {
        if let Some(p) = self.planner.take() {
            self.home.lock().unwrap_or_else(|e| e.into_inner()).push(p);
        }
    }
}

/// Distance fields by origin point (`f32` bits); `None` where the grid has no free cell.
type OriginFields = BTreeMap<(u32, u32), Option<SharedField>>;

/// A distance field that brains of one process extend as they ask it.
pub type SharedField = Arc<Mutex<DistanceField>>;

/// The field behind a [`SharedField`] (a poisoned lock still holds a consistent field: a search
/// step settles one cell at a time).
pub(super) fn lock(field: &SharedField) -> MutexGuard<'_, DistanceField> {
    field.lock().unwrap_or_else(|e| e.into_inner())
}

fn origin_key(p: [f32; 2]) -> (u32, u32) {
    (p[0].to_bits(), p[1].to_bits())
}

impl NavContext {
    /// Builds the navigation context of `map` for robots of `radius_m`. Paths are planned with
    /// [`PLANNING_MARGIN_M`] of clearance beyond the radius where the cells allow it (never so
    /// much that a one-cell aisle closes), so that string-pulled waypoints do not sit on shelf
    /// corners where ORCA's obstacle lines would hold the robot back from them.
    pub fn new(map: &GridMap, radius_m: f32) -> Self {
        let planning_radius = scenario::planning::planning_radius(radius_m, map.cell_size);
        let grid = PlanningGrid::new(map, planning_radius);
        Self {
            grid,
            obstacles: ObstacleSet::from_grid_map(map),
            cells: CellGraph::new(map),
            grid_share: GridShare::default(),
            origin_fields: Mutex::new(BTreeMap::new()),
            planners: Mutex::new(Vec::new()),
            shared_fields: OnceLock::new(),
            fields_mapped: AtomicU64::new(0),
            fields_searched: AtomicU64::new(0),
        }
    }

    /// Reads the open tasks' origin fields from the complete ones the world writes into `dir`
    /// where they exist (one lookup per question, the memory shared by every process of the
    /// run), and searches the others here as before: both answer the same to the bit.
    pub fn share_fields_from(&self, dir: PathBuf) {
        let _ = self.shared_fields.set(dir);
    }

    /// How many origin fields were mapped from the world's files and how many were searched
    /// here, so far.
    pub fn field_counts(&self) -> (u64, u64) {
        (
            self.fields_mapped.load(Ordering::Relaxed),
            self.fields_searched.load(Ordering::Relaxed),
        )
    }

    /// `o`'s field: mapped from the world's file if there is one, else a new search.
    fn new_origin_field(&self, o: [f32; 2]) -> Option<SharedField> {
        if let Some(dir) = self.shared_fields.get() {
            match MappedField::open(dir, &self.grid, o) {
                Ok(Some(m)) => {
                    self.fields_mapped.fetch_add(1, Ordering::Relaxed);
                    return Some(Arc::new(Mutex::new(DistanceField::shared(m))));
                }
                Ok(None) => {}
                // A file that does not fit is the world's bug or someone else's file: search
                // the field here (the same numbers) and say so once per field.
                Err(e) => tracing::warn!("{e}; searching the field here instead"),
            }
        }
        self.fields_searched.fetch_add(1, Ordering::Relaxed);
        DistanceField::new(&self.grid, o).map(|f| Arc::new(Mutex::new(f)))
    }

    /// An A* planner for this context's grid: a free one of the context's, or a new one (as
    /// many exist as brains plan at the same moment: one in a process of one robot, one for a
    /// whole single-threaded `sim`).
    pub fn planner(&self) -> PlannerLease<'_> {
        let free = self
            .planners
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop();
        PlannerLease {
            planner: Some(free.unwrap_or_default()),
            home: &self.planners,
        }
    }

    /// The distance fields of `origins`, the open tasks' (started on first use, searched as
    /// far as asked), in their order; the fields of every other origin are dropped.
    pub fn origin_fields(
        &self,
        origins: impl IntoIterator<Item = [f32; 2]>,
    ) -> Vec<Option<SharedField>> {
        let mut cache = self.origin_fields.lock().unwrap_or_else(|e| e.into_inner());
        let mut out = Vec::new();
        let mut keys = Vec::new();
        for o in origins {
            let key = origin_key(o);
            let field = cache.entry(key).or_insert_with(|| self.new_origin_field(o));
            out.push(field.clone());
            keys.push(key);
        }
        keys.sort_unstable();
        cache.retain(|k, _| keys.binary_search(k).is_ok());
        out
    }

    /// The distance field of one origin `o` (started on first use, as in
    /// [`NavContext::origin_fields`]), for a decision that needs only the fields of the tasks it
    /// refines; [`NavContext::keep_origins`] drops the others.
    pub fn origin_field(&self, o: [f32; 2]) -> Option<SharedField> {
        let mut cache = self.origin_fields.lock().unwrap_or_else(|e| e.into_inner());
        cache
            .entry(origin_key(o))
            .or_insert_with(|| self.new_origin_field(o))
            .clone()
    }

    /// Drops the fields of every origin not in `origins` (the open tasks').
    pub fn keep_origins(&self, origins: impl IntoIterator<Item = [f32; 2]>) {
        let mut keys: Vec<_> = origins.into_iter().map(origin_key).collect();
        keys.sort_unstable();
        let mut cache = self.origin_fields.lock().unwrap_or_else(|e| e.into_inner());
        cache.retain(|k, _| keys.binary_search(k).is_ok());
    }
}

/// The path oracle of one decision ([`allocator::PathOracle`]): the shared fields of the
/// snapshot's tasks, in its order, asked from the decider's and the other robots' positions.
pub(super) struct FieldPaths<'a> {
    pub(super) fields: &'a [Option<SharedField>],
    pub(super) grid: &'a PlanningGrid,
    pub(super) me: [f32; 2],
    pub(super) others: &'a [RobotView],
}

impl std::fmt::Debug for FieldPaths<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FieldPaths")
            .field("tasks", &self.fields.len())
            .field("others", &self.others.len())
            .finish_non_exhaustive()
    }
}

impl allocator::PathOracle for FieldPaths<'_> {
    fn path_m(&self, task: usize, who: Option<usize>) -> f32 {
        let Some(field) = &self.fields[task] else {
            return f32::INFINITY;
        };
        let from = who.map_or(self.me, |j| self.others[j].position);
        lock(field).distance_from(self.grid, from)
    }
}
