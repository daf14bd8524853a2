//! What a deciding robot knows: the decision's input, free of any transport or map type.

/// One open task as seen by the decider.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskView {
    /// Task id.
    pub id: u32,
    /// Pickup point; metres, world frame.
    pub origin: [f32; 2],
    /// Delivery point; metres, world frame.
    pub destination: [f32; 2],
    /// `k`: path distance from the decider to the origin; metres (+inf when unreachable).
    pub pickup_distance_m: f32,
    /// `l`: path distance from origin to destination; metres (+inf when unreachable).
    pub length_m: f32,
    /// True when another robot's relayed claim already beats any claim the decider could make
    /// now; a policy must not choose such a task.
    pub claimed: bool,
}

impl TaskView {
    /// True when a policy may choose this task.
    pub fn is_available(&self) -> bool {
        !self.claimed && self.pickup_distance_m.is_finite() && self.length_m.is_finite()
    }
}

/// Another robot (or the decider itself) as the decider hears about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotView {
    /// Robot id.
    pub id: u32,
    /// Centre; metres, world frame.
    pub position: [f32; 2],
    /// Time until the robot is free again; seconds, 0 for an idle robot.
    pub busy_s: f32,
}

impl RobotView {
    /// An idle robot at `position`.
    pub fn idle(id: u32, position: [f32; 2]) -> Self {
        RobotView {
            id,
            position,
            busy_s: 0.0,
        }
    }
}

/// The whole input of one decision.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// The deciding robot.
    pub me: RobotView,
    /// Its max speed; m/s, > 0.
    pub max_speed: f32,
    /// Simulated time of the decision; seconds.
    pub time_s: f64,
    /// The open tasks, ascending by id.
    pub tasks: &'a [TaskView],
    /// Every other active robot the decider hears about, ascending by id.
    pub others: &'a [RobotView],
    /// Path distances over the static map from the robots' positions to the tasks' origins,
    /// for policies that ask for them ([`crate::Policy::wants_paths`]; `None` otherwise).
    pub paths: Option<&'a dyn PathOracle>,
}

/// The host's answer to "how far along the map's paths is this robot from that origin", for
/// the robots and tasks of one observation. A host may compute the answers on demand, so a
/// policy should ask only what it needs; every answer must be at least the straight line.
pub trait PathOracle: std::fmt::Debug {
    /// Path metres from robot `who` (`None`: the decider, `Some(j)`: `others[j]`, at its
    /// position) to the origin of `tasks[task]`; +inf when unreachable.
    fn path_m(&self, task: usize, who: Option<usize>) -> f32;
}

/// A [`PathOracle`] of precomputed answers: row `t` of `metres` holds `1 + others` entries,
/// the decider's first, then `others[j]`'s at `1 + j`.
#[derive(Clone, Copy, Debug)]
pub struct PathTable<'a> {
    /// Other robots per row.
    pub others: usize,
    /// `tasks × (1 + others)` metres.
    pub metres: &'a [f32],
}

impl PathOracle for PathTable<'_> {
    fn path_m(&self, task: usize, who: Option<usize>) -> f32 {
        self.metres[task * (1 + self.others) + who.map_or(0, |j| 1 + j)]
    }
}

/// Straight-line distance between two points; metres.
pub fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

impl Observation<'_> {
    /// The tasks a policy may choose.
    pub fn available(&self) -> impl Iterator<Item = &TaskView> {
        self.tasks.iter().filter(|t| t.is_available())
    }

    /// Robot `r`'s remaining busy time as metres at max speed; a negative or NaN busy time
    /// counts as 0, an infinite one stays infinite.
    pub fn busy_m(&self, r: &RobotView) -> f32 {
        r.busy_s.max(0.0) * self.max_speed
    }

    /// Metres (at max speed) until robot `r` could be at `origin`: the straight line from its
    /// position plus its remaining busy time ([`Observation::busy_m`]). The reach estimate of
    /// the paper's regret baseline, shared by `regret`, `lookahead` and the wait test.
    pub fn reach_m(&self, r: &RobotView, origin: [f32; 2]) -> f32 {
        distance(r.position, origin) + self.busy_m(r)
    }

    /// The least [`Observation::reach_m`] over the other robots (+inf with none).
    pub fn soonest_other_m(&self, origin: [f32; 2]) -> f32 {
        self.others
            .iter()
            .map(|r| self.reach_m(r, origin))
            .fold(f32::INFINITY, f32::min)
    }

    /// The wait test for one task: true when some other robot would reach `t`'s origin sooner
    /// than the decider's straight line to it ([`Observation::soonest_other_m`]). A policy may
    /// claim nothing only while this holds for every available task
    /// ([`crate::Policy::may_wait`]); for each task the soonest robot never passes it, so the
    /// fleet cannot stall.
    pub fn someone_sooner(&self, t: &TaskView) -> bool {
        distance(self.me.position, t.origin) - self.soonest_other_m(t.origin) > 0.0
    }

    /// True when fewer than `k` other robots would reach `t`'s origin sooner than the decider's
    /// straight line to it (each by [`Observation::reach_m`], sooner as in
    /// [`Observation::someone_sooner`]): the decider is among the `k` robots soonest there.
    /// Stops counting at `k`, so a robot far behind others answers after a few of them.
    pub fn among_soonest(&self, t: &TaskView, k: usize) -> bool {
        let mine = distance(self.me.position, t.origin);
        let mut sooner = 0;
        for r in self.others {
            if mine - self.reach_m(r, t.origin) > 0.0 {
                sooner += 1;
                if sooner >= k {
                    return false;
                }
            }
        }
        true
    }
}

