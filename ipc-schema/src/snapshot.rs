//! The world's broadcast for one tick: its fixed part ([`SnapshotHeader`], with the grid index
//! of bodies, [`GridIndex`]) carried as the iceoryx2 user header of a sample whose payload is one
//! [`Body`] per robot, and how readers see both ([`WorldSnapshot`], or a
//! [`SnapshotBuffer`] in `sim` and tests).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{Body, MAX_GRID_CELLS, MAX_OPEN_TASKS, TaskEntry};

/// A uniform grid over the bodies: the bodies in cell `c` are a list that starts at
/// `cell_head[c]` and goes on through [`Body::next_in_cell`], robot ids ascending. Links are
/// robot id + 1, so 0 ends a list and all-zero bytes are an empty index. Cells are `cell_size`
/// wide and cover the map from `origin`.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("dcmrta::GridIndex::v6")]
pub struct GridIndex {
    /// Lower corner of cell (0, 0); metres, world frame.
    pub origin: [f32; 2],
    /// Cell edge; metres, > 0.
    pub cell_size: f32,
    /// Number of columns, >= 1.
    pub cols: u32,
    /// Number of rows, >= 1; `cols * rows <= MAX_GRID_CELLS`.
    pub rows: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The lowest robot id in each cell, + 1; 0 for an empty cell. `cols * rows` of them used.
    pub cell_head: [u32; MAX_GRID_CELLS],
}

/// The fixed part of the world's broadcast for one tick (service
/// [`crate::service::SNAPSHOT`]), carried as the iceoryx2 user header of a sample whose payload
/// is the slice of bodies, one per robot of the run. Read both through [`WorldSnapshot`].
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("dcmrta::SnapshotHeader::v6")]
pub struct SnapshotHeader {
    /// Must equal [`crate::SCHEMA_VERSION`].
    pub schema_version: u32,
    /// [`crate::EpisodeState`].
    pub episode: u8,
    /// Reserved, zero.
    pub reserved: [u8; 3],
    /// Tick number k; agents answer with `AgentState::tick == k`.
    pub tick: u64,
    /// Simulated time at this tick; seconds (`tick * dt`).
    pub time_s: f64,
    /// Tick length; seconds.
    pub dt: f32,
    /// Number of used bodies of the payload (max robot id + 1).
    pub n_bodies: u32,
    /// Number of used entries of `tasks`.
    pub n_tasks: u32,
    /// Process id of the world (agents watch it, so they leave the moment it dies).
    pub world_pid: u32,
    /// The digest of the world's scenario; an agent whose own differs leaves with an error
    /// naming both.
    pub scenario_digest: u64,
    /// The open tasks, ascending by id.
    pub tasks: [TaskEntry; MAX_OPEN_TASKS],
    /// Spatial index of the active bodies.
    pub grid: GridIndex,
}

impl Default for SnapshotHeader {
    /// All zero (iceoryx2 writes it into every loaned sample; the world then fills it).
    fn default() -> Self {
        // SAFETY: every field is an integer, float or array of them (or of such structs), for
        // which all-zero bytes are a valid value.
        unsafe { std::mem::zeroed() }
    }
}

impl SnapshotHeader {
    /// A zeroed header on the heap (it is ~18 KiB).
    pub fn boxed() -> Box<Self> {
        // SAFETY: as in `default`: all-zero bytes are a valid header.
        unsafe { Box::<Self>::new_zeroed().assume_init() }
    }
}

/// One tick's snapshot as a reader sees it: the [`SnapshotHeader`] (its fields through `Deref`)
/// and the bodies, indexed by robot id. It borrows an iceoryx2 sample in the processes, a
/// [`SnapshotBuffer`] in `sim` and in tests.
#[derive(Clone, Copy, Debug)]
pub struct WorldSnapshot<'a> {
    header: &'a SnapshotHeader,
    bodies: &'a [Body],
}

impl<'a> WorldSnapshot<'a> {
    /// The snapshot made of `header` and the payload `bodies`.
    pub fn new(header: &'a SnapshotHeader, bodies: &'a [Body]) -> Self {
        Self { header, bodies }
    }

