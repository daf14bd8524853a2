//! The claim rule: who gets a task when several robots claim it.
//!
//! Priority is lexicographic: the **earliest claim tick** wins (a booked robot keeps its task,
//! since its claim is older than any new one), then the **lowest estimated travel time** to the
//! origin, then the **lowest robot id**. The order is total even for hostile input: travel times
//! are compared with `f32::total_cmp` after non-finite or negative values are mapped to +inf.

use std::cmp::Ordering;

/// One robot's claim on one task, as relayed in a snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Claim {
    /// The claiming robot.
    pub robot: u32,
    /// The tick at which the robot first made this claim.
    pub tick: u64,
    /// The robot's travel-time estimate to the task origin; seconds.
    pub eta_s: f32,
}

impl Claim {
    fn eta_key(&self) -> f32 {
        if self.eta_s.is_finite() && self.eta_s >= 0.0 {
            self.eta_s
        } else {
            f32::INFINITY
        }
    }

    /// Total priority order: `Less` means `self` beats `other`.
    pub fn priority(&self, other: &Claim) -> Ordering {
        self.tick
            .cmp(&other.tick)
            .then(self.eta_key().total_cmp(&other.eta_key()))
            .then(self.robot.cmp(&other.robot))
    }
}

/// The winning claim among `claims`, or `None` when there are none. Independent of the order in
/// which the claims are given.
pub fn resolve(claims: impl IntoIterator<Item = Claim>) -> Option<Claim> {
    claims.into_iter().min_by(|a, b| a.priority(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(robot: u32, tick: u64, eta_s: f32) -> Claim {
        Claim { robot, tick, eta_s }
    }

    #[test]
    fn earliest_tick_then_eta_then_id() {
        assert_eq!(resolve([c(5, 3, 1.0), c(1, 4, 0.1)]).unwrap().robot, 5);
        assert_eq!(resolve([c(5, 3, 1.0), c(1, 3, 2.0)]).unwrap().robot, 5);
        assert_eq!(resolve([c(5, 3, 1.0), c(1, 3, 1.0)]).unwrap().robot, 1);
        assert_eq!(resolve([]), None);
    }

    #[test]
    fn hostile_eta_loses_and_never_breaks_the_order() {
        assert_eq!(
            resolve([c(0, 1, f32::NAN), c(9, 1, 100.0)]).unwrap().robot,
            9
        );
        assert_eq!(resolve([c(0, 1, -1.0), c(9, 1, 100.0)]).unwrap().robot, 9);
        assert_eq!(
            resolve([c(0, 1, f32::NAN), c(9, 1, f32::INFINITY)])
                .unwrap()
                .robot,
            0
        );
    }

    #[test]
    fn every_evaluation_order_agrees() {
        // Seeded permutations of the same claims: one winner, as every agent and the world
        // must compute it.
        let claims: Vec<Claim> = (0..12)
            .map(|i| c(i, 10 + (i as u64 * 7) % 3, ((i * 13) % 5) as f32))
            .collect();
        let expected = resolve(claims.clone()).unwrap();
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..200 {
            let mut v = claims.clone();
            for i in (1..v.len()).rev() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                v.swap(i, (state % (i as u64 + 1)) as usize);
            }
            assert_eq!(resolve(v), Some(expected));
        }
        assert_eq!(expected.tick, 10);
    }
}
