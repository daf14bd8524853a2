//! ORCA half-planes (van den Berg, Guy, Lin, Manocha, "Reciprocal n-Body Collision Avoidance",
//! ISRR 2011, §4–5; obstacle cases as in the RVO2 library, `Agent::computeNewVelocity`).
//!
//! A [`Line`] bounds the permitted velocities to the half-plane on the **left** of its directed
//! line: `v` is permitted when `det(direction, point − v) <= 0`. Agent lines take half of the
//! avoidance effort (reciprocity, ½ responsibility); obstacle lines take all of it and are hard
//! constraints, placed before the agent lines.

use glam::Vec2;

use super::lp::RVO_EPSILON;
use super::obstacles::{ObstacleNeighbor, ObstacleSet};

/// The 2-D cross product `a.x·b.y − a.y·b.x`.
pub fn det(a: Vec2, b: Vec2) -> f32 {
    a.perp_dot(b)
}

/// A directed line; the permitted half-plane lies on its left.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Line {
    /// A point on the line; m/s (velocity space).
    pub point: Vec2,
    /// Unit direction of the line.
    pub direction: Vec2,
}

impl Line {
    /// How far `v` (m/s) lies on the forbidden side; m/s, > 0 when `v` violates the line.
    pub fn violation(&self, v: Vec2) -> f32 {
        det(self.direction, self.point - v)
    }
}

/// `v / |v|`, or `fallback` when `v` is zero or not finite after normalising.
fn unit_or(v: Vec2, fallback: Vec2) -> Vec2 {
    v.try_normalize().unwrap_or(fallback)
}

/// Direction of the left leg of the cone from the origin tangent to the disc of radius `radius`
/// around `rel` (`leg = sqrt(|rel|² − radius²)`).
fn left_leg(rel: Vec2, radius: f32, dist_sq: f32) -> Vec2 {
    let leg = (dist_sq - radius * radius).max(0.0).sqrt();
    Vec2::new(rel.x * leg - rel.y * radius, rel.x * radius + rel.y * leg) / dist_sq
}

/// Direction of the right leg of the same cone.
fn right_leg(rel: Vec2, radius: f32, dist_sq: f32) -> Vec2 {
    let leg = (dist_sq - radius * radius).max(0.0).sqrt();
    Vec2::new(rel.x * leg + rel.y * radius, -rel.x * radius + rel.y * leg) / dist_sq
}

/// The ORCA line one agent gets from one neighbour, taking half the responsibility.
///
/// - `relative_position`: neighbour position − own position; metres.
/// - `relative_velocity`: own velocity − neighbour velocity; m/s.
/// - `velocity`: own current velocity; m/s.
/// - `combined_radius`: sum of both radii; metres, >= 0.
/// - `inv_time_horizon`: 1 / time horizon; 1/s, > 0.
/// - `inv_time_step`: 1 / simulation step, used when the discs already overlap; 1/s, > 0.
/// - `fallback`: unit direction to push along when the geometry gives none (coincident agents
///   with equal velocities).
pub fn agent_line(
    relative_position: Vec2,
    relative_velocity: Vec2,
    velocity: Vec2,
    combined_radius: f32,
    inv_time_horizon: f32,
    inv_time_step: f32,
    fallback: Vec2,
) -> Line {
    let dist_sq = relative_position.length_squared();
    let combined_radius_sq = combined_radius * combined_radius;
    let direction;
    let u;
    if dist_sq > combined_radius_sq {
        // No collision. Vector from cutoff centre to relative velocity.
        let w = relative_velocity - inv_time_horizon * relative_position;
        let w_length_sq = w.length_squared();
        let dot_product_1 = w.dot(relative_position);
        if dot_product_1 < 0.0 && dot_product_1 * dot_product_1 > combined_radius_sq * w_length_sq {
            // Project on cut-off circle.
            let w_length = w_length_sq.sqrt();
            let unit_w = w / w_length;
            direction = Vec2::new(unit_w.y, -unit_w.x);
            u = (combined_radius * inv_time_horizon - w_length) * unit_w;
        } else {
            // Project on legs.
            direction = if det(relative_position, w) > 0.0 {
                // Project on left leg.
                left_leg(relative_position, combined_radius, dist_sq)
            } else {
                // Project on right leg.
                -right_leg(relative_position, combined_radius, dist_sq)
            };
            let dot_product_2 = relative_velocity.dot(direction);
            u = dot_product_2 * direction - relative_velocity;
        }
    } else {
        // Collision. Project on cut-off circle of time step.
        let w = relative_velocity - inv_time_step * relative_position;
        let w_length = w.length();
        let unit_w = if w_length > RVO_EPSILON {
            w / w_length
        } else {
            // The relative velocity would close the gap exactly in this step (w = 0): push
            // apart, away from the other disc; coincident discs have no such direction, so the
            // fallback.
            (-relative_position).try_normalize().unwrap_or(fallback)
        };
        direction = Vec2::new(unit_w.y, -unit_w.x);
        u = (combined_radius * inv_time_step - w_length) * unit_w;
    }
    Line {
        point: velocity + 0.5 * u,
        direction,
    }
}

