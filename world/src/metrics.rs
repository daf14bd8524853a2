//! Episode metrics with the names used everywhere (terminal, `summary.json`, papers):
//! makespan, TTD (total travel delay), throughput, collisions, minimum separation, deadline
//! misses, violations.

use crate::tasks::{TaskBook, TaskPhase};

/// A typed record of bad input from an agent; the world repairs it and goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Violation {
    /// The message's schema version differs from ours.
    SchemaVersion,
    /// The message's robot id is out of range or not the sender's slot.
    UnknownRobot,
    /// The message answers a tick other than the current one (stale or future).
    WrongTick,
    /// A commanded velocity component was NaN or infinite (command dropped: hold position).
    NonFiniteVelocity,
    /// The commanded speed exceeded the max speed (command clamped).
    OverSpeed,
    /// A claim for a task that does not exist or is not open (claim ignored).
    BadClaim,
    /// A status byte that is not a known status.
    BadStatus,
    /// A message whose pid differs from the robot's registered process (spoofing).
    ForeignSender,
    /// A hello whose scenario digest differs from the world's: the agent loaded another
    /// scenario (map, values, starts or tasks) and is not admitted.
    ScenarioMismatch,
    /// A hello without the run's secret, to a world started by `dcmrta run`: not one of the
    /// run's own agents, not admitted.
    BadSecret,
    /// A hello whose reported pid is not the pid the kernel says holds the sending iceoryx2
    /// node (a lie, or an agent in another pid namespace): admitted, and watched under the
    /// kernel's pid.
    WrongPid,
    /// A hello from a node that no live process holds, as the kernel reports it: not admitted.
    UnknownNode,
}

impl Violation {
    /// Every kind, for reports.
    pub const ALL: [Violation; 12] = [
        Violation::SchemaVersion,
        Violation::UnknownRobot,
        Violation::WrongTick,
        Violation::NonFiniteVelocity,
        Violation::OverSpeed,
        Violation::BadClaim,
        Violation::BadStatus,
        Violation::ForeignSender,
        Violation::ScenarioMismatch,
        Violation::BadSecret,
        Violation::WrongPid,
        Violation::UnknownNode,
    ];

    /// Snake-case name used in result files.
    pub fn name(self) -> &'static str {
        match self {
            Violation::SchemaVersion => "schema_version",
            Violation::UnknownRobot => "unknown_robot",
            Violation::WrongTick => "wrong_tick",
            Violation::NonFiniteVelocity => "non_finite_velocity",
            Violation::OverSpeed => "over_speed",
            Violation::BadClaim => "bad_claim",
            Violation::BadStatus => "bad_status",
            Violation::ForeignSender => "foreign_sender",
            Violation::ScenarioMismatch => "scenario_mismatch",
            Violation::BadSecret => "bad_secret",
            Violation::WrongPid => "wrong_pid",
            Violation::UnknownNode => "unknown_node",
        }
    }
}

/// A busy robot moving slower than this is stalled; m/s.
pub const STALL_SPEED_MPS: f32 = 0.05;

/// Counters accumulated over the episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Robot–robot collisions (contact episodes).
    pub collisions_agent_agent: u64,
    /// Robot–map collisions (contact episodes).
    pub collisions_agent_obstacle: u64,
    /// Smallest centre distance of two robots over the run; metres.
    pub min_separation_m: f32,
    /// Deepest robot–map overlap over the run; metres.
    pub max_obstacle_penetration_m: f32,
    /// Agent answers that missed their tick's deadline.
    pub deadline_misses: u64,
    /// Realtime ticks the world skipped after it was stalled for more than a period.
    pub ticks_skipped: u64,
    /// Violations by kind, in [`Violation::ALL`] order.
    pub violations: [u64; Violation::ALL.len()],
    /// Robots that failed during the run.
    pub robots_failed: u32,
    /// Tasks re-opened after their robot failed.
    pub tasks_reopened: u64,
    /// Sum of reported decision times; microseconds.
    pub decision_us_sum: u64,
    /// Number of reported decisions.
    pub decisions: u64,
    /// The longest time one busy robot (driving to a pickup or carrying) moved slower than
    /// [`STALL_SPEED_MPS`] without a break; seconds.
    pub max_stall_s: f64,
    /// Robot-seconds busy robots spent slower than [`STALL_SPEED_MPS`], summed over robots.
    pub stalled_robot_s: f64,
    /// Pauses robots started on their own (`[delays]`).
    pub pauses: u64,
    /// Robot-seconds robots stood paused (`[delays]`).
    pub paused_robot_s: f64,
}

