//! Global navigation: the inflated planning grid, A*, line-of-sight smoothing and the path that
//! yields a robot's preferred velocity. ORCA ([`crate::orca`]) turns that preferred velocity into a
//! safe one; nothing here looks at other robots.
//!
//! Frame: metres, the map's frame (`scenario::map`): cell `(col, row)` covers
//! `[col·s, (col+1)·s] × [row·s, (row+1)·s]`.

pub mod astar;
pub use scenario::planning::{field, grid};
pub mod path;
pub mod smooth;

pub use astar::AStar;
pub use field::DistanceField;
pub use grid::PlanningGrid;
pub use path::{GlobalPath, path_distance, plan_path};
pub use smooth::{line_of_sight, smooth_path};
