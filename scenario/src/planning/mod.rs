//! The static map as robots plan on it, shared by the world and every robot: the planning grid
//! (occupancy inflated by the robot radius, [`grid`]), distance fields over it ([`field`]) and
//! the file form in which the world shares complete fields of task origins with the robots of
//! a run ([`shared`]).

pub mod field;
pub mod grid;
pub mod shared;

pub use field::DistanceField;
pub use grid::PlanningGrid;

/// Extra clearance of planned paths beyond the robot radius; metres.
pub const PLANNING_MARGIN_M: f32 = 0.1;

/// The radius robots of `radius_m` plan with on cells of `cell_size_m`: [`PLANNING_MARGIN_M`]
/// of clearance beyond the radius where the cells allow it, never so much that a one-cell
/// aisle closes (at most 0.49 of a cell), never less than the radius.
pub fn planning_radius(radius_m: f32, cell_size_m: f32) -> f32 {
    (radius_m + PLANNING_MARGIN_M)
        .min(0.49 * cell_size_m)
        .max(radius_m)
}
