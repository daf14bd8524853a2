//! `defer`: the `lookahead` rule that may also claim nothing — an experiment that shows what
//! total travel delay (TTD) does not count (docs/allocation.md, "Deferring a claim").
//!
//! When for every available task some other robot would reach the origin more than
//! [`DEFER_MARGIN_M`] sooner than the decider (straight lines plus `busy_s`, so every robot
//! judges every other the same way), the decider claims nothing this tick and decides again
//! the next; otherwise it chooses as `lookahead` does, with yielding weight
//! [`DEFER_YIELD_WEIGHT`]. A robot that is about to be free nearby then makes the delivery with
//! a shorter pickup leg. The fleet cannot stall: for each task the soonest robot never defers
//! it, so an idle soonest robot claims, and a busy one claims once it is free.
//!
//! TTD sums pickup − claim, so the time a task waits unclaimed is not in it: deferring buys TTD
//! with waiting. With 10 robots that trade is about even on makespan; with 100 robots, where a
//! robot about to be free is almost always near, TTD falls by about 40 % while makespan rises.
//! It is not a recommended policy and not in `dcmrta eval`'s default list.
//!
//! The two constants were picked on training seeds 101–110 of the four 10-robot layouts
//! (yielding 0/1/2/4 × margin 0/0.5/1/2 m), never on the evaluation seeds.

use super::lookahead::cost;
use super::{Policy, argmin_by_key};
use crate::observation::{Observation, Reach, TaskView, distance};

/// Yielding weight of the look-ahead cost (metres per metre).
pub const DEFER_YIELD_WEIGHT: f32 = 1.0;
/// The decider defers when another robot is more than this much sooner (metres at max speed)
/// for every available task.
pub const DEFER_MARGIN_M: f32 = 0.0;

/// Look-ahead choice that defers every task another robot reaches sooner.
#[derive(Clone, Copy, Debug, Default)]
pub struct Defer;

/// True when some robot of `obs.others` would reach `t`'s origin more than
/// [`DEFER_MARGIN_M`] sooner than the decider.
pub fn someone_sooner(obs: &Observation, t: &TaskView) -> bool {
    someone_sooner_by(obs, t, Reach::FromPosition)
}

/// [`someone_sooner`] with the robots' reach estimated by `reach`.
pub fn someone_sooner_by(obs: &Observation, t: &TaskView, reach: Reach) -> bool {
    // Only path distances are asked by task index; straight lines need no lookup (the same
    // figures as `someone_sooner_at`).
    let along = reach == Reach::AlongPath && obs.paths.is_some();
    match along
        .then(|| obs.tasks.iter().position(|x| x.id == t.id))
        .flatten()
    {
        Some(i) => someone_sooner_at(obs, i, reach),
        None => {
            distance(obs.me.position, t.origin) - obs.soonest_m(t.origin, reach) > DEFER_MARGIN_M
        }
    }
}

/// [`someone_sooner_by`] for `obs.tasks[task]`.
pub fn someone_sooner_at(obs: &Observation, task: usize, reach: Reach) -> bool {
    obs.drive_m(task, None, reach) - obs.soonest_of(task, reach) > DEFER_MARGIN_M
}

impl Policy for Defer {
    fn name(&self) -> &'static str {
        "defer"
    }

    fn lazy_distances(&self) -> bool {
        true
    }

    fn may_defer(&self) -> bool {
        true
    }

    fn choose(&mut self, obs: &Observation) -> Option<u32> {
        if obs.available().all(|t| someone_sooner(obs, t)) {
            return None;
        }
        argmin_by_key(obs, |t| cost(obs, t, DEFER_YIELD_WEIGHT))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::RobotView;

    fn task(id: u32, origin: [f32; 2], k: f32) -> TaskView {
        TaskView {
            id,
            origin,
            destination: [origin[0], origin[1] + 4.0],
            pickup_distance_m: k,
            length_m: 4.0,
            claimed: false,
        }
    }

    #[test]
    fn it_defers_when_another_robot_is_sooner_for_every_task_and_that_robot_does_not() {
        let tasks = [task(1, [4.0, 0.0], 4.0), task(2, [5.0, 0.0], 5.0)];
        let near_both = [RobotView::idle(7, [4.5, 0.5])];
        let o = Observation::for_test(0, [0.0, 0.0], 0.0, &tasks, &near_both);
        assert_eq!(Defer.choose(&o), None);
        // Robot 7's own view: robot 0 at the origin is later for both, so 7 claims one.
        let me = [RobotView::idle(0, [0.0, 0.0])];
        let tasks7 = [task(1, [4.0, 0.0], 0.71), task(2, [5.0, 0.0], 0.71)];
        let o7 = Observation::for_test(7, [4.5, 0.5], 0.0, &tasks7, &me);
        assert!(Defer.choose(&o7).is_some());
        // A robot that is free only in a minute is not waited for.
        let busy = [RobotView {
            busy_s: 60.0,
            ..near_both[0]
        }];
        let o = Observation::for_test(0, [0.0, 0.0], 0.0, &tasks, &busy);
        assert!(Defer.choose(&o).is_some());
    }

    #[test]
    fn alone_it_never_defers() {
        let tasks = [task(1, [4.0, 0.0], 4.0)];
        let o = Observation::for_test(0, [0.0, 0.0], 0.0, &tasks, &[]);
        assert_eq!(Defer.choose(&o), Some(1));
    }
}
