//! The map service of a `dcmrta run`: the complete distance field of every task origin the
//! robots may ask about, searched once by the world and written into the run's folder
//! (`scenario::planning::shared`), where every agent process maps it read-only.
//!
//! Without it each agent process searched the field of each open task's origin itself: with
//! a policy that reads every task's path distance (`attention`, 64 tasks), 100 processes
//! searched every field 100 times, most of their CPU. The fields are map knowledge, not
//! decisions: a robot reads its own distance from them, and decides for itself.
//!
//! The world knows the whole task stream up front ([`crate::tasks::TaskBook`]), so a thread
//! writes the fields of the open tasks and of the next pending ones off the tick path, before
//! those are released; the first window is written before the first tick. A field nobody may
//! ask for any more (its task left the window and none ahead starts there) is removed. Where a
//! file is missing (a slow service, a re-opened task), an agent searches that field itself: the
//! numbers are the same to the bit, so a run's results never depend on the service's timing.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use scenario::planning::{PlanningGrid, shared};

/// The most memory the fields of one run may take in the run's folder (tmpfs); past it the
/// service does not start and agents search their own fields, as before.
pub const FIELD_BUDGET_BYTES: usize = 256 << 20;

/// How many tasks past the open window the service writes the fields of: one for every robot
/// (at the start every robot looks for a task at once, and a fleet larger than the window books
/// a window a tick), at least a window, and no more than [`FIELD_BUDGET_BYTES`] holds beside the
/// window's own (`cells`: the map's cells, 4 bytes each in a field).
pub fn fields_ahead(window: usize, robots: usize, cells: usize) -> usize {
    let fit = FIELD_BUDGET_BYTES / cells.saturating_mul(4).max(1);
    robots.min(fit.saturating_sub(window)).max(window)
}

/// How long a field stays on disk after no open or upcoming task needs it any more: a robot
/// deciding beside the tick (realtime) reads a snapshot a few ticks old, whose tasks may have
/// been booked meanwhile; without its file it would search the field itself.
pub const LINGER: Duration = Duration::from_secs(5);

/// Origin as `f32` bits: the key of its file.
type Key = (u32, u32);

fn key(o: [f32; 2]) -> Key {
    (o[0].to_bits(), o[1].to_bits())
}

/// The running service: a thread that writes the fields it is asked to keep.
#[derive(Debug)]
pub struct FieldService {
    tx: Option<Sender<Vec<[f32; 2]>>>,
    thread: Option<JoinHandle<()>>,
    last: Vec<[f32; 2]>,
    /// Set when the run ends: the thread stops between two fields.
    quit: Arc<AtomicBool>,
}

impl FieldService {
    /// Starts the service for `grid` in `dir` when `keep` fields (the window and as many ahead)
    /// fit [`FIELD_BUDGET_BYTES`]; writes the fields of `first` (the first window and those
    /// ahead, in that order) before returning, so that the first tick finds them. `None`
    /// (logged) where they do not fit or the folder cannot be made.
    pub fn start(
        dir: PathBuf,
        grid: PlanningGrid,
        keep: usize,
        first: Vec<[f32; 2]>,
    ) -> Option<Self> {
        Self::start_lingering(dir, grid, keep, first, LINGER)
    }

    /// [`FieldService::start`] with fields no task needs kept for `linger`.
    fn start_lingering(
        dir: PathBuf,
        grid: PlanningGrid,
        keep: usize,
        first: Vec<[f32; 2]>,
        linger: Duration,
    ) -> Option<Self> {
        let bytes = keep
            .saturating_mul(grid.width() * grid.height())
            .saturating_mul(4);
        if bytes > FIELD_BUDGET_BYTES {
            tracing::info!(
                fields = keep,
                mib = bytes >> 20,
                budget_mib = FIELD_BUDGET_BYTES >> 20,
                "origin fields not shared: the map is too large; agents search their own"
            );
            return None;
        }
        if let Err(e) = std::fs::create_dir_all(&dir) {
            tracing::warn!(dir = %dir.display(), error = %e, "origin fields not shared");
            return None;
        }
        let mut writer = Writer {
            max_files: FIELD_BUDGET_BYTES / (grid.width() * grid.height() * 4).max(1),
            dir,
            grid,
            written: BTreeMap::new(),
            unwanted: BTreeMap::new(),
            linger,
        };
        writer.keep(&first, &mut || false);
        let (tx, rx) = channel();
        let quit = Arc::new(AtomicBool::new(false));
        let q = Arc::clone(&quit);
        let thread = std::thread::Builder::new()
            .name("fields".into())
            .spawn(move || writer.serve(rx, &q))
            .ok()?;
        Some(Self {
            tx: Some(tx),
            thread: Some(thread),
            last: first,
            quit,
        })
    }

    /// Asks for the fields of `origins` (in the order to write them: open tasks first) and
    /// for no others; returns at once.
    pub fn want(&mut self, origins: Vec<[f32; 2]>) {
        if origins == self.last {
            return;
        }
        self.last.clone_from(&origins);
        if let Some(tx) = &self.tx {
            let _ = tx.send(origins);
        }
    }
}

