//! Choosing with lower bounds refined on demand, for policies with
//! [`crate::Policy::lazy_distances`].
//!
//! An idle robot decides every tick until it wins a claim, over up to 64 open tasks; exact path
//! distances for all of them would cost one path query per task per robot per tick. Starting
//! from straight-line lower bounds and computing the exact distance of the chosen task only —
//! then choosing again — reaches the choice the policy makes with every distance exact (the
//! final choice is exact and no other task's true distance is below its bound), usually after
//! one or two path queries.

use crate::observation::{Observation, RobotView, TaskView};
use crate::policy::Policy;

/// The fixed part of an observation (everything but the task views).
#[derive(Clone, Copy, Debug)]
pub struct DecisionContext<'a> {
    /// The deciding robot.
    pub me: RobotView,
    /// Its max speed; m/s.
    pub max_speed: f32,
    /// Simulated time; seconds.
    pub time_s: f64,
    /// The other robots.
    pub others: &'a [RobotView],
    /// [`Observation::paths`] for the views, in their order.
    pub paths: Option<&'a dyn crate::observation::PathOracle>,
}

/// Runs `policy` on `views`, where `views[i].pickup_distance_m` is exact if `exact[i]` and a
/// lower bound otherwise; `refine(i)` returns task `i`'s exact distance (+inf if unreachable).
/// Policies without lazy distances get every distance refined first, unless no task is
/// available even by its lower bound: an exact distance is never below its bound, so then no
/// task is available at all, every policy must choose none, and nothing is refined.
pub fn choose_refining(
    policy: &mut dyn Policy,
    ctx: DecisionContext,
    views: &mut [TaskView],
    exact: &mut [bool],
    mut refine: impl FnMut(usize) -> f32,
) -> Option<u32> {
    debug_assert_eq!(views.len(), exact.len());
    if !views.iter().any(TaskView::is_available) {
        return None;
    }
    if !policy.lazy_distances() {
        for i in 0..views.len() {
            if !exact[i] {
                views[i].pickup_distance_m = refine(i);
                exact[i] = true;
            }
        }
    }
    // Each round makes one more distance exact, so this ends after at most views.len() + 1.
    loop {
        let obs = Observation {
            me: ctx.me,
            max_speed: ctx.max_speed,
            time_s: ctx.time_s,
            tasks: views,
            others: ctx.others,
            paths: ctx.paths,
        };
        let choice = policy.choose(&obs)?;
        let i = views.iter().position(|v| v.id == choice)?;
        if exact[i] {
            return Some(choice);
        }
        views[i].pickup_distance_m = refine(i);
        exact[i] = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::by_name;

    #[test]
    fn lazy_choice_equals_the_fully_exact_choice() {
        let mut s = 0x1234_5678_9abc_def1_u64;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut refinements = 0;
        let mut decisions = 0;
        for name in ["nearest", "regret"] {
            for _ in 0..400 {
                let n = 1 + (rnd() * 20.0) as usize;
                let exact_views: Vec<TaskView> = (0..n)
                    .map(|i| TaskView {
                        id: i as u32,
                        origin: [rnd() * 30.0, rnd() * 30.0],
                        destination: [rnd() * 30.0, rnd() * 30.0],
                        pickup_distance_m: if rnd() < 0.05 {
                            f32::INFINITY
                        } else {
                            rnd() * 40.0
                        },
                        length_m: 5.0,
                        claimed: rnd() < 0.2,
                    })
                    .collect();
                let others: Vec<RobotView> = (0..(rnd() * 5.0) as u32)
                    .map(|id| RobotView {
                        id: 100 + id,
                        position: [rnd() * 30.0, rnd() * 30.0],
                        busy_s: rnd() * 10.0,
                    })
                    .collect();
                let ctx = DecisionContext {
                    me: RobotView::idle(1, [0.0, 0.0]),
                    max_speed: 1.0,
                    time_s: 0.0,
                    others: &others,
                    paths: None,
                };
                let full = by_name(name).unwrap().choose(&Observation {
                    me: ctx.me,
                    max_speed: 1.0,
                    time_s: 0.0,
                    tasks: &exact_views,
                    others: &others,
                    paths: None,
                });
                // Lower bounds: the exact value shrunk by a random factor.
                let mut views: Vec<TaskView> = exact_views
                    .iter()
                    .map(|v| TaskView {
                        pickup_distance_m: if v.pickup_distance_m.is_finite() {
                            v.pickup_distance_m * rnd()
                        } else {
                            0.0
                        },
                        ..*v
                    })
                    .collect();
                let mut exact = vec![false; n];
                let lazy = choose_refining(
                    by_name(name).unwrap().as_mut(),
                    ctx,
                    &mut views,
                    &mut exact,
                    |i| {
                        refinements += 1;
                        exact_views[i].pickup_distance_m
                    },
                );
                decisions += 1;
                assert_eq!(lazy, full, "{name}");
            }
        }
        assert!(
            refinements < decisions * 6,
            "{refinements} refinements for {decisions}"
        );
    }

    #[test]
    fn with_nothing_available_nothing_is_refined_for_any_policy() {
        let views: Vec<TaskView> = (0..5)
            .map(|i| TaskView {
                id: i,
                origin: [i as f32, 3.0],
                destination: [i as f32, 9.0],
                pickup_distance_m: 3.0,
                length_m: if i == 4 { f32::INFINITY } else { 6.0 },
                claimed: i != 4,
            })
            .collect();
        let ctx = DecisionContext {
            me: RobotView::idle(1, [0.0, 0.0]),
            max_speed: 1.0,
            time_s: 0.0,
            others: &[],
            paths: None,
        };
        for name in crate::policy::HAND_WRITTEN {
            let (mut v, mut exact) = (views.clone(), vec![false; views.len()]);
            let mut refined = 0;
            let mut policy = by_name(name).unwrap();
            let got = choose_refining(policy.as_mut(), ctx, &mut v, &mut exact, |_| {
                refined += 1;
                3.0
            });
            assert_eq!((got, refined), (None, 0), "{name}");
        }
        // One task available again: a policy without lazy distances gets every one refined.
        let mut v = views.clone();
        v[2].claimed = false;
        let mut exact = vec![false; v.len()];
        let mut refined = 0;
        /// A policy that reads every distance: the first available task.
        struct Exact;
        impl crate::Policy for Exact {
            fn name(&self) -> &'static str {
                "exact"
            }
            fn choose(&mut self, obs: &Observation) -> Option<u32> {
                obs.available().next().map(|t| t.id)
            }
        }
        let got = choose_refining(&mut Exact, ctx, &mut v, &mut exact, |_| {
            refined += 1;
            3.0
        });
        assert_eq!((got, refined), (Some(2), 5));
    }
}
