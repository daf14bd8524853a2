//! A DC-MRTA robot: everything one robot computes for itself.
//!
//! - [`nav`]: the static map as an inflated planning grid, A* (8-connected, no corner cutting,
//!   octile heuristic), line-of-sight smoothing, and path following into a preferred velocity.
//! - [`orca`]: ORCA (van den Berg et al. 2011) turning the preferred velocity into a safe one
//!   against the neighbours inside the sensing radius and the static obstacle edges.
//! - [`crowd`]: many agents with fixed goals stepped together (two phases, a spatial grid,
//!   threads): the reference ORCA experiments and navigation benchmarks.
//! - [`grid`]: grid navigation for narrow, crowded maps: a decentralized PIBT step over the
//!   robots that can move now, evaluated identically by each of them, with ORCA as safety layer.
//! - [`brain`]: the robot's state machine, a pure function of the snapshot it perceives:
//!   task claims through its `allocator::Policy`, goal selection, navigation, stuck recovery.
//! - [`process`]: the `agent` OS process hosting one brain over iceoryx2; [`Error`] is what it
//!   can fail with.
//!
//! The brain is host-agnostic on purpose: the in-process simulator calls the very same
//! `Brain::step` for every robot, so training, tests and large experiments run without shared
//! memory while the multi-process runtime stays the product.

pub mod brain;
pub mod crowd;
pub mod error;
pub mod grid;
pub mod nav;
pub mod orca;
pub mod process;

pub use error::Error;
