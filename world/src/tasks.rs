//! The book of the lifelong task stream: every task's fate.
//!
//! Tasks are drawn once, up front, from the episode's seed ([`scenario::task_stream`]), so the
//! whole stream is reproducible.
//! They enter a visible window of `window` open tasks in id order; a task leaves the window when
//! the claim rule books it to a robot, and the next one is released. A task whose robot fails is
//! **re-opened**: it goes back into the open set (ahead of the window limit) with its original
//! origin, also when the cargo had been picked up — the cargo is considered returned to its shelf,
//! since the failed robot's body may itself be blocking the spot where it stopped.

pub use scenario::TaskSpec;

/// Relative slack when comparing a release time with the tick time `tick × dt`: `dt` is an
/// `f32` (0.7 s is stored as 0.69999999 s), so tick times drift from their decimal value by up
/// to ~6e-8 of themselves.
pub const RELEASE_REL_EPS: f64 = 1e-6;

/// Where a task is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskPhase {
    /// Not yet released into the window.
    Pending,
    /// Released, waiting for a robot.
    Open,
    /// Booked to a robot that drives to the origin.
    Booked,
    /// Picked up, on its way to the destination.
    Carried,
    /// Delivered.
    Delivered,
}

/// Everything that happened to one task; times in seconds of simulated time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskRecord {
    /// The task.
    pub spec: TaskSpec,
    /// Current phase.
    pub phase: TaskPhase,
    /// First release into the window.
    pub release_s: Option<f64>,
    /// Time of the winning claim's tick (the last booking, if re-opened).
    pub claim_s: Option<f64>,
    /// Pickup time.
    pub pickup_s: Option<f64>,
    /// Delivery time.
    pub delivery_s: Option<f64>,
    /// The robot it is booked to / was delivered by.
    pub robot: Option<u32>,
    /// How often it was re-opened after its robot failed.
    pub reopened: u32,
}

/// The book of all tasks of an episode and the open window.
#[derive(Clone, Debug)]
pub struct TaskBook {
    records: Vec<TaskRecord>,
    /// Open task ids, ascending.
    open: Vec<u32>,
    next_release: usize,
    window: usize,
    delivered: usize,
}

impl TaskBook {
    /// A book for `specs` (ids must be `0..len`) with a window of `window` open tasks.
    pub fn new(specs: Vec<TaskSpec>, window: usize) -> Self {
        let records = specs
            .into_iter()
            .map(|spec| TaskRecord {
                spec,
                phase: TaskPhase::Pending,
                release_s: None,
                claim_s: None,
                pickup_s: None,
                delivery_s: None,
                robot: None,
                reopened: 0,
            })
            .collect();
        Self {
            records,
            open: Vec::new(),
            next_release: 0,
            window,
            delivered: 0,
        }
    }

    /// Releases pending tasks, in id order, until the window is full or the next task's
    /// `release_s` is still ahead of `now_s` (beyond a relative [`RELEASE_REL_EPS`]).
    pub fn refill(&mut self, now_s: f64) {
        while self.open.len() < self.window && self.next_release < self.records.len() {
            let rec = &mut self.records[self.next_release];
            if rec.spec.release_s > now_s + now_s.abs() * RELEASE_REL_EPS {
                break;
            }
            rec.phase = TaskPhase::Open;
            rec.release_s = Some(now_s);
            self.open.push(rec.spec.id);
            self.next_release += 1;
        }
        self.open.sort_unstable();
    }

    /// The open task ids, ascending.
    pub fn open(&self) -> &[u32] {
        &self.open
    }

    /// The origins robots may ask about soon: the open tasks' (ascending by id), then those of
    /// the next `ahead` tasks still to be released (in release order), each origin once.
    pub fn origins_ahead(&self, ahead: usize) -> Vec<[f32; 2]> {
        let pending = self.records[self.next_release..]
            .iter()
            .take(ahead)
            .map(|r| r.spec.id);
        let mut seen = std::collections::BTreeSet::new();
        self.open
            .iter()
            .copied()
            .chain(pending)
            .map(|id| <[f32; 2]>::from(self.records[id as usize].spec.origin))
            .filter(|o| seen.insert((o[0].to_bits(), o[1].to_bits())))
            .collect()
    }

    /// The record of task `id`, if it exists.
    pub fn get(&self, id: u32) -> Option<&TaskRecord> {
        self.records.get(id as usize)
    }

