//! The claim rule: who gets a task when several robots claim it.
//!
//! Who takes part ([`competes`]): a claim on the task by an active robot that is free or
//! already booked to that very task. The world books with this rule and every agent settles
//! its pending claim with it, from the same relayed claims, so both name the same winner.
//!
//! Priority is lexicographic: the **earliest claim tick** wins (a booked robot keeps its task,
//! since its claim is older than any new one), then the **lowest estimated travel time** to the
//! origin, then the **lowest robot id**. The order is total even for hostile input: travel times
//! are compared with `f32::total_cmp` after non-finite or negative values are mapped to +inf.

use std::cmp::Ordering;

use ipc_schema::NO_TASK;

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

/// Whether a robot's claim on `claimed` takes part in the claim rule for `task`: the robot is
/// `active`, `claimed` is `task`, and the robot is free (`booked` is [`NO_TASK`]) or booked to
/// `task` itself (the holder of a booked task goes on claiming it; a robot booked to another task
/// competes for nothing). Failed or waiting robots never compete.
pub fn competes(task: u32, claimed: u32, booked: u32, active: bool) -> bool {
    active && claimed == task && (booked == NO_TASK || booked == task)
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
    fn only_active_free_or_own_task_holders_compete() {
        let task = 7;
        // A free active robot claiming the task, and the robot the task is booked to.
        assert!(competes(task, task, NO_TASK, true));
        assert!(competes(task, task, task, true));
        // Another task claimed, a robot booked elsewhere, an inactive robot, no claim at all.
        assert!(!competes(task, 8, NO_TASK, true));
        assert!(!competes(task, task, 8, true));
        assert!(!competes(task, task, NO_TASK, false));
        assert!(!competes(task, NO_TASK, NO_TASK, true));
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
