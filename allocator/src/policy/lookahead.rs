//! `lookahead`: nearest with two one-step look-aheads, a hand-made baseline that is stronger
//! than greedy (docs/allocation.md has its figures).
//!
//! A task's cost is its pickup distance `k`, plus
//! - **chaining**: `CHAIN_WEIGHT` × the straight-line distance from its destination to the
//!   nearest origin of another open task (a task that ends where work is waiting leaves the
//!   robot close to its next pickup);
//! - **yielding**: `YIELD_WEIGHT` × how much later (in metres at max speed) the decider would
//!   reach the origin than the soonest other robot, each estimated as `busy_s` plus the
//!   straight line from its position (the same estimate `regret` uses), zero when the decider
//!   is the soonest.
//!
//! The weights were picked on training seeds 101–110 of the four 10-robot layouts (a grid of
//! 0.25/0.5 × 1/2/4), never on the evaluation seeds. The cost never falls when `k` grows and
//! ignores `length_m`, so the host's lazy path distances give the same choice
//! ([`Policy::lazy_distances`]).

use super::{Policy, argmin_by_key};
use crate::observation::{Observation, TaskView, distance};

/// Weight of the chaining distance (dimensionless: metres per metre).
pub const CHAIN_WEIGHT: f32 = 0.25;
/// Weight of the decider's lateness behind the soonest other robot (metres per metre).
pub const YIELD_WEIGHT: f32 = 2.0;

/// Nearest with chaining and yielding look-aheads.
#[derive(Clone, Copy, Debug, Default)]
pub struct Lookahead;

impl Policy for Lookahead {
    fn name(&self) -> &'static str {
        "lookahead"
    }

    fn lazy_distances(&self) -> bool {
        true
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        argmin_by_key(obs, |t| cost(obs, t, YIELD_WEIGHT))
    }
}

/// The look-ahead cost of task `t`: pickup distance + [`CHAIN_WEIGHT`] × chaining distance +
/// `yield_weight` × lateness behind the soonest other robot (see the module doc).
pub(crate) fn cost(obs: &Observation, t: &TaskView, yield_weight: f32) -> f32 {
    let chain = obs
        .tasks
        .iter()
        .filter(|u| u.id != t.id)
        .map(|u| distance(t.destination, u.origin))
        .fold(f32::INFINITY, f32::min);
    let soonest = obs.soonest_other_m(t.origin);
    let chain = if chain.is_finite() { chain } else { 0.0 };
    let late = if soonest.is_finite() {
        (t.pickup_distance_m - soonest).max(0.0)
    } else {
        0.0
    };
    t.pickup_distance_m + CHAIN_WEIGHT * chain + yield_weight * late
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::{RobotView, TaskView};

    fn task(id: u32, origin: [f32; 2], destination: [f32; 2], k: f32) -> TaskView {
        TaskView {
            id,
            origin,
            destination,
            pickup_distance_m: k,
            length_m: distance(origin, destination),
            claimed: false,
        }
    }

    fn obs<'a>(tasks: &'a [TaskView], others: &'a [RobotView]) -> Observation<'a> {
        Observation::for_test(0, [0.0, 0.0], 0.0, tasks, others)
    }

    #[test]
    fn alone_and_without_chains_it_is_nearest() {
        let tasks = [
            task(1, [5.0, 0.0], [5.0, 5.0], 5.0),
            task(2, [3.0, 0.0], [3.0, 5.0], 3.0),
        ];
        // Each ends as far (5.4 m) from the other's origin, so only k decides.
        assert_eq!(Lookahead.choose(&obs(&tasks, &[])), Some(2));
    }

    #[test]
    fn a_task_that_ends_near_waiting_work_wins_a_close_call() {
        // Task 1 is 1 m nearer, but task 2 ends on task 3's origin; task 1 ends 20 m from it.
        let tasks = [
            task(1, [4.0, 0.0], [4.0, -20.0], 4.0),
            task(2, [5.0, 0.0], [30.0, 0.0], 5.0),
            task(3, [30.0, 0.0], [30.0, 10.0], 30.0),
        ];
        assert_eq!(Lookahead.choose(&obs(&tasks, &[])), Some(2));
    }

    #[test]
    fn it_leaves_a_task_to_a_robot_that_gets_there_much_sooner() {
        let tasks = [
            task(1, [4.0, 0.0], [4.0, 4.0], 4.0),
            task(2, [-6.0, 0.0], [-6.0, 4.0], 6.0),
        ];
        // Another idle robot stands on task 1's origin.
        let others = [RobotView::idle(7, [4.0, 0.5])];
        assert_eq!(Lookahead.choose(&obs(&tasks, &others)), Some(2));
        // A busy one that frees up only in a minute does not scare it off.
        let busy = [RobotView {
            busy_s: 60.0,
            ..others[0]
        }];
        assert_eq!(Lookahead.choose(&obs(&tasks, &busy)), Some(1));
    }
}