/// Appends the ORCA lines of the obstacle edges `neighbors` (nearest first, from
/// [`ObstacleSet::query`]) to `lines`, which must hold only obstacle lines built so far (normally
/// empty): an edge whose velocity obstacle those lines already cover adds nothing.
///
/// - `position`, `velocity`: own state; metres, m/s.
/// - `radius`: own radius; metres, >= 0.
/// - `inv_time_horizon_obst`: 1 / obstacle time horizon; 1/s, > 0.
pub fn obstacle_lines(
    obstacles: &ObstacleSet,
    neighbors: &[ObstacleNeighbor],
    position: Vec2,
    velocity: Vec2,
    radius: f32,
    inv_time_horizon_obst: f32,
    lines: &mut Vec<Line>,
) {
    let vertices = obstacles.vertices();
    let radius_sq = radius * radius;
    for neighbor in neighbors {
        let mut obstacle_1 = &vertices[neighbor.edge as usize];
        let mut obstacle_2 = &vertices[obstacle_1.next as usize];
        let relative_position_1 = obstacle_1.point - position;
        let relative_position_2 = obstacle_2.point - position;

        // Check if velocity obstacle of obstacle is already taken care of by previously
        // constructed obstacle ORCA lines.
        let already_covered = lines.iter().any(|line| {
            det(
                inv_time_horizon_obst * relative_position_1 - line.point,
                line.direction,
            ) - inv_time_horizon_obst * radius
                >= -RVO_EPSILON
                && det(
                    inv_time_horizon_obst * relative_position_2 - line.point,
                    line.direction,
                ) - inv_time_horizon_obst * radius
                    >= -RVO_EPSILON
        });
        if already_covered {
            continue;
        }

        // Not yet covered. Check for collisions.
        let dist_sq_1 = relative_position_1.length_squared();
        let dist_sq_2 = relative_position_2.length_squared();
        let obstacle_vector = obstacle_2.point - obstacle_1.point;
        let s = (-relative_position_1).dot(obstacle_vector) / obstacle_vector.length_squared();
        let dist_sq_line = (-relative_position_1 - s * obstacle_vector).length_squared();

        if s < 0.0 && dist_sq_1 <= radius_sq {
            // Collision with left vertex. Ignore if non-convex.
            if obstacle_1.is_convex {
                lines.push(Line {
                    point: Vec2::ZERO,
                    direction: unit_or(relative_position_1.perp(), -obstacle_1.unit_dir),
                });
            }
            continue;
        } else if s > 1.0 && dist_sq_2 <= radius_sq {
            // Collision with right vertex. Ignore if non-convex or if it will be taken care of
            // by the neighbouring obstacle.
            if obstacle_2.is_convex && det(relative_position_2, obstacle_2.unit_dir) >= 0.0 {
                lines.push(Line {
                    point: Vec2::ZERO,
                    direction: unit_or(relative_position_2.perp(), -obstacle_1.unit_dir),
                });
            }
            continue;
        } else if (0.0..=1.0).contains(&s) && dist_sq_line <= radius_sq {
            // Collision with obstacle segment. (RVO2 tests `s < 1`; at `s == 1` exactly no case
            // would match and the right leg's square root would be of a negative number.)
            lines.push(Line {
                point: Vec2::ZERO,
                direction: -obstacle_1.unit_dir,
            });
            continue;
        }

        // No collision. Compute legs. When obliquely viewed, both legs can come from a single
        // vertex. Legs extend cut-off line when non-convex vertex.
        let left_leg_direction;
        let right_leg_direction;
        // Which vertex alone defines the velocity obstacle, when the edge is viewed obliquely.
        let (mut oblique_left, mut oblique_right) = (false, false);
        if s < 0.0 && dist_sq_line <= radius_sq {
            // Obstacle viewed obliquely so that left vertex defines velocity obstacle.
            if !obstacle_1.is_convex {
                continue; // Ignore obstacle.
            }
            obstacle_2 = obstacle_1;
            oblique_left = true;
            left_leg_direction = left_leg(relative_position_1, radius, dist_sq_1);
            right_leg_direction = right_leg(relative_position_1, radius, dist_sq_1);
        } else if s > 1.0 && dist_sq_line <= radius_sq {
            // Obstacle viewed obliquely so that right vertex defines velocity obstacle.
            if !obstacle_2.is_convex {
                continue; // Ignore obstacle.
            }
            obstacle_1 = obstacle_2;
            oblique_right = true;
            left_leg_direction = left_leg(relative_position_2, radius, dist_sq_2);
            right_leg_direction = right_leg(relative_position_2, radius, dist_sq_2);
        } else {
            // Usual situation.
            left_leg_direction = if obstacle_1.is_convex {
                left_leg(relative_position_1, radius, dist_sq_1)
            } else {
                // Left vertex non-convex; left leg extends cut-off line.
                -obstacle_1.unit_dir
            };
            right_leg_direction = if obstacle_2.is_convex {
                right_leg(relative_position_2, radius, dist_sq_2)
            } else {
                // Right vertex non-convex; right leg extends cut-off line.
                obstacle_1.unit_dir
            };
        }

        // Legs can never point into neighbouring edge when convex vertex, take cut-off line of
        // neighbouring edge instead. If velocity projected on "foreign" leg, no constraint is
        // added: the neighbouring edge gives it.
        //
        // Departure from RVO2: viewed obliquely, the edge compared against is this edge itself
        // (the right leg of the left vertex against this edge's direction, the left leg of the
        // right vertex against its predecessor, which is this edge), and such a leg is not
        // foreign: it is this edge's own cut-off line, and no other edge adds it. It happens
        // only when the agent is past the vertex at exactly its radius from the edge's line
        // (one leg of the vertex then runs along that line, and rounding decides the test):
        // RVO2 adds no line for this edge there, the other edge at the vertex defers back the
        // same way, and an agent that slid along a wall past a corner gets no obstacle line at
        // all and can walk into the obstacle (every penetration deeper than 5 mm of RVO2's
        // Blocks, seeds 1-60, is this case). Elsewhere the test cannot pass for an edge the
        // agent faces, so nothing else changes.
        let left_neighbor = &vertices[obstacle_1.prev as usize];
        let (mut left_leg_direction, mut right_leg_direction) =
            (left_leg_direction, right_leg_direction);
        let mut is_left_leg_foreign = false;
        let mut is_right_leg_foreign = false;
        if obstacle_1.is_convex && det(left_leg_direction, -left_neighbor.unit_dir) >= 0.0 {
            // Left leg points into obstacle.
            left_leg_direction = -left_neighbor.unit_dir;
            is_left_leg_foreign = !oblique_right;
        }
        if obstacle_2.is_convex && det(right_leg_direction, obstacle_2.unit_dir) <= 0.0 {
            // Right leg points into obstacle.
            right_leg_direction = obstacle_2.unit_dir;
            is_right_leg_foreign = !oblique_left;
        }

        // Compute cut-off centres.
        let left_cutoff = inv_time_horizon_obst * (obstacle_1.point - position);
        let right_cutoff = inv_time_horizon_obst * (obstacle_2.point - position);
        let cutoff_vector = right_cutoff - left_cutoff;
        let same_vertex = std::ptr::eq(obstacle_1, obstacle_2);

        // Project current velocity on velocity obstacle. Check if current velocity is projected
        // on cut-off circles.
        let t = if same_vertex {
            0.5
        } else {
            (velocity - left_cutoff).dot(cutoff_vector) / cutoff_vector.length_squared()
        };
        let t_left = (velocity - left_cutoff).dot(left_leg_direction);
        let t_right = (velocity - right_cutoff).dot(right_leg_direction);

        if (t < 0.0 && t_left < 0.0) || (same_vertex && t_left < 0.0 && t_right < 0.0) {
            // Project on left cut-off circle.
            let unit_w = unit_or(velocity - left_cutoff, unit_or(-left_cutoff, Vec2::X));
            lines.push(Line {
                point: left_cutoff + radius * inv_time_horizon_obst * unit_w,
                direction: Vec2::new(unit_w.y, -unit_w.x),
            });
            continue;
        } else if t > 1.0 && t_right < 0.0 {
            // Project on right cut-off circle.
            let unit_w = unit_or(velocity - right_cutoff, unit_or(-right_cutoff, Vec2::X));
            lines.push(Line {
                point: right_cutoff + radius * inv_time_horizon_obst * unit_w,
                direction: Vec2::new(unit_w.y, -unit_w.x),
            });
            continue;
        }

        // Project on left leg, right leg, or cut-off line, whichever is closest to velocity.
        let dist_sq_cutoff = if !(0.0..=1.0).contains(&t) || same_vertex {
            f32::INFINITY
        } else {
            velocity.distance_squared(left_cutoff + t * cutoff_vector)
        };
        let dist_sq_left = if t_left < 0.0 {
            f32::INFINITY
        } else {
            velocity.distance_squared(left_cutoff + t_left * left_leg_direction)
        };
        let dist_sq_right = if t_right < 0.0 {
            f32::INFINITY
        } else {
            velocity.distance_squared(right_cutoff + t_right * right_leg_direction)
        };

        if dist_sq_cutoff <= dist_sq_left && dist_sq_cutoff <= dist_sq_right {
            // Project on cut-off line.
            let direction = -obstacle_1.unit_dir;
            lines.push(Line {
                point: left_cutoff + radius * inv_time_horizon_obst * direction.perp(),
                direction,
            });
        } else if dist_sq_left <= dist_sq_right {
            // Project on left leg.
            if is_left_leg_foreign {
                continue;
            }
            let direction = left_leg_direction;
            lines.push(Line {
                point: left_cutoff + radius * inv_time_horizon_obst * direction.perp(),
                direction,
            });
        } else {
            // Project on right leg.
            if is_right_leg_foreign {
                continue;
            }
            let direction = -right_leg_direction;
            lines.push(Line {
                point: right_cutoff + radius * inv_time_horizon_obst * direction.perp(),
                direction,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TAU_INV: f32 = 0.5;
    const STEP_INV: f32 = 4.0;

    #[test]
    fn perp_is_the_left_normal() {
        // RVO2 writes Vector2(-d.y, d.x) for the left normal; glam's perp is the same.
        let d = Vec2::new(0.6, 0.8);
        assert_eq!(d.perp(), Vec2::new(-0.8, 0.6));
        assert!(det(d, d.perp()) > 0.0);
    }

    #[test]
    fn far_neighbour_line_admits_the_current_velocity() {
        let v = Vec2::new(1.0, 0.0);
        let line = agent_line(Vec2::new(0.0, 10.0), v, v, 0.5, TAU_INV, STEP_INV, Vec2::X);
        assert!((line.direction.length() - 1.0).abs() < 1e-6);
        assert!(line.violation(v) <= 0.0);
    }

    #[test]
    fn head_on_lines_are_reciprocal() {
        let (pa, pb) = (Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0));
        let (va, vb) = (Vec2::new(1.0, 0.0), Vec2::new(-1.0, 0.0));
        let la = agent_line(pb - pa, va - vb, va, 0.5, TAU_INV, STEP_INV, Vec2::X);
        let lb = agent_line(pa - pb, vb - va, vb, 0.5, TAU_INV, STEP_INV, Vec2::X);
        // Each takes half: u_a = -u_b, so (point - velocity) mirror each other.
        let (ua, ub) = (la.point - va, lb.point - vb);
        assert!((ua + ub).length() < 1e-6, "{ua} {ub}");
        assert!(la.violation(va) > 0.0 && lb.violation(vb) > 0.0);
        // Taking the full correction u alone (velocity + u) is strictly permitted.
        assert!(la.violation(va + 2.0 * ua) < 0.0);
    }

    #[test]
    fn overlapping_agents_use_the_time_step() {
        // Overlap by 0.1 m with zero velocities: separating within one step needs 0.1 * 4 m/s
        // in total, half each.
        let line = agent_line(
            Vec2::new(0.4, 0.0),
            Vec2::ZERO,
            Vec2::ZERO,
            0.5,
            TAU_INV,
            STEP_INV,
            Vec2::X,
        );
        let needed = line.violation(Vec2::ZERO);
        assert!((needed - 0.2).abs() < 1e-5, "{needed}");
        assert!(line.violation(Vec2::new(-0.2, 0.0)).abs() < 1e-5);
    }

    #[test]
    fn closing_the_gap_exactly_in_one_step_pushes_apart_not_along_the_fallback() {
        // Overlapping (0.25 m apart, combined radius 0.35 m) and approaching at exactly
        // 0.25 m per step: w = 0. The line must forbid going on toward the other disc and let
        // the robot stop or back away, whatever the fallback says.
        let p = Vec2::new(0.25, 0.0);
        let v = Vec2::new(1.0, 0.0);
        let line = agent_line(p, v, v, 0.35, TAU_INV, 4.0, Vec2::X);
        assert!(line.point.is_finite() && line.direction.is_finite());
        assert!(line.violation(v) > 0.0, "going on is forbidden");
        // (Pushed along +x, the fallback, the line demanded more than full speed toward it.)
        assert!(
            line.violation(Vec2::ZERO) <= 0.0,
            "standing still is allowed"
        );
        assert!(
            line.violation(Vec2::new(-0.5, 0.0)) <= 0.0,
            "backing away is allowed"
        );
    }

    #[test]
    fn coincident_agents_give_a_finite_line() {
        let line = agent_line(
            Vec2::ZERO,
            Vec2::ZERO,
            Vec2::ZERO,
            0.5,
            TAU_INV,
            STEP_INV,
            Vec2::Y,
        );
        assert!(line.point.is_finite() && line.direction.is_finite());
        assert!(line.violation(Vec2::ZERO) > 0.0);
        assert!(line.violation(Vec2::new(0.0, 2.0)) <= 0.0);
    }

    fn wall() -> ObstacleSet {
        // A thin wall along y = 1 from x = -5 to x = 5 (both sides are free).
        ObstacleSet::from_polygons(&[vec![Vec2::new(-5.0, 1.0), Vec2::new(5.0, 1.0)]], None)
    }

    fn lines_for(set: &ObstacleSet, p: Vec2, v: Vec2, r: f32) -> Vec<Line> {
        let mut near = Vec::new();
        set.query(p, 10.0, &mut near);
        let mut lines = Vec::new();
        obstacle_lines(set, &near, p, v, r, 1.0, &mut lines);
        lines
    }

    #[test]
    fn obstacle_cut_off_line_limits_approach_speed() {
        let set = wall();
        let lines = lines_for(&set, Vec2::ZERO, Vec2::new(0.0, 1.0), 0.25);
        assert_eq!(lines.len(), 1, "{lines:?}");
        // Towards the wall at most (1 - 0.25) / tau = 0.75 m/s.
        assert!(lines[0].violation(Vec2::new(0.0, 0.75)).abs() < 1e-5);
        assert!(lines[0].violation(Vec2::new(0.0, 0.8)) > 0.0);
        assert!(lines[0].violation(Vec2::new(3.0, -1.0)) <= 0.0);
    }

    #[test]
    fn obstacle_collision_forbids_moving_further_in() {
        let set = wall();
        let lines = lines_for(&set, Vec2::new(0.0, 0.9), Vec2::ZERO, 0.25);
        assert_eq!(lines.len(), 1);
        assert!(lines[0].violation(Vec2::new(0.0, 0.1)) > 0.0);
        assert!(lines[0].violation(Vec2::new(1.0, -0.1)) <= 0.0);
        // Past the wall's end, the vertex is the constraint.
        let lines = lines_for(&set, Vec2::new(5.1, 0.9), Vec2::ZERO, 0.25);
        assert!(!lines.is_empty());
        for line in &lines {
            assert!(line.point.is_finite() && line.direction.is_finite());
            assert!(line.violation(Vec2::new(-0.1, 0.1)) > 0.0);
        }
    }

    #[test]
    fn agent_exactly_on_a_vertex_is_finite() {
        let set = wall();
        for p in [
            Vec2::new(5.0, 1.0),
            Vec2::new(-5.0, 1.0),
            Vec2::new(0.0, 1.0),
        ] {
            for line in lines_for(&set, p + Vec2::new(0.0, -1e-7), Vec2::ZERO, 0.25) {
                assert!(line.point.is_finite() && line.direction.is_finite(), "{p}");
            }
        }
    }
}