    /// All records, by id.
    pub fn records(&self) -> &[TaskRecord] {
        &self.records
    }

    /// Books open task `id` to `robot`, claimed at `claim_s`. Returns false if it is not open.
    pub fn book(&mut self, id: u32, robot: u32, claim_s: f64) -> bool {
        let Ok(pos) = self.open.binary_search(&id) else {
            return false;
        };
        self.open.remove(pos);
        let rec = &mut self.records[id as usize];
        rec.phase = TaskPhase::Booked;
        rec.robot = Some(robot);
        rec.claim_s = Some(claim_s);
        true
    }

    /// Marks booked task `id` picked up.
    pub fn pick_up(&mut self, id: u32, now_s: f64) {
        let rec = &mut self.records[id as usize];
        debug_assert_eq!(rec.phase, TaskPhase::Booked);
        rec.phase = TaskPhase::Carried;
        rec.pickup_s = Some(now_s);
    }

    /// Marks carried task `id` delivered.
    pub fn deliver(&mut self, id: u32, now_s: f64) {
        let rec = &mut self.records[id as usize];
        debug_assert_eq!(rec.phase, TaskPhase::Carried);
        rec.phase = TaskPhase::Delivered;
        rec.delivery_s = Some(now_s);
        self.delivered += 1;
    }

    /// Puts booked or carried task `id` back into the open set (its robot failed or released
    /// it). The original origin stays; times of the failed attempt are cleared.
    pub fn reopen(&mut self, id: u32) {
        let rec = &mut self.records[id as usize];
        if !matches!(rec.phase, TaskPhase::Booked | TaskPhase::Carried) {
            return;
        }
        rec.phase = TaskPhase::Open;
        rec.robot = None;
        rec.claim_s = None;
        rec.pickup_s = None;
        rec.reopened += 1;
        if let Err(pos) = self.open.binary_search(&id) {
            self.open.insert(pos, id);
        }
    }

    /// Number of delivered tasks.
    pub fn delivered(&self) -> usize {
        self.delivered
    }

    /// Total number of tasks.
    pub fn total(&self) -> usize {
        self.records.len()
    }

    /// True when every task is delivered.
    pub fn all_delivered(&self) -> bool {
        self.delivered == self.records.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;
    use scenario::map::GridMap;
    use scenario::task_stream::generate;
    use scenario::{Generator, TasksSection};

    #[test]
    fn window_refills_and_reopened_tasks_are_not_lost() {
        let map = GridMap::empty(8, 8, 1.0);
        let reach = map.largest_component();
        let cfg = TasksSection {
            count: 5,
            window: 2,
            generator: Generator::Uniform,
            ..TasksSection::default()
        };
        let mut book = TaskBook::new(generate(&map, &reach, &cfg, 1), 2);
        book.refill(0.0);
        assert_eq!(book.open(), &[0, 1]);
        assert!(book.book(1, 9, 0.5));
        assert!(!book.book(1, 8, 0.5), "booked twice");
        book.refill(1.0);
        assert_eq!(book.open(), &[0, 2]);
        book.pick_up(1, 2.0);
        book.reopen(1);
        assert_eq!(book.open(), &[0, 1, 2]);
        let r = book.get(1).unwrap();
        assert_eq!(
            (r.phase, r.reopened, r.robot, r.pickup_s),
            (TaskPhase::Open, 1, None, None)
        );
        assert_eq!(r.release_s, Some(0.0));
    }

    #[test]
    fn release_times_hold_tasks_back_in_id_order() {
        let at = |id: u32, release_s: f64| TaskSpec {
            id,
            origin: Vec2::ZERO,
            destination: Vec2::ONE,
            release_s,
        };
        let mut book = TaskBook::new(vec![at(0, 0.0), at(1, 0.7), at(2, 0.7), at(3, 5.0)], 10);
        book.refill(0.0);
        assert_eq!(book.open(), &[0]);
        // Tick 1 of dt = 0.7 s is at 0.69999998 s (dt is an f32): the tasks of 0.7 s are due.
        book.refill(0.7f32 as f64);
        assert_eq!(book.open(), &[0, 1, 2]);
        book.refill(4.9);
        assert_eq!(book.open(), &[0, 1, 2]);
        book.refill(5.0);
        assert_eq!(book.open(), &[0, 1, 2, 3]);
        assert_eq!(book.get(3).unwrap().release_s, Some(5.0));
    }
}
