//! `nearest`: the MPDM baseline of the DC-MRTA paper — the open task whose origin is nearest to
//! the robot by path distance `k`.

use super::{Policy, argmin_by_key};
use crate::observation::Observation;

/// Greedy nearest-origin policy.
#[derive(Clone, Copy, Debug, Default)]
pub struct Nearest;

impl Policy for Nearest {
    fn name(&self) -> &'static str {
        "nearest"
    }

    fn lazy_distances(&self) -> bool {
        true
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        argmin_by_key(obs, |t| t.pickup_distance_m)
    }
}