impl FieldService {
    /// Stops the thread (at once if `quit`, else once it served what was asked) and waits.
    fn close(&mut self, quit: bool) {
        self.quit.store(quit, Ordering::Relaxed);
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for FieldService {
    fn drop(&mut self) {
        self.close(true);
    }
}

/// The service thread's state: which fields are on disk.
struct Writer {
    dir: PathBuf,
    grid: PlanningGrid,
    written: BTreeMap<Key, PathBuf>,
    /// Fields on disk that no task needs any more, and since when ([`LINGER`]).
    unwanted: BTreeMap<Key, Instant>,
    /// How long a field no task needs stays ([`LINGER`]).
    linger: Duration,
    /// The most files the budget holds.
    max_files: usize,
}

impl Writer {
    /// Serves requests until the sender is dropped; always works on the newest one.
    fn serve(mut self, rx: Receiver<Vec<[f32; 2]>>, quit: &AtomicBool) {
        let mut pending: Option<Vec<[f32; 2]>> = None;
        loop {
            let want = match pending.take() {
                Some(w) => w,
                None => match rx.recv() {
                    Ok(w) => w,
                    Err(_) => return,
                },
            };
            // Newer requests replace this one between two fields.
            let newer = |pending: &mut Option<Vec<[f32; 2]>>| loop {
                if quit.load(Ordering::Relaxed) {
                    return true;
                }
                match rx.try_recv() {
                    Ok(w) => *pending = Some(w),
                    Err(TryRecvError::Empty | TryRecvError::Disconnected) => {
                        return pending.is_some();
                    }
                }
            };
            let mut stop = || newer(&mut pending);
            self.keep(&want, &mut stop);
        }
    }

    /// Removes the fields not in `want` after `linger` (sooner where the budget is full), then
    /// writes the missing ones in order, stopping early when `stop` says a newer request came.
    fn keep(&mut self, want: &[[f32; 2]], stop: &mut dyn FnMut() -> bool) {
        let wanted: BTreeSet<Key> = want.iter().map(|&o| key(o)).collect();
        let now = Instant::now();
        for k in self.written.keys() {
            if wanted.contains(k) {
                self.unwanted.remove(k);
            } else {
                self.unwanted.entry(*k).or_insert(now);
            }
        }
        // Oldest first: past their time, or while the budget could not take the wanted ones.
        let mut old: Vec<(Instant, Key)> = self.unwanted.iter().map(|(k, t)| (*t, *k)).collect();
        old.sort_unstable();
        let room = self.max_files.saturating_sub(wanted.len());
        let mut lingering = old.len();
        for (since, k) in old {
            if now.duration_since(since) < self.linger && lingering <= room {
                break;
            }
            if let Some(path) = self.written.remove(&k) {
                let _ = std::fs::remove_file(path);
            }
            self.unwanted.remove(&k);
            lingering -= 1;
        }
        for &o in want {
            if self.written.contains_key(&key(o)) {
                continue;
            }
            if stop() {
                return;
            }
            match shared::write(&self.dir, &self.grid, o) {
                Ok(Some(path)) => {
                    self.written.insert(key(o), path);
                }
                Ok(None) => {}
                Err(e) => {
                    tracing::warn!(dir = %self.dir.display(), error = %e, "writing an origin field");
                    return;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::map::GridMap;
    use scenario::planning::shared::MappedField;

    #[test]
    fn the_service_writes_what_is_wanted_and_removes_what_is_not() {
        let map = GridMap::from_rows(&["........", "..@@@@..", "........"], 0.5).unwrap();
        let grid = PlanningGrid::new(&map, 0.2);
        let dir = std::env::temp_dir().join(format!("dcmrta-field-service-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (a, b, c) = ([0.25, 0.25], [3.75, 1.25], [1.25, 0.75]);
        let linger = Duration::from_millis(300);
        let mut s = FieldService::start_lingering(dir.clone(), grid.clone(), 4, vec![a, b], linger)
            .unwrap();
        // The first ones are there when `start` returns.
        assert!(MappedField::open(&dir, &grid, a).unwrap().is_some());
        assert!(MappedField::open(&dir, &grid, b).unwrap().is_some());
        s.want(vec![b, c]);
        // `a` is no longer wanted, but a robot deciding on an older snapshot may still ask.
        let asked = Instant::now();
        std::thread::sleep(Duration::from_millis(100));
        let young = asked.elapsed() < linger;
        let still_there = MappedField::open(&dir, &grid, a).unwrap().is_some();
        assert!(still_there || !young, "a field lingers");
        std::thread::sleep(linger);
        s.want(vec![c, b]); // any request after the linger removes it
        s.close(false); // joins the thread once it served the request
        assert!(
            MappedField::open(&dir, &grid, a).unwrap().is_none(),
            "removed"
        );
        assert!(MappedField::open(&dir, &grid, b).unwrap().is_some());
        assert!(
            MappedField::open(&dir, &grid, c).unwrap().is_some(),
            "written"
        );
        // A map whose fields would not fit the budget: no service.
        assert!(FieldService::start(dir.clone(), grid, usize::MAX / 8, vec![]).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_service_reaches_a_task_per_robot_ahead_within_the_budget() {
        // The warehouse map (161 x 63 cells), 1000 robots: a field each, 41 MiB in all.
        assert_eq!(fields_ahead(64, 1000, 161 * 63), 1000);
        // Fewer robots than the window: still a window ahead.
        assert_eq!(fields_ahead(64, 10, 161 * 63), 64);
        // A map of 70 000 cells holds 958 fields in the budget: 894 past the window.
        let fit = FIELD_BUDGET_BYTES / (70_000 * 4);
        assert_eq!(fields_ahead(64, 5000, 70_000), fit - 64);
        assert!((64 + fields_ahead(64, 5000, 70_000)) * 70_000 * 4 <= FIELD_BUDGET_BYTES);
        // A map too large for two windows: the window, and `start` declines.
        assert_eq!(fields_ahead(64, 5000, 3_440_000), 64);
    }
}
