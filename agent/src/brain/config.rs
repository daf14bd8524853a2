//! A robot's fixed parameters ([`BrainConfig`]), read from the scenario.

use scenario::{NavMode, ScenarioFile};

use crate::orca::{OrcaParams, SeparationGuard};

/// A robot's fixed parameters, taken from the scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct BrainConfig {
    /// Robot id.
    pub id: u32,
    /// The episode's seed (for the deterministic perturbation).
    pub seed: u64,
    /// Max speed; m/s.
    pub max_speed: f32,
    /// Perception radius; metres.
    pub sensing_radius: f32,
    /// Tick length; seconds.
    pub dt: f32,
    /// ORCA parameters.
    pub orca: OrcaParams,
    /// The separation guard after ORCA, if on (`orca.separation_guard`).
    pub separation_guard: Option<SeparationGuard>,
    /// Grid navigation (`navigation.mode = "grid"`) instead of free ORCA.
    pub grid: bool,
}

impl BrainConfig {
    /// The configuration of robot `id` in scenario `f`.
    pub fn from_scenario(f: &ScenarioFile, id: u32) -> Self {
        Self {
            id,
            seed: f.seed,
            max_speed: f.robots.max_speed_mps,
            sensing_radius: f.robots.sensing_radius_m,
            dt: f.sim.dt_s,
            orca: OrcaParams {
                neighbor_dist: f.robots.sensing_radius_m,
                max_neighbors: f.orca.max_neighbors,
                time_horizon: f.orca.time_horizon_s,
                time_horizon_obst: f.orca.time_horizon_obst_s,
                // ORCA keeps a margin beyond the true radius, so the small overlaps it allows
                // when its linear program is infeasible (LP3) rarely become contacts.
                radius: f.robots.radius_m + f.orca.safety_margin_m,
                max_speed: f.robots.max_speed_mps,
            },
            // Neighbours come with their body radius from the snapshot; only ours is grown.
            separation_guard: f.orca.separation_guard.then_some(SeparationGuard {
                radius: f.robots.radius_m,
                neighbor_shrink: 0.0,
            }),
            grid: f.navigation.mode == NavMode::Grid,
        }
    }
}
