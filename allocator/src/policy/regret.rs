//! `regret`: the RBTS baseline of the DC-MRTA paper — take the task where the decider's advantage
//! is largest, i.e. maximise (distance of the closest other robot to the origin) − (own path
//! distance `k`).
//!
//! Another robot's distance is what the decider can estimate without planning for it: the
//! straight-line distance from its position to the origin plus the distance it still drives
//! before it is free (`busy_s · max_speed`). With no other robot, regret reduces to nearest.

use super::{Policy, argmin_by_key};
use crate::observation::Observation;

/// Regret-based task selection.
#[derive(Clone, Copy, Debug, Default)]
pub struct Regret;

impl Policy for Regret {
    fn name(&self) -> &'static str {
        "regret"
    }

    fn lazy_distances(&self) -> bool {
        true
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        argmin_by_key(obs, |t| {
            let closest_other = obs.soonest_other_m(t.origin);
            if closest_other.is_finite() {
                // maximise (other − own)  ⇔  minimise (own − other)
                t.pickup_distance_m - closest_other
            } else {
                t.pickup_distance_m
            }
        })
    }
}