impl Default for Metrics {
    fn default() -> Self {
        Self {
            collisions_agent_agent: 0,
            collisions_agent_obstacle: 0,
            min_separation_m: f32::INFINITY,
            max_obstacle_penetration_m: 0.0,
            deadline_misses: 0,
            ticks_skipped: 0,
            violations: [0; Violation::ALL.len()],
            robots_failed: 0,
            tasks_reopened: 0,
            decision_us_sum: 0,
            decisions: 0,
            max_stall_s: 0.0,
            stalled_robot_s: 0.0,
            pauses: 0,
            paused_robot_s: 0.0,
        }
    }
}

impl Metrics {
    /// Records one violation.
    pub fn violation(&mut self, v: Violation) {
        self.violations[v as usize] += 1;
    }

    /// Total violations of every kind.
    pub fn violations_total(&self) -> u64 {
        self.violations.iter().sum()
    }
}

/// The task-level figures of an episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskFigures {
    /// Time of the last delivery, when every task was delivered; seconds.
    pub makespan_s: Option<f64>,
    /// Total travel delay: sum over picked-up tasks of (pickup − claim); seconds.
    pub ttd_s: f64,
    /// Total pickup delay: sum over picked-up tasks of (pickup − the order's release time,
    /// `TaskSpec::release_s`: 0 for generated tasks, the listed time for a task file); seconds.
    /// Unlike TTD it includes the time a task waited unclaimed, in the window and before it,
    /// so a policy cannot lower it by deferring its claims. (Measured from a task's entry into
    /// the window it could: the window admits a task when another is booked, so deferring
    /// claims also defers entries.)
    pub pickup_delay_s: f64,
    /// Delivered tasks per minute of simulated time.
    pub throughput_per_min: f64,
    /// Delivered tasks.
    pub delivered: usize,
    /// Tasks neither delivered nor accounted for as open/booked/carried at the end: must be 0.
    pub lost: usize,
    /// Tasks not delivered but still in the book (open, booked or carried) at the end.
    pub undelivered: usize,
}

impl TaskFigures {
    /// Figures of `book` at simulated time `now_s`.
    pub fn of(book: &TaskBook, now_s: f64) -> Self {
        let mut ttd = 0.0;
        let mut pickup_delay = 0.0;
        let mut last_delivery: f64 = 0.0;
        let mut undelivered = 0;
        let mut lost = 0;
        for r in book.records() {
            if let (Some(c), Some(p)) = (r.claim_s, r.pickup_s) {
                ttd += p - c;
            }
            if let Some(p) = r.pickup_s {
                pickup_delay += p - r.spec.release_s;
            }
            match r.phase {
                TaskPhase::Delivered => {
                    last_delivery = last_delivery.max(r.delivery_s.unwrap_or(0.0));
                }
                TaskPhase::Booked | TaskPhase::Carried if r.robot.is_none() => lost += 1,
                _ => undelivered += 1,
            }
        }
        let delivered = book.delivered();
        let span = if book.all_delivered() {
            last_delivery
        } else {
            now_s
        };
        Self {
            makespan_s: book.all_delivered().then_some(last_delivery),
            ttd_s: ttd,
            pickup_delay_s: pickup_delay,
            throughput_per_min: if span > 0.0 {
                delivered as f64 / (span / 60.0)
            } else {
                0.0
            },
            delivered,
            lost,
            undelivered,
        }
    }
}
