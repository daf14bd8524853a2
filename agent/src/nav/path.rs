//! The global path a robot follows, and the preferred velocity it feeds to ORCA.
//!
//! A path is planned once per goal: both endpoints are snapped to the nearest free cell of the
//! [`PlanningGrid`], A* ([`AStar`]) finds the cell path, string pulling ([`smooth_path`]) turns it
//! into waypoints whose last one is the exact goal point. Each tick the robot heads for its next
//! waypoint at full speed, skipping waypoints it has reached or can see past, and slows on the last
//! leg so that one step of `dt` never carries it beyond the goal.

use glam::Vec2;

use super::astar::AStar;
use super::grid::PlanningGrid;
use super::smooth::{line_of_sight, smooth_path};

/// A waypoint counts as reached within this fraction of a cell (or within one step's travel).
pub const WAYPOINT_TOLERANCE_CELLS: f32 = 0.25;

/// Distance below which the robot is at its goal and the preferred velocity is zero; metres.
pub const GOAL_EPSILON_M: f32 = 1e-4;

/// A smoothed path and the robot's progress along it.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalPath {
    /// Waypoints; metres, world frame. The first is where the robot started, the last the goal.
    waypoints: Vec<Vec2>,
    /// Index of the waypoint the robot heads for; `0 < next < waypoints.len()` unless the path has
    /// a single point.
    next: usize,
}

impl GlobalPath {
    /// A path through `waypoints` (metres), heading for the second one. `None` when empty.
    pub fn from_waypoints(waypoints: Vec<Vec2>) -> Option<Self> {
        if waypoints.is_empty() {
            return None;
        }
        let next = 1.min(waypoints.len() - 1);
        Some(Self { waypoints, next })
    }

    /// The waypoints; metres.
    pub fn waypoints(&self) -> &[Vec2] {
        &self.waypoints
    }

    /// Index of the waypoint the robot currently heads for.
    pub fn next_index(&self) -> usize {
        self.next
    }

    /// The waypoint the robot currently heads for; metres.
    pub fn target(&self) -> Vec2 {
        self.waypoints[self.next]
    }

    /// The goal (last waypoint); metres.
    pub fn goal(&self) -> Vec2 {
        self.waypoints[self.waypoints.len() - 1]
    }

    /// Total length of the waypoint polyline; metres.
    pub fn length_m(&self) -> f32 {
        self.waypoints.windows(2).map(|w| w[0].distance(w[1])).sum()
    }

    /// Length still to travel from `pos` (metres) via the remaining waypoints; metres.
    pub fn remaining_m(&self, pos: Vec2) -> f32 {
        let rest = &self.waypoints[self.next..];
        pos.distance(rest[0]) + rest.windows(2).map(|w| w[0].distance(w[1])).sum::<f32>()
    }

    /// True when `pos` (metres) is within `tolerance_m` of the goal.
    pub fn at_goal(&self, pos: Vec2, tolerance_m: f32) -> bool {
        pos.distance_squared(self.goal()) <= tolerance_m * tolerance_m
    }

    /// Preferred velocity (m/s) for a robot at `pos` (metres) with top speed `max_speed` (m/s,
    /// > 0) stepping `dt` (seconds, > 0).
    ///
    /// First advances past waypoints already reached (within [`WAYPOINT_TOLERANCE_CELLS`] of a
    /// cell or one step's travel), then past the next waypoint when the one after it is in line
    /// of sight (one visibility test per call). Heads for the next waypoint at `max_speed`; on the
    /// last leg the speed is at most `distance / dt`, so the step ends at the goal, not beyond.
    /// Zero at the goal and for non-finite or non-positive input.
    pub fn preferred_velocity(
        &mut self,
        grid: &PlanningGrid,
        pos: Vec2,
        max_speed: f32,
        dt: f32,
    ) -> Vec2 {
        if !(pos.is_finite() && max_speed.is_finite() && max_speed > 0.0 && dt > 0.0) {
            return Vec2::ZERO;
        }
        let last = self.waypoints.len() - 1;
        let tolerance = (WAYPOINT_TOLERANCE_CELLS * grid.cell_size()).max(max_speed * dt);
        let tolerance_sq = tolerance * tolerance;
        while self.next < last && pos.distance_squared(self.waypoints[self.next]) <= tolerance_sq {
            self.next += 1;
        }
        if self.next < last && line_of_sight(grid, pos, self.waypoints[self.next + 1]) {
            self.next += 1;
        }
        let to_target = self.waypoints[self.next] - pos;
        let distance = to_target.length();
        if distance <= GOAL_EPSILON_M {
            return Vec2::ZERO;
        }
        let speed = if self.next == last {
            max_speed.min(distance / dt)
        } else {
            max_speed
        };
        to_target * (speed / distance)
    }
}

