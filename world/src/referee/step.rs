//! [`World::step`]: one tick of the referee — take the answers (validated, repaired), book open
//! tasks with the shared claim rule, integrate, check contacts, advance pickups and deliveries.

use glam::Vec2;
use ipc_schema::{BodyStatus, NO_TASK};

use allocator::claims::competes;
use allocator::{Claim, resolve};

use crate::contacts::Disc;
use crate::metrics::{STALL_SPEED_MPS, Violation};
use crate::tasks::TaskPhase;
use scenario::DeadBody;

use super::{GridIntent, World};

/// Relative tolerance on the max speed before a command counts as over speed.
const SPEED_TOLERANCE: f32 = 1e-4;

impl World {
    /// Advances the episode by one tick using the answers received.
    pub fn step(&mut self) {
        let f = &self.scenario.file;
        let dt = f.sim.dt_s;
        let max_speed = f.robots.max_speed_mps;
        let tick = self.tick;

        // 1. Validate and take commands and claims.
        for id in 0..self.robots.len() {
            let slot = &mut self.robots[id];
            if !slot.status.is_active() {
                continue;
            }
            let Some(msg) = self.answers[id].take() else {
                // Soft deadline: keep the last command for up to `command_timeout_s`, then the
                // command watchdog brakes the robot to a stop.
                self.metrics.deadline_misses += 1;
                slot.stale = true;
                slot.silent_s += dt as f64;
                if slot.silent_s > f.sim.command_timeout_s {
                    let speed = slot.command.length();
                    let slower = (speed - f.robots.max_decel_mps2 * dt).max(0.0);
                    slot.command = slot.command.normalize_or_zero() * slower;
                }
                continue;
            };
            slot.stale = false;
            slot.silent_s = 0.0;
            if BodyStatus::from_u8(msg.status).is_none() {
                self.metrics.violation(Violation::BadStatus);
            }
            let v = Vec2::from(msg.cmd_velocity);
            slot.command = if !v.is_finite() {
                self.metrics.violation(Violation::NonFiniteVelocity);
                Vec2::ZERO
            } else if v.length() > max_speed * (1.0 + SPEED_TOLERANCE) {
                self.metrics.violation(Violation::OverSpeed);
                v.clamp_length_max(max_speed)
            } else {
                v
            };
            slot.busy_s = if msg.busy_s.is_finite() && msg.busy_s >= 0.0 {
                msg.busy_s
            } else {
                0.0
            };
            slot.intent = GridIntent {
                hold_cell: msg.hold_cell,
                priority: msg.nav_priority,
                moves: msg.moves,
            };
            if msg.decision_us > 0 {
                self.metrics.decision_us_sum += msg.decision_us as u64;
                self.metrics.decisions += 1;
            }
            // Claims: the world records the tick it first saw a claim (an agent cannot backdate).
            let claim_task = msg.claim_task;
            if claim_task == NO_TASK {
                slot.claim = None;
            } else if claim_task == slot.task || self.book.open().binary_search(&claim_task).is_ok()
            {
                let first_tick = match slot.claim {
                    Some((t, c)) if t == claim_task => c.tick,
                    _ => tick,
                };
                slot.claim = Some((
                    claim_task,
                    Claim {
                        robot: id as u32,
                        tick: first_tick,
                        eta_s: msg.claim_eta_s,
                    },
                ));
            } else {
                self.metrics.violation(Violation::BadClaim);
                slot.claim = None;
            }
            // A booked robot that no longer claims its task releases it.
            if slot.task != NO_TASK && slot.claim.map(|(t, _)| t) != Some(slot.task) {
                let released = std::mem::replace(&mut slot.task, NO_TASK);
                slot.status = BodyStatus::Idle;
                self.book.reopen(released);
                self.metrics.tasks_reopened += 1;
            }
        }

        // 2. Book open tasks with the shared claim rule (an open task has no holder, so the
        // claims that compete are free robots').
        let open: Vec<u32> = self.book.open().to_vec();
        for task in open {
            let winner = resolve(self.robots.iter().filter_map(|r| match r.claim {
                Some((t, c)) if competes(task, t, r.task, r.status.is_active()) => Some(c),
                _ => None,
            }));
            if let Some(w) = winner {
                let claim_s = w.tick as f64 * dt as f64;
                if self.book.book(task, w.robot, claim_s) {
                    let slot = &mut self.robots[w.robot as usize];
                    slot.task = task;
                    slot.status = BodyStatus::ToPickup;
                }
            }
        }

        // 3. Pauses (`[delays]`), then integrate; a busy robot slower than the stall speed
        // extends its stall.
        if let Some(delays) = self.delays.as_mut() {
            self.metrics.pauses += delays.tick(&mut self.robots, dt);
        }
        for slot in &mut self.robots {
            if slot.pause_s > 0.0 {
                slot.velocity = Vec2::ZERO;
                self.metrics.paused_robot_s += dt as f64;
            } else if slot.status.is_active() {
                slot.velocity = slot.command;
                slot.position += slot.velocity * dt;
            } else {
                slot.velocity = Vec2::ZERO;
            }
            let busy = matches!(slot.status, BodyStatus::ToPickup | BodyStatus::ToDelivery);
            if busy && slot.velocity.length() < STALL_SPEED_MPS {
                slot.stall_s += dt as f64;
                self.metrics.stalled_robot_s += dt as f64;
                self.metrics.max_stall_s = self.metrics.max_stall_s.max(slot.stall_s);
            } else {
                slot.stall_s = 0.0;
            }
        }

        // 4. Contacts.
        let keep_dead = f.failure.dead_body == DeadBody::Obstacle;
        let discs: Vec<Disc> = self
            .robots
            .iter()
            .enumerate()
            .filter(|(_, r)| r.status.is_active() || (keep_dead && r.status == BodyStatus::Failed))
            .map(|(id, r)| Disc {
                id: id as u32,
                center: r.position,
                radius: r.radius,
            })
            .collect();
        let report = self.contacts.check(&discs, &self.scenario.map);
        self.metrics.collisions_agent_agent += report.new_agent_agent() as u64;
        self.metrics.collisions_agent_obstacle += report.new_agent_obstacle() as u64;
        self.metrics.min_separation_m = self.metrics.min_separation_m.min(report.min_separation_m);
        self.metrics.max_obstacle_penetration_m = self
            .metrics
            .max_obstacle_penetration_m
            .max(report.max_obstacle_penetration_m);
        self.last_contacts = report;

        // 5. Tasks: pickups and deliveries at the new positions.
        self.tick += 1;
        let now = self.time_s();
        let tol_sq = f.tasks.arrival_tolerance_m.powi(2);
        for slot in &mut self.robots {
            if slot.task == NO_TASK || !slot.status.is_active() {
                continue;
            }
            let Some(rec) = self.book.get(slot.task) else {
                continue;
            };
            match rec.phase {
                TaskPhase::Booked if slot.position.distance_squared(rec.spec.origin) <= tol_sq => {
                    self.book.pick_up(slot.task, now);
                    slot.status = BodyStatus::ToDelivery;
                }
                TaskPhase::Carried
                    if slot.position.distance_squared(rec.spec.destination) <= tol_sq =>
                {
                    self.book.deliver(slot.task, now);
                    slot.task = NO_TASK;
                    slot.claim = None;
                    slot.status = BodyStatus::Idle;
                }
                _ => {}
            }
        }
        self.book.refill(now);
    }
}
