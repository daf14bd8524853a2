//! [`FieldCache`]: the goal fields of the robots of one process, shared by goal cell.
//!
//! A robot's [`CellField`] is map-sized, and in a crowd goals change often: every claim a robot
//! makes gives it a goal, every claim it loses takes it away, and on a large map building a field
//! costs far more than the rest of a tick. The field of a goal is the same whoever asks (its
//! distances are exact), so the brains of a process share one per goal cell while any of them
//! holds it: one robot per process in `dcmrta run`, the whole fleet in `dcmrta sim`. A field
//! lives as long as a robot holds it and not longer.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard, Weak};

use super::graph::{CellField, CellGraph};

/// A goal field that robots of one process share and extend as they ask it.
pub type SharedCellField = Arc<Mutex<CellField>>;

/// The fields of the goals robots of one process hold (see the module docs).
#[derive(Debug, Default)]
pub struct FieldCache {
    inner: Mutex<Entries>,
}

#[derive(Debug, Default)]
struct Entries {
    by_goal: HashMap<u32, Weak<Mutex<CellField>>>,
    /// Entries beyond which the ones no robot holds any more are dropped.
    sweep_at: usize,
}

impl FieldCache {
    /// The field of `goal`: the one a robot of this process holds, or a new one searched
    /// toward `from` (the asking robot's cell).
    pub fn field(&self, graph: &CellGraph, goal: u32, from: u32) -> SharedCellField {
        let mut e = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(f) = e.by_goal.get(&goal).and_then(Weak::upgrade) {
            return f;
        }
        let f = Arc::new(Mutex::new(CellField::toward(graph, goal, from)));
        e.by_goal.insert(goal, Arc::downgrade(&f));
        if e.by_goal.len() > e.sweep_at {
            e.by_goal.retain(|_, w| w.strong_count() > 0);
            e.sweep_at = 2 * e.by_goal.len().max(32);
        }
        f
    }

    /// Goal fields some robot of this process holds.
    pub fn live(&self) -> usize {
        let e = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        e.by_goal.values().filter(|w| w.strong_count() > 0).count()
    }
}

/// The field behind a [`SharedCellField`] (a poisoned lock still holds a consistent field: a
/// search step settles one cell at a time).
pub fn lock(field: &SharedCellField) -> MutexGuard<'_, CellField> {
    field.lock().unwrap_or_else(|p| p.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::map::GridMap;

    #[test]
    fn robots_with_one_goal_share_its_field_until_none_holds_it() {
        let g = CellGraph::new(&GridMap::from_rows(&["....", "....", "...."], 0.5).unwrap());
        let cache = FieldCache::default();
        let a = cache.field(&g, 5, 0);
        let b = cache.field(&g, 5, 11);
        assert!(Arc::ptr_eq(&a, &b), "one field per goal");
        let d = lock(&a).distance(&g, 11);
        assert_eq!(d, CellField::new(&g, 5).distance(&g, 11));
        let other = cache.field(&g, 6, 0);
        assert!(!Arc::ptr_eq(&a, &other));
        assert_eq!(cache.live(), 2);
        drop((a, b));
        assert_eq!(cache.live(), 1, "a field lives only while a robot holds it");
        let again = cache.field(&g, 5, 0);
        assert_eq!(lock(&again).distance(&g, 5), 0);
    }
}
