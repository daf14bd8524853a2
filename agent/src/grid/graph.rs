//! The map as the grid protocol sees it: free cells joined to their four side neighbours
//! ([`CellGraph`]), the moves between them ([`Move`]), breadth-first distance fields over it
//! ([`CellField`]) and the dead-end test of the pull rule.

use std::collections::VecDeque;

use ipc_schema::NO_CELL;
use scenario::map::GridMap;

/// One move of the grid protocol: stay, or one cell along an axis. The numbering is the wire
/// format of [`ipc_schema::AgentState::moves`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Move {
    /// Stay in the cell.
    Stay = 0,
    /// One cell toward +x (next column).
    PlusX = 1,
    /// One cell toward +y (next row).
    PlusY = 2,
    /// One cell toward −x.
    MinusX = 3,
    /// One cell toward −y.
    MinusY = 4,
}

impl Move {
    /// Every move, in wire order.
    pub const ALL: [Move; 5] = [
        Move::Stay,
        Move::PlusX,
        Move::PlusY,
        Move::MinusX,
        Move::MinusY,
    ];

    /// The move with wire number `v`, if any.
    pub fn from_u8(v: u8) -> Option<Move> {
        Move::ALL.get(v as usize).copied()
    }

    fn offset(self) -> (isize, isize) {
        match self {
            Move::Stay => (0, 0),
            Move::PlusX => (1, 0),
            Move::PlusY => (0, 1),
            Move::MinusX => (-1, 0),
            Move::MinusY => (0, -1),
        }
    }
}

/// A preference over the five moves, best first, packed 3 bits a move (wire format).
pub fn pack_moves(order: &[Move]) -> u16 {
    order
        .iter()
        .take(5)
        .enumerate()
        .fold(0u16, |acc, (k, m)| acc | ((*m as u16) << (3 * k)))
}

/// Unpacks [`pack_moves`]: unknown or repeated entries are dropped and the moves missing from
/// the list are appended in wire order, so any 16 bits give a full preference.
pub fn unpack_moves(bits: u16) -> [Move; 5] {
    let mut out = [Move::Stay; 5];
    let mut seen = [false; 5];
    let mut n = 0;
    for k in 0..5 {
        if let Some(m) = Move::from_u8(((bits >> (3 * k)) & 0b111) as u8)
            && !seen[m as usize]
        {
            seen[m as usize] = true;
            out[n] = m;
            n += 1;
        }
    }
    for m in Move::ALL {
        if !seen[m as usize] {
            out[n] = m;
            n += 1;
        }
    }
    out
}

/// The free cells of a map and their side neighbours. Cells are row-major indices
/// (`row * width + col`), the numbering of [`ipc_schema::AgentState::hold_cell`].
#[derive(Clone, Debug, PartialEq)]
pub struct CellGraph {
    width: usize,
    height: usize,
    cell_size: f32,
    free: Vec<bool>,
    /// Distance (in moves) to the nearest parking cell, [`u32::MAX`] where none is reachable.
    parking: Vec<u32>,
}

impl CellGraph {
    /// The graph of `map`'s free cells.
    pub fn new(map: &GridMap) -> Self {
        let (width, height) = (map.width, map.height);
        let free = (0..height)
            .flat_map(|r| (0..width).map(move |c| (c, r)))
            .map(|cell| map.is_free(cell))
            .collect();
        let mut g = Self {
            width,
            height,
            cell_size: map.cell_size,
            free,
            parking: Vec::new(),
        };
        let parking: Vec<u32> = (0..g.free.len() as u32)
            .filter(|&c| g.is_parking(c))
            .collect();
        g.parking = g.bfs(&parking);
        g
    }

    /// Number of cells (free or not).
    pub fn len(&self) -> usize {
        self.free.len()
    }

    /// True for a map without cells.
    pub fn is_empty(&self) -> bool {
        self.free.is_empty()
    }

    /// Edge of a cell; metres.
    pub fn cell_size(&self) -> f32 {
        self.cell_size
    }

    /// Whether `cell` is a free cell of the map.
    pub fn is_free(&self, cell: u32) -> bool {
        self.free.get(cell as usize).copied().unwrap_or(false)
    }

    /// The cell containing `p` (metres), if it is a free cell.
    pub fn cell_at(&self, p: glam::Vec2) -> Option<u32> {
        let (c, r) = scenario::map::cell_of(self.cell_size, self.width, self.height, p)?;
        let cell = (r * self.width + c) as u32;
        self.is_free(cell).then_some(cell)
    }

    /// The centre of `cell`; metres.
    pub fn center(&self, cell: u32) -> glam::Vec2 {
        let i = cell as usize;
        scenario::map::cell_center(self.cell_size, (i % self.width, i / self.width))
    }

    /// Where `m` leads from `cell`: the free cell, or `None` into a wall or off the map.
    pub fn step(&self, cell: u32, m: Move) -> Option<u32> {
        let i = cell as usize;
        if !self.is_free(cell) {
            return None;
        }
        let (dc, dr) = m.offset();
        let c = (i % self.width).checked_add_signed(dc)?;
        let r = (i / self.width).checked_add_signed(dr)?;
        if c >= self.width || r >= self.height {
            return None;
        }
        let next = (r * self.width + c) as u32;
        self.is_free(next).then_some(next)
    }

