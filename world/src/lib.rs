//! world
pub mod map;
pub mod map;