impl<'a> Observation<'a> {
    /// An observation for tests and examples: idle robot `id` at `position`, max speed 1 m/s,
    /// at `time_s`, no path table.
    pub fn for_test(
        id: u32,
        position: [f32; 2],
        time_s: f64,
        tasks: &'a [TaskView],
        others: &'a [RobotView],
    ) -> Self {
        Observation {
            me: RobotView::idle(id, position),
            max_speed: 1.0,
            time_s,
            tasks,
            others,
            paths: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reach_counts_the_busy_time_and_the_wait_test_compares_with_the_soonest_other() {
        // Busy for 10 s more, 1 m from the origin now.
        let busy = RobotView {
            id: 3,
            position: [1.0, 0.0],
            busy_s: 10.0,
        };
        let origin = [0.0, 0.0];
        let task = TaskView {
            id: 1,
            origin,
            destination: [0.0, 4.0],
            pickup_distance_m: 5.0,
            length_m: 4.0,
            claimed: false,
        };
        let others = [busy];
        let o = Observation::for_test(0, [3.0, 4.0], 0.0, &[], &others);
        assert_eq!(o.reach_m(&busy, origin), 11.0);
        assert_eq!(o.soonest_other_m(origin), 11.0);
        // 5 m away, the decider is sooner than a robot 11 m away by its busy time.
        assert!(!o.someone_sooner(&task));
        let idle = [RobotView::idle(4, [2.0, 0.0])];
        let o = Observation::for_test(0, [3.0, 4.0], 0.0, &[], &idle);
        assert!(o.someone_sooner(&task));
        // A NaN busy time counts as 0, an infinite one keeps the robot out of reach.
        let nan = RobotView {
            busy_s: f32::NAN,
            ..busy
        };
        assert_eq!(o.reach_m(&nan, origin), 1.0);
        let inf = RobotView {
            busy_s: f32::INFINITY,
            ..busy
        };
        assert_eq!(o.reach_m(&inf, origin), f32::INFINITY);
        // Nobody else: nobody is sooner.
        let alone = Observation::for_test(0, [3.0, 4.0], 0.0, &[], &[]);
        assert_eq!(alone.soonest_other_m(origin), f32::INFINITY);
        assert!(!alone.someone_sooner(&task));
    }

    #[test]
    fn among_soonest_counts_the_robots_strictly_sooner_and_stops_at_k() {
        let task = TaskView {
            id: 1,
            origin: [0.0, 0.0],
            destination: [0.0, 4.0],
            pickup_distance_m: 5.0,
            length_m: 4.0,
            claimed: false,
        };
        // The decider is 5 m away. Sooner: 1, 2 and 4 m idle, 3 m + 1 m busy; as soon (5 m)
        // and later (6 m, 3 m + 3 m busy) do not count.
        let others = [
            RobotView::idle(1, [1.0, 0.0]),
            RobotView::idle(2, [0.0, 2.0]),
            RobotView::idle(3, [4.0, 0.0]),
            RobotView {
                busy_s: 1.0,
                ..RobotView::idle(4, [3.0, 0.0])
            },
            RobotView::idle(5, [0.0, -5.0]),
            RobotView::idle(6, [6.0, 0.0]),
            RobotView {
                busy_s: 3.0,
                ..RobotView::idle(7, [0.0, 3.0])
            },
        ];
        let o = Observation::for_test(0, [3.0, 4.0], 0.0, &[], &others);
        assert!(!o.among_soonest(&task, 4));
        assert!(o.among_soonest(&task, 5));
        assert!(!o.among_soonest(&task, 1));
        // k = 1 is the wait test's negation; nobody else: among the soonest for any k >= 1.
        assert_eq!(o.among_soonest(&task, 1), !o.someone_sooner(&task));
        let alone = Observation::for_test(0, [3.0, 4.0], 0.0, &[], &[]);
        assert!(alone.among_soonest(&task, 1));
    }
}
