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
    /// Where the robot will be free again: its task's destination, its position when idle;
    /// metres, world frame.
    pub free_at: [f32; 2],
}

impl RobotView {
    /// An idle robot at `position`.
    pub fn idle(id: u32, position: [f32; 2]) -> Self {
        RobotView {
            id,
            position,
            busy_s: 0.0,
            free_at: position,
        }
    }
}

/// How a decider estimates when another robot could be at a task's origin (metres at max
/// speed). Both count the robot's remaining busy time; they differ in where its empty drive to
/// the origin starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reach {
    /// From where the robot is now: `busy_s · v + |position − origin|` (the estimate of the
    /// paper's regret baseline, and of `regret`, `lookahead` and `defer` here).
    #[default]
    FromPosition,
    /// From where it will be free: `busy_s · v + |free_at − origin|`. For a busy robot this
    /// is where its empty drive really starts, its task's destination.
    FromFreeAt,
    /// From where the robot is now, along the static map's shortest path rather than the
    /// straight line: `busy_s · v + path(position, origin)`, for the decider too, from the
    /// host's [`Observation::paths`] (the straight line where the host gave none).
    AlongPath,
}

impl Reach {
    /// Where robot `r`'s empty drive starts by this estimate.
    pub fn start(self, r: &RobotView) -> [f32; 2] {
        match self {
            Reach::FromPosition | Reach::AlongPath => r.position,
            Reach::FromFreeAt => r.free_at,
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
    /// for policies that estimate reach [`Reach::AlongPath`] (`None` otherwise).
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

    /// Metres (at max speed) until the soonest of the other robots could be at `origin`: the
    /// straight line from its position plus its remaining busy time at max speed (+inf with no
    /// other robot). The estimate `regret`, `lookahead` and `defer` share.
    pub fn soonest_other_m(&self, origin: [f32; 2]) -> f32 {
        self.soonest_m(origin, Reach::FromPosition)
    }

    /// Metres (at max speed) until robot `r` could be at `origin`, by the estimate `reach`.
    /// A negative or NaN busy time counts as 0, an infinite one keeps it out of reach.
    pub fn reach_m(&self, r: &RobotView, origin: [f32; 2], reach: Reach) -> f32 {
        distance(reach.start(r), origin) + self.busy_m(r)
    }

    /// Robot `r`'s remaining busy time as metres at max speed; a negative or NaN busy time
    /// counts as 0, an infinite one stays infinite.
    pub fn busy_m(&self, r: &RobotView) -> f32 {
        r.busy_s.max(0.0) * self.max_speed
    }

    /// The least [`Observation::reach_m`] over the other robots (+inf with none).
    pub fn soonest_m(&self, origin: [f32; 2], reach: Reach) -> f32 {
        self.others
            .iter()
            .map(|r| self.reach_m(r, origin, reach))
            .fold(f32::INFINITY, f32::min)
    }

    /// Metres of empty drive from robot `who` (`None`: the decider, `Some(j)`: `others[j]`) to
    /// the origin of `tasks[task]`, by the estimate `reach`: along the path of
    /// [`Observation::paths`] for [`Reach::AlongPath`] when the host gave them, else the straight
    /// line from [`Reach::start`].
    pub fn drive_m(&self, task: usize, who: Option<usize>, reach: Reach) -> f32 {
        if let (Reach::AlongPath, Some(paths)) = (reach, self.paths) {
            return paths.path_m(task, who);
        }
        let start = match who {
            None => self.me.position,
            Some(j) => reach.start(&self.others[j]),
        };
        distance(start, self.tasks[task].origin)
    }

    /// Metres (at max speed) until `others[j]` could be at the origin of `tasks[task]`: its
    /// [`Observation::drive_m`] plus its [`Observation::busy_m`]; the figure of
    /// [`Observation::reach_m`] wherever the drive is a straight line.
    pub fn reach_of(&self, task: usize, j: usize, reach: Reach) -> f32 {
        self.drive_m(task, Some(j), reach) + self.busy_m(&self.others[j])
    }

    /// The least [`Observation::reach_of`] over the other robots (+inf with none).
    pub fn soonest_of(&self, task: usize, reach: Reach) -> f32 {
        (0..self.others.len())
            .map(|j| self.reach_of(task, j, reach))
            .fold(f32::INFINITY, f32::min)
    }
}

#[cfg(test)]
impl<'a> Observation<'a> {
    /// A test observation: idle robot `id` at `position`, max speed 1 m/s, at `time_s`.
    pub(crate) fn for_test(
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
    fn the_free_at_reach_starts_the_empty_drive_where_the_robot_will_be_free() {
        // Busy for 10 s more, 1 m from the origin now, but delivering 13 m away from it.
        let busy = RobotView {
            id: 3,
            position: [1.0, 0.0],
            busy_s: 10.0,
            free_at: [13.0, 0.0],
        };
        let others = [busy];
        let o = Observation::for_test(0, [5.0, 5.0], 0.0, &[], &others);
        let origin = [0.0, 0.0];
        assert_eq!(o.reach_m(&busy, origin, Reach::FromPosition), 11.0);
        assert_eq!(o.reach_m(&busy, origin, Reach::FromFreeAt), 23.0);
        assert_eq!(o.soonest_other_m(origin), 11.0);
        assert_eq!(o.soonest_m(origin, Reach::FromFreeAt), 23.0);
        // An idle robot is free where it stands: both estimates agree.
        let idle = RobotView::idle(4, [2.0, 0.0]);
        for reach in [Reach::FromPosition, Reach::FromFreeAt] {
            assert_eq!(o.reach_m(&idle, origin, reach), 2.0);
        }
        // A NaN busy time counts as 0, an infinite one keeps the robot out of reach.
        let nan = RobotView {
            busy_s: f32::NAN,
            ..busy
        };
        assert_eq!(o.reach_m(&nan, origin, Reach::FromFreeAt), 13.0);
        let inf = RobotView {
            busy_s: f32::INFINITY,
            ..busy
        };
        assert_eq!(o.reach_m(&inf, origin, Reach::FromFreeAt), f32::INFINITY);
        // Nobody else: nobody is sooner.
        let alone = Observation::for_test(0, [5.0, 5.0], 0.0, &[], &[]);
        assert_eq!(alone.soonest_m(origin, Reach::FromFreeAt), f32::INFINITY);
    }
}