    /// The free side neighbours of `cell`.
    pub fn neighbours(&self, cell: u32) -> impl Iterator<Item = u32> + '_ {
        Move::ALL[1..].iter().filter_map(move |&m| self.step(cell, m))
    }

    /// The cells (free or not, on the map) at most two moves from `cell`, `cell` excluded.
    pub fn within_two(&self, cell: u32) -> impl Iterator<Item = u32> + '_ {
        const RING: [(isize, isize); 12] = [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (2, 0),
            (-2, 0),
            (0, 2),
            (0, -2),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ];
        let i = cell as usize;
        let (c, r) = (i % self.width.max(1), i / self.width.max(1));
        RING.iter().filter_map(move |&(dc, dr)| {
            let c = c.checked_add_signed(dc)?;
            let r = r.checked_add_signed(dr)?;
            (c < self.width && r < self.height).then_some((r * self.width + c) as u32)
        })
    }

    /// A parking cell: a free cell with at least three free side neighbours, where an idle
    /// robot can be passed (not a corridor, not a dead end).
    pub fn is_parking(&self, cell: u32) -> bool {
        self.is_free(cell) && self.neighbours(cell).count() >= 3
    }

    /// Moves from `cell` to the nearest parking cell; [`u32::MAX`] where none is reachable.
    pub fn parking_distance(&self, cell: u32) -> u32 {
        self.parking.get(cell as usize).copied().unwrap_or(u32::MAX)
    }

    /// Whether the corridor entered by stepping from `from` into `into` ends blind: walking on
    /// through cells with a single way forward reaches a cell with none, within `limit` cells.
    /// A robot in `into` pushed away from `from` could then never step aside.
    pub fn is_dead_end(&self, from: u32, into: u32, limit: usize) -> bool {
        let (mut prev, mut cur) = (from, into);
        for _ in 0..limit {
            let mut ahead = self.neighbours(cur).filter(|&n| n != prev);
            match (ahead.next(), ahead.next()) {
                (None, _) => return true,
                (Some(n), None) => (prev, cur) = (cur, n),
                (Some(_), Some(_)) => return false,
            }
        }
        false
    }

    /// Breadth-first distances (in moves) from the nearest of `sources`; [`u32::MAX`] where
    /// unreachable.
    fn bfs(&self, sources: &[u32]) -> Vec<u32> {
        let mut dist = vec![u32::MAX; self.free.len()];
        let mut queue = VecDeque::new();
        for &s in sources {
            if self.is_free(s) && dist[s as usize] == u32::MAX {
                dist[s as usize] = 0;
                queue.push_back(s);
            }
        }
        while let Some(c) = queue.pop_front() {
            let d = dist[c as usize] + 1;
            for n in self.neighbours(c) {
                if dist[n as usize] == u32::MAX {
                    dist[n as usize] = d;
                    queue.push_back(n);
                }
            }
        }
        dist
    }
}

/// Moves from every cell to one goal cell over a [`CellGraph`].
#[derive(Clone, Debug, PartialEq)]
pub struct CellField {
    goal: u32,
    dist: Vec<u32>,
}

impl CellField {
    /// The field of `goal` ([`NO_CELL`] or a wall: every cell unreachable).
    pub fn new(graph: &CellGraph, goal: u32) -> Self {
        let dist = if graph.is_free(goal) {
            graph.bfs(&[goal])
        } else {
            vec![u32::MAX; graph.len()]
        };
        Self { goal, dist }
    }

    /// The goal cell.
    pub fn goal(&self) -> u32 {
        self.goal
    }

    /// Moves from `cell` to the goal; [`u32::MAX`] where unreachable.
    pub fn distance(&self, cell: u32) -> u32 {
        if cell == NO_CELL {
            return u32::MAX;
        }
        self.dist.get(cell as usize).copied().unwrap_or(u32::MAX)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(rows: &[&str]) -> CellGraph {
        CellGraph::new(&GridMap::from_rows(rows, 0.5).unwrap())
    }

    #[test]
    fn moves_pack_and_unpack_and_any_bits_give_a_full_preference() {
        let order = [
            Move::MinusY,
            Move::Stay,
            Move::PlusX,
            Move::MinusX,
            Move::PlusY,
        ];
        assert_eq!(unpack_moves(pack_moves(&order)), order);
        for bits in [0u16, u16::MAX, 0b111_111_111_111_001] {
            let mut got = unpack_moves(bits).to_vec();
            got.sort();
            assert_eq!(got, Move::ALL.to_vec(), "bits {bits:#b}");
        }
    }

    #[test]
    fn steps_stop_at_walls_and_the_map_edge() {
        let g = graph(&["..@", "..."]);
        assert_eq!(g.step(0, Move::PlusX), Some(1));
        assert_eq!(g.step(1, Move::PlusX), None, "wall");
        assert_eq!(g.step(0, Move::MinusX), None, "edge");
        assert_eq!(g.step(0, Move::MinusY), None, "edge");
        assert_eq!(g.step(0, Move::PlusY), Some(3));
        assert_eq!(g.step(2, Move::Stay), None, "a wall has no moves");
        assert_eq!(g.cell_at(g.center(4)), Some(4));
    }

    #[test]
    fn dead_ends_and_parking() {
        // A room (left) with a corridor going right to a dead end, and a corridor going down
        // that opens into a second room.
        let g = graph(&[
            "...@@@@", //
            "......@", //
            "...@@@@", //
            "@.@@@@@", //
            "...@@@@", //
            "...@@@@",
        ]);
        let w = 7u32;
        let (mouth, first) = (w + 2, w + 3);
        assert!(g.is_parking(mouth));
        assert!(g.is_dead_end(mouth, first, 64));
        assert!(!g.is_dead_end(first, mouth, 64), "back into the room");
        // The corridor down (col 1, row 3) opens into the lower room: not a dead end.
        assert!(!g.is_dead_end(2 * w + 1, 3 * w + 1, 64));
        assert_eq!(g.parking_distance(w + 5), 3);
        let f = CellField::new(&g, w + 5);
        assert_eq!(f.distance(0), 6);
        assert_eq!(f.distance(NO_CELL), u32::MAX);
    }
}