    /// The header.
    pub fn header(&self) -> &'a SnapshotHeader {
        self.header
    }

    /// The used bodies (`n_bodies` of them, at most the payload's length).
    pub fn bodies(&self) -> &'a [Body] {
        &self.bodies[..(self.header.n_bodies as usize).min(self.bodies.len())]
    }

    /// The used open tasks.
    pub fn tasks(&self) -> &'a [TaskEntry] {
        &self.header.tasks[..(self.header.n_tasks as usize).min(MAX_OPEN_TASKS)]
    }

    /// Calls `f` with the id of every body in grid cells overlapping the disc `(center, r)`,
    /// cell by cell, ids ascending within a cell; bodies outside the disc may be included, the
    /// caller filters by distance. Hostile links end the walk, never index out of bounds.
    pub fn for_each_near(&self, center: [f32; 2], r: f32, mut f: impl FnMut(u32)) {
        self.index_cells_near(center, r, |cell| self.for_each_in_index_cell(cell, &mut f));
    }

    /// Calls `f` with every cell of the grid index (row-major) overlapping the square of
    /// half-side `r` around `center`; nothing for an empty or malformed index.
    pub fn index_cells_near(&self, center: [f32; 2], r: f32, mut f: impl FnMut(usize)) {
        let g = &self.header.grid;
        if g.cols == 0 || g.rows == 0 || g.cell_size.is_nan() || g.cell_size <= 0.0 {
            return;
        }
        let cell = |v: f32, o: f32, n: u32| -> u32 {
            let c = ((v - o) / g.cell_size).floor();
            if c.is_nan() || c < 0.0 {
                0
            } else {
                (c as u32).min(n - 1)
            }
        };
        let (c0, c1) = (
            cell(center[0] - r, g.origin[0], g.cols),
            cell(center[0] + r, g.origin[0], g.cols),
        );
        let (r0, r1) = (
            cell(center[1] - r, g.origin[1], g.rows),
            cell(center[1] + r, g.origin[1], g.rows),
        );
        for row in r0..=r1 {
            for col in c0..=c1 {
                f((row as usize) * (g.cols as usize) + col as usize);
            }
        }
    }

    /// Calls `f` with the id of every body in cell `cell` of the grid index, ascending.
    /// Hostile links end the walk, never index out of bounds.
    pub fn for_each_in_index_cell(&self, cell: usize, mut f: impl FnMut(u32)) {
        let Some(&head) = self.header.grid.cell_head.get(cell) else {
            return;
        };
        let bodies = self.bodies();
        // A list holds each body at most once; a longer walk is a hostile cycle.
        let mut link = head;
        for _ in 0..bodies.len() {
            let Some(body) = (link as usize).checked_sub(1).and_then(|i| bodies.get(i)) else {
                break;
            };
            f(link - 1);
            link = body.next_in_cell;
        }
    }

    /// The number of cells of the grid index (`cols × rows`, at most its capacity).
    pub fn index_cell_count(&self) -> usize {
        let g = &self.header.grid;
        ((g.cols as usize) * (g.rows as usize)).min(g.cell_head.len())
    }
}

impl std::ops::Deref for WorldSnapshot<'_> {
    type Target = SnapshotHeader;

    fn deref(&self) -> &SnapshotHeader {
        self.header
    }
}

/// A snapshot owned on the heap: what `sim` and tests fill and read in place of a sample.
#[derive(Clone, Debug)]
pub struct SnapshotBuffer {
    /// The header.
    pub header: Box<SnapshotHeader>,
    /// One body per robot, indexed by id.
    pub bodies: Vec<Body>,
}

impl SnapshotBuffer {
    /// A zeroed snapshot with room for `robots` bodies.
    pub fn new(robots: usize) -> Self {
        Self {
            header: SnapshotHeader::boxed(),
            bodies: vec![Body::ZERO; robots],
        }
    }

    /// The snapshot as readers see it.
    pub fn view(&self) -> WorldSnapshot<'_> {
        WorldSnapshot::new(&self.header, &self.bodies)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_query_visits_only_overlapping_cells_and_survives_garbage() {
        let mut s = SnapshotBuffer::new(8);
        s.header.n_bodies = 8;
        let g = &mut s.header.grid;
        g.origin = [0.0, 0.0];
        g.cell_size = 1.0;
        g.cols = 3;
        g.rows = 1;
        // cell 0: robots 4 and 6, cell 1: none, cell 2: robot 7
        g.cell_head[..3].copy_from_slice(&[5, 0, 8]);
        s.bodies[4].next_in_cell = 7;
        let mut seen = Vec::new();
        s.view().for_each_near([0.5, 0.5], 0.4, |id| seen.push(id));
        assert_eq!(seen, vec![4, 6]);
        seen.clear();
        s.view().for_each_near([1.5, 0.5], 1.0, |id| seen.push(id));
        assert_eq!(seen, vec![4, 6, 7]);
        seen.clear();
        s.view()
            .for_each_near([f32::NAN, 0.5], 1.0, |id| seen.push(id));
        assert!(seen.len() <= 3);
        // A cycle (4 → 6 → 4 …) is walked at most once per body; a link past the bodies ends it.
        s.bodies[6].next_in_cell = 5;
        s.header.grid.cell_head[2] = 9;
        seen.clear();
        s.view().for_each_near([0.5, 0.5], 5.0, |id| seen.push(id));
        assert_eq!(seen.len(), 8);
        // n_bodies beyond the payload is clipped.
        s.header.n_bodies = u32::MAX;
        assert_eq!(s.view().bodies().len(), 8);
    }
}
