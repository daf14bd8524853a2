//! What every brain of one map shares: the planning grid, the obstacle edges and the distance
//! fields of the open tasks' origins ([`NavContext`]), and the path oracle a decision reads
//! from those fields ([`FieldPaths`]).

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use allocator::RobotView;
use scenario::map::GridMap;

use crate::grid::{CellGraph, StepCache};
use crate::nav::field::DistanceField;
use crate::nav::grid::PlanningGrid;
use crate::orca::ObstacleSet;

/// Extra clearance of planned paths beyond the robot radius; metres.
pub const PLANNING_MARGIN_M: f32 = 0.1;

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
    /// The grid protocol's tick shared by the brains of this context ([`StepCache`]).
    pub grid_steps: StepCache,
    /// Distance fields of open tasks' origins, shared by the brains that use this context:
    /// one per process in `dcmrta run`, one for the whole fleet in `dcmrta sim`. A field
    /// depends on the origin alone, so sharing it changes no number.
    origin_fields: Mutex<OriginFields>,
}

/// Distance fields by origin point (`f32` bits); `None` where the grid has no free cell.
type OriginFields = BTreeMap<(u32, u32), Option<SharedField>>;

/// A distance field that brains of one process extend as they ask it.
pub type SharedField = Arc<Mutex<DistanceField>>;

fn origin_key(p: [f32; 2]) -> (u32, u32) {
    (p[0].to_bits(), p[1].to_bits())
}

impl NavContext {
    /// Builds the navigation context of `map` for robots of `radius_m`. Paths are planned with
    /// [`PLANNING_MARGIN_M`] of clearance beyond the radius where the cells allow it (never so
    /// much that a one-cell aisle closes), so that string-pulled waypoints do not sit on shelf
    /// corners where ORCA's obstacle lines would hold the robot back from them.
    pub fn new(map: &GridMap, radius_m: f32) -> Self {
        let planning_radius = (radius_m + PLANNING_MARGIN_M)
            .min(0.49 * map.cell_size)
            .max(radius_m);
        let grid = PlanningGrid::new(map, planning_radius);
        Self {
            grid,
            obstacles: ObstacleSet::from_grid_map(map),
            cells: CellGraph::new(map),
            grid_steps: StepCache::default(),
            origin_fields: Mutex::new(BTreeMap::new()),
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
            let field = cache.entry(key).or_insert_with(|| {
                DistanceField::new(&self.grid, o).map(|f| Arc::new(Mutex::new(f)))
            });
            out.push(field.clone());
            keys.push(key);
        }
        keys.sort_unstable();
        cache.retain(|k, _| keys.binary_search(k).is_ok());
        out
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
        field
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .distance_from(self.grid, from)
    }
}
