//! The linear programs of ORCA (van den Berg, Guy, Lin, Manocha, "Reciprocal n-Body Collision
//! Avoidance", ISRR 2011, §5.2; RVO2 `Agent.cc`): a randomised-incremental-style 2-D LP
//! (Seidel, "Small-dimensional linear programming and convex hulls made easy", DCG 1991) over the
//! ORCA half-planes inside the max-speed disc, and the 3-D fallback that minimises the largest
//! violation of the agent lines when the half-planes have no common point.
//!
//! Floating-point failure path: a line whose direction is within [`RVO_EPSILON`] of parallel to
//! another is treated as parallel; if LP3's inner LP2 fails through rounding, the previous result
//! is kept (it is feasible for that LP by construction).

use glam::Vec2;

use super::lines::{Line, det};

/// The one tolerance of the ORCA geometry (RVO2's `RVO_EPSILON`).
pub const RVO_EPSILON: f32 = 0.00001;

/// Optimises on line `line_no` subject to the lines before it and `|v| <= radius` (m/s).
///
/// With `direction_opt`, `opt_velocity` is a unit direction to go as far as possible along;
/// otherwise the point of the line nearest to `opt_velocity` (m/s) is sought. Writes `result`
/// and returns true, or returns false (leaving `result`) when the constraints leave nothing of
/// the line.
pub fn linear_program_1(
    lines: &[Line],
    line_no: usize,
    radius: f32,
    opt_velocity: Vec2,
    direction_opt: bool,
    result: &mut Vec2,
) -> bool {
    let line = lines[line_no];
    let dot_product = line.point.dot(line.direction);
    let discriminant = dot_product * dot_product + radius * radius - line.point.length_squared();
    if discriminant < 0.0 {
        // Max speed circle fully invalidates line `line_no`.
        return false;
    }
    let sqrt_discriminant = discriminant.sqrt();
    let mut t_left = -dot_product - sqrt_discriminant;
    let mut t_right = -dot_product + sqrt_discriminant;
    for other in &lines[..line_no] {
        let denominator = det(line.direction, other.direction);
        let numerator = det(other.direction, line.point - other.point);
        if denominator.abs() <= RVO_EPSILON {
            // Lines `line_no` and `other` are (almost) parallel.
            if numerator < 0.0 {
                return false;
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            // Line `other` bounds line `line_no` on the right.
            t_right = t_right.min(t);
        } else {
            // Line `other` bounds line `line_no` on the left.
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return false;
        }
    }
    let t = if direction_opt {
        // Optimise direction: take the right or the left extreme.
        if opt_velocity.dot(line.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        // Optimise closest point (compared by hand: `f32::clamp` would panic on NaN bounds).
        let t = line.direction.dot(opt_velocity - line.point);
        if t < t_left {
            t_left
        } else if t > t_right {
            t_right
        } else {
            t
        }
    };
    *result = line.point + t * line.direction;
    true
}

/// Finds the velocity nearest `opt_velocity` (or, with `direction_opt`, farthest along the unit
/// direction `opt_velocity`) that satisfies every line and `|v| <= radius` (m/s).
///
/// Returns `lines.len()` on success, else the index of the first line that could not be
/// satisfied; `result` then holds the optimum for the lines before it.
pub fn linear_program_2(
    lines: &[Line],
    radius: f32,
    opt_velocity: Vec2,
    direction_opt: bool,
    result: &mut Vec2,
) -> usize {
    *result = if direction_opt {
        // Optimise direction. The optimisation velocity is of unit length in this case.
        opt_velocity * radius
    } else if opt_velocity.length_squared() > radius * radius {
        // Optimise closest point and outside circle.
        opt_velocity.normalize() * radius
    } else {
        // Optimise closest point and inside circle.
        opt_velocity
    };
    for i in 0..lines.len() {
        if lines[i].violation(*result) > 0.0 {
            // Result does not satisfy constraint i. Compute new optimal result.
            let temp_result = *result;
            if !linear_program_1(lines, i, radius, opt_velocity, direction_opt, result) {
                *result = temp_result;
                return i;
            }
        }
    }
    lines.len()
}

/// Fallback when [`linear_program_2`] failed at `begin_line`: keeps the first `num_obst_lines`
/// (obstacle) lines hard and minimises the largest violation of the remaining (agent) lines,
/// within `|v| <= radius` (m/s). `result` must hold LP2's partial result; `proj_lines` is scratch
/// space (cleared and reused, no allocation once it has grown).
pub fn linear_program_3(
    lines: &[Line],
    num_obst_lines: usize,
    begin_line: usize,
    radius: f32,
    result: &mut Vec2,
    proj_lines: &mut Vec<Line>,
) {
    let mut distance = 0.0;
    for i in begin_line..lines.len() {
        if lines[i].violation(*result) > distance {
            // Result does not satisfy constraint of line i.
            proj_lines.clear();
            proj_lines.extend_from_slice(&lines[..num_obst_lines]);
            for j in num_obst_lines..i {
                let determinant = det(lines[i].direction, lines[j].direction);
                let point = if determinant.abs() <= RVO_EPSILON {
                    // Line i and line j are parallel.
                    if lines[i].direction.dot(lines[j].direction) > 0.0 {
                        // Line i and line j point in the same direction.
                        continue;
                    }
                    // Line i and line j point in opposite direction.
                    0.5 * (lines[i].point + lines[j].point)
                } else {
                    lines[i].point
                        + (det(lines[j].direction, lines[i].point - lines[j].point) / determinant)
                            * lines[i].direction
                };
                proj_lines.push(Line {
                    point,
                    direction: (lines[j].direction - lines[i].direction).normalize(),
                });
            }
            let temp_result = *result;
            let outward = lines[i].direction.perp();
            if linear_program_2(proj_lines, radius, outward, true, result) < proj_lines.len() {
                // This should in principle not happen. The result is by definition already in
                // the feasible region of this linear program. If it fails, it is due to small
                // floating point error, and the current result is kept.
                *result = temp_result;
            }
            distance = lines[i].violation(*result);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The half-plane `n · v <= c` (unit normal `n`) as a line.
    fn half_plane(n: Vec2, c: f32) -> Line {
        let n = n.normalize();
        // violation(v) = det(n.perp(), n·c − v) = n·v − c.
        Line {
            point: n * c,
            direction: n.perp(),
        }
    }

    #[test]
    fn half_plane_helper_is_oriented() {
        let l = half_plane(Vec2::X, 1.0);
        assert!(l.violation(Vec2::new(0.5, 3.0)) < 0.0);
        assert!(l.violation(Vec2::new(1.5, 3.0)) > 0.0);
        assert!((l.violation(Vec2::new(2.0, 0.0)) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn no_lines_clamps_to_the_speed_disc() {
        let mut r = Vec2::ZERO;
        assert_eq!(
            linear_program_2(&[], 1.0, Vec2::new(3.0, 4.0), false, &mut r),
            0
        );
        assert!((r - Vec2::new(0.6, 0.8)).length() < 1e-6);
        assert_eq!(
            linear_program_2(&[], 1.0, Vec2::new(0.3, 0.4), false, &mut r),
            0
        );
        assert_eq!(r, Vec2::new(0.3, 0.4));
        assert_eq!(linear_program_2(&[], 2.0, Vec2::Y, true, &mut r), 0);
        assert_eq!(r, Vec2::new(0.0, 2.0));
    }

    #[test]
    fn single_line_projects_the_optimum() {
        let lines = [half_plane(Vec2::X, 0.5)];
        let mut r = Vec2::ZERO;
        assert_eq!(
            linear_program_2(&lines, 2.0, Vec2::new(1.0, 1.0), false, &mut r),
            1
        );
        assert!((r - Vec2::new(0.5, 1.0)).length() < 1e-6, "{r}");
    }

    #[test]
    fn line_outside_the_speed_disc_fails() {
        let lines = [half_plane(-Vec2::X, -3.0)]; // x >= 3
        let mut r = Vec2::ZERO;
        assert!(!linear_program_1(&lines, 0, 1.0, Vec2::ZERO, false, &mut r));
        assert_eq!(linear_program_2(&lines, 1.0, Vec2::ZERO, false, &mut r), 0);
    }

    #[test]
    fn parallel_lines() {
        let mut r = Vec2::ZERO;
        // Same direction: the tighter one decides, the other is skipped.
        let same = [half_plane(Vec2::X, 0.5), half_plane(Vec2::X, 0.2)];
        assert_eq!(
            linear_program_2(&same, 2.0, Vec2::new(1.0, 0.0), false, &mut r),
            2
        );
        assert!((r - Vec2::new(0.2, 0.0)).length() < 1e-6, "{r}");
        // Opposite directions with a gap between them: 0.2 <= x <= 0.5.
        let slab = [half_plane(Vec2::X, 0.5), half_plane(-Vec2::X, -0.2)];
        assert_eq!(
            linear_program_2(&slab, 2.0, Vec2::new(-1.0, 0.3), false, &mut r),
            2
        );
        assert!((r - Vec2::new(0.2, 0.3)).length() < 1e-6, "{r}");
        // Opposite directions, no overlap: x <= 0.2 and x >= 0.5.
        let empty = [half_plane(Vec2::X, 0.2), half_plane(-Vec2::X, -0.5)];
        assert_eq!(
            linear_program_2(&empty, 2.0, Vec2::new(1.0, 0.0), false, &mut r),
            1
        );
        assert!(!linear_program_1(&empty, 1, 2.0, Vec2::ZERO, false, &mut r));
    }

    /// Largest violation of `lines[from..]` at `v`.
    fn max_violation(lines: &[Line], from: usize, v: Vec2) -> f32 {
        lines[from..]
            .iter()
            .map(|l| l.violation(v))
            .fold(f32::NEG_INFINITY, f32::max)
    }

    /// Brute-force minimum over a fine grid of the speed disc of the largest agent violation,
    /// subject to the obstacle lines.
    fn brute_min_max(lines: &[Line], num_obst: usize, radius: f32) -> f32 {
        let n = 800;
        let mut best = f32::INFINITY;
        for i in 0..=n {
            for j in 0..=n {
                let v = Vec2::new(
                    -radius + 2.0 * radius * i as f32 / n as f32,
                    -radius + 2.0 * radius * j as f32 / n as f32,
                );
                if v.length() > radius || max_violation(&lines[..num_obst], 0, v) > 1e-6 {
                    continue;
                }
                best = best.min(max_violation(lines, num_obst, v));
            }
        }
        best
    }

    #[test]
    fn infeasible_lp2_falls_back_to_lp3_which_minimises_the_largest_violation() {
        // Three half-planes pointing outward from a triangle: x >= 1, y >= 1, x + y <= 0.5.
        let lines = [
            half_plane(-Vec2::X, -1.0),
            half_plane(-Vec2::Y, -1.0),
            half_plane(Vec2::ONE, 0.5 / 2f32.sqrt()),
        ];
        let radius = 2.0;
        let mut r = Vec2::ZERO;
        let fail = linear_program_2(&lines, radius, Vec2::ZERO, false, &mut r);
        assert!(fail < lines.len());
        let mut scratch = Vec::new();
        linear_program_3(&lines, 0, fail, radius, &mut r, &mut scratch);
        let got = max_violation(&lines, 0, r);
        let best = brute_min_max(&lines, 0, radius);
        assert!(got <= best + 2e-3, "LP3 {got} vs brute force {best} at {r}");
        assert!(r.length() <= radius + 1e-5);
    }

    #[test]
    fn lp3_keeps_obstacle_lines_hard() {
        // Obstacle: x <= 0. Agents: x >= 0.5 and y >= 0.5 and y <= -0.5 (infeasible).
        let lines = [
            half_plane(Vec2::X, 0.0),
            half_plane(-Vec2::X, -0.5),
            half_plane(-Vec2::Y, -0.5),
            half_plane(Vec2::Y, -0.5),
        ];
        let radius = 1.5;
        let mut r = Vec2::ZERO;
        let fail = linear_program_2(&lines, radius, Vec2::new(1.0, 0.0), false, &mut r);
        assert!((1..lines.len()).contains(&fail));
        let mut scratch = Vec::new();
        linear_program_3(&lines, 1, fail, radius, &mut r, &mut scratch);
        assert!(lines[0].violation(r) <= 1e-5, "{r}");
        let got = max_violation(&lines, 1, r);
        let best = brute_min_max(&lines, 1, radius);
        assert!(got <= best + 2e-3, "LP3 {got} vs brute force {best} at {r}");
    }

    #[test]
    fn lp3_with_parallel_agent_lines() {
        // x >= 0.5 and x <= -0.5: parallel, opposite. Optimum of the max violation: x = 0.
        let lines = [half_plane(-Vec2::X, -0.5), half_plane(Vec2::X, -0.5)];
        let mut r = Vec2::ZERO;
        let fail = linear_program_2(&lines, 1.0, Vec2::new(0.0, 0.5), false, &mut r);
        assert_eq!(fail, 1);
        let mut scratch = Vec::new();
        linear_program_3(&lines, 0, fail, 1.0, &mut r, &mut scratch);
        assert!(r.x.abs() < 1e-4, "{r}");
        assert!(r.is_finite());
    }
}