/// Plans from `from` to `to` (metres): endpoints snapped to their nearest free cells, A*, then
/// string pulling. The first waypoint is `from`, the last exactly `to`. `None` for NaN input, a
/// grid without free cells, or when the snapped cells are not connected.
pub fn plan_path(
    planner: &mut AStar,
    grid: &PlanningGrid,
    from: Vec2,
    to: Vec2,
) -> Option<GlobalPath> {
    if !(from.is_finite() && to.is_finite()) {
        return None;
    }
    let start = grid.nearest_free(from)?;
    let goal = grid.nearest_free(to)?;
    let cells = planner.plan(grid, start, goal)?;
    GlobalPath::from_waypoints(smooth_path(grid, from, &cells, to))
}

/// Length of the smoothed path from `from` to `to` (metres), as task policies' "path distance";
/// `None` when there is no path.
pub fn path_distance(
    planner: &mut AStar,
    grid: &PlanningGrid,
    from: Vec2,
    to: Vec2,
) -> Option<f32> {
    plan_path(planner, grid, from, to).map(|p| p.length_m())
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::map::GridMap;

    fn grid(rows: &[&str], r: f32) -> PlanningGrid {
        PlanningGrid::new(&GridMap::from_rows(rows, 1.0).unwrap(), r)
    }

    const ROOM: [&str; 6] = [
        "........", "........", "@@@@@...", "........", "........", "........",
    ];

    #[test]
    fn open_space_is_one_straight_leg() {
        let g = grid(&["......"; 6], 0.3);
        let (a, b) = (Vec2::new(0.6, 0.7), Vec2::new(5.1, 4.9));
        let p = plan_path(&mut AStar::new(), &g, a, b).unwrap();
        assert_eq!(p.waypoints(), &[a, b]);
        assert!((p.length_m() - a.distance(b)).abs() < 1e-5);
    }

    #[test]
    fn path_goes_around_the_wall_and_ends_exactly_at_the_goal() {
        let g = grid(&ROOM, 0.3);
        let (a, b) = (Vec2::new(0.5, 4.5), Vec2::new(0.5, 0.5));
        let p = plan_path(&mut AStar::new(), &g, a, b).unwrap();
        assert_eq!((p.waypoints()[0], p.goal()), (a, b));
        assert!(p.length_m() > 10.0, "{:?}", p.waypoints());
        for w in p.waypoints().windows(2) {
            assert!(line_of_sight(&g, w[0], w[1]), "{:?}", p.waypoints());
        }
        let d = path_distance(&mut AStar::new(), &g, a, b).unwrap();
        assert_eq!(d, p.length_m());
    }

    #[test]
    fn start_inside_an_inflated_cell_is_snapped() {
        let g = grid(&ROOM, 0.6);
        // (0.5, 3.2): free in the map, inflated by the wall above and the border on the left.
        let a = Vec2::new(0.5, 3.2);
        assert!(!g.is_free(g.cell_of(a).unwrap()));
        let p = plan_path(&mut AStar::new(), &g, a, Vec2::new(6.5, 0.8)).unwrap();
        assert_eq!(p.waypoints()[0], a);
        assert_eq!(p.goal(), Vec2::new(6.5, 0.8));
    }

    #[test]
    fn unreachable_and_nan_have_no_path() {
        let g = grid(&["..@..", "..@..", "..@.."], 0.2);
        let mut a = AStar::new();
        assert!(plan_path(&mut a, &g, Vec2::new(0.5, 0.5), Vec2::new(4.5, 0.5)).is_none());
        assert!(plan_path(&mut a, &g, Vec2::NAN, Vec2::new(0.5, 0.5)).is_none());
        assert!(path_distance(&mut a, &g, Vec2::new(0.5, 0.5), Vec2::INFINITY).is_none());
    }

    #[test]
    fn following_the_path_reaches_the_goal_without_overshoot() {
        let g = grid(&ROOM, 0.3);
        let (a, b) = (Vec2::new(0.5, 4.5), Vec2::new(0.5, 0.5));
        let mut p = plan_path(&mut AStar::new(), &g, a, b).unwrap();
        let (mut pos, dt, vmax) = (a, 0.1, 1.3);
        let mut steps = 0;
        while pos != b && steps < 1000 {
            let v = p.preferred_velocity(&g, pos, vmax, dt);
            assert!(v.length() <= vmax * (1.0 + 1e-5), "{v}");
            if p.next_index() == p.waypoints().len() - 1 {
                assert!(v.length() * dt <= pos.distance(b) + 1e-5, "overshoot");
            }
            if v == Vec2::ZERO {
                break;
            }
            pos += v * dt;
            steps += 1;
        }
        assert!(pos.distance(b) < 1e-3, "{pos} after {steps} steps");
        assert_eq!(p.preferred_velocity(&g, pos, vmax, dt), Vec2::ZERO);
        assert!(p.at_goal(pos, 1e-3));
    }

    #[test]
    fn preferred_velocity_degenerate_input_is_zero() {
        let g = grid(&["...."], 0.2);
        let mut p = GlobalPath::from_waypoints(vec![Vec2::new(0.5, 0.5)]).unwrap();
        assert_eq!(
            p.preferred_velocity(&g, Vec2::new(0.5, 0.5), 1.0, 0.1),
            Vec2::ZERO
        );
        let mut p =
            GlobalPath::from_waypoints(vec![Vec2::new(0.5, 0.5), Vec2::new(3.5, 0.5)]).unwrap();
        assert_eq!(p.preferred_velocity(&g, Vec2::NAN, 1.0, 0.1), Vec2::ZERO);
        assert_eq!(
            p.preferred_velocity(&g, Vec2::new(1.0, 0.5), f32::NAN, 0.1),
            Vec2::ZERO
        );
        assert_eq!(
            p.preferred_velocity(&g, Vec2::new(1.0, 0.5), 1.0, 0.0),
            Vec2::ZERO
        );
        assert!(GlobalPath::from_waypoints(Vec::new()).is_none());
        let v = p.preferred_velocity(&g, Vec2::new(1.0, 0.5), 1.0, 0.1);
        assert!((v - Vec2::X).length() < 1e-6, "{v}");
        assert!((p.remaining_m(Vec2::new(1.0, 0.5)) - 2.5).abs() < 1e-6);
    }

    #[test]
    fn visible_later_waypoint_is_taken_early() {
        let g = grid(&["......"; 4], 0.2);
        let wp = vec![
            Vec2::new(0.5, 0.5),
            Vec2::new(2.5, 3.5),
            Vec2::new(5.5, 0.5),
        ];
        let mut p = GlobalPath::from_waypoints(wp).unwrap();
        let v = p.preferred_velocity(&g, Vec2::new(0.5, 0.5), 1.0, 0.1);
        assert_eq!(p.next_index(), 2);
        assert!(v.x > 0.99 && v.y.abs() < 1e-6, "{v}");
    }

    #[test]
    fn the_field_goes_around_a_wall_and_bounds_the_smoothed_path_from_above() {
        let g = grid(
            &[
                "........", "........", "@@@@@@..", "........", "........", "........",
            ],
            0.3,
        );
        let goal = [0.5, 0.5];
        let mut f = crate::nav::DistanceField::new(&g, goal).unwrap();
        assert!(f.distance_from(&g, goal) < 1e-6);
        let mut astar = crate::nav::AStar::new();
        for from in [[0.5, 4.5], [3.5, 5.5], [7.5, 0.5]] {
            let field = f.distance_from(&g, from);
            let smoothed =
                path_distance(&mut astar, &g, Vec2::from(from), Vec2::from(goal)).unwrap();
            let straight = Vec2::from(from).distance(Vec2::from(goal));
            assert!(
                field >= smoothed - 1e-4,
                "{from:?}: field {field} < A* {smoothed}"
            );
            assert!(
                field <= 1.09 * smoothed,
                "{from:?}: field {field} vs A* {smoothed}"
            );
            assert!(field >= straight - 1e-4);
        }
        // Below the wall the path detours through the gap on the right.
        assert!(f.distance_from(&g, [0.5, 4.5]) > 9.0);
    }
}
