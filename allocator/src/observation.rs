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
        self.others
            .iter()
            .map(|r| distance(r.position, origin) + r.busy_s.max(0.0) * self.max_speed)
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
            me: RobotView {
                id,
                position,
                busy_s: 0.0,
            },
            max_speed: 1.0,
            time_s,
            tasks,
            others,
        }
    }
}
