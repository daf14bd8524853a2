//! The map as the grid protocol sees it: free cells joined to their four side neighbours
//! ([`CellGraph`]), the moves between them ([`Move`]), breadth-first distances to parking cells
//! and its pockets ([`super::pockets`]; the goal fields over it are in [`super::fields`]).

use std::collections::VecDeque;

use scenario::map::GridMap;

use super::pockets::Pockets;

/// One move of the grid protocol: stay, one cell along an axis, or one cell diagonally (only
/// where both cells beside the diagonal are free: no corner cutting). The numbering is the wire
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
    /// Diagonally toward +x, +y.
    PlusXPlusY = 5,
    /// Diagonally toward −x, +y.
    MinusXPlusY = 6,
    /// Diagonally toward −x, −y.
    MinusXMinusY = 7,
    /// Diagonally toward +x, −y.
    PlusXMinusY = 8,
}

/// Number of moves.
pub const MOVES: usize = 9;

/// Cost of a side move in [`super::CellField`] units; a diagonal costs [`DIAGONAL_COST`]. Their ratio
/// is the ratio of the ticks the moves take at 1 m/s on 0.5 m cells of 0.25 s ticks (2 and 3).
pub const SIDE_COST: u32 = 2;
/// Cost of a diagonal move in [`super::CellField`] units.
pub const DIAGONAL_COST: u32 = 3;

impl Move {
    /// Every move, in wire order.
    pub const ALL: [Move; MOVES] = [
        Move::Stay,
        Move::PlusX,
        Move::PlusY,
        Move::MinusX,
        Move::MinusY,
        Move::PlusXPlusY,
        Move::MinusXPlusY,
        Move::MinusXMinusY,
        Move::PlusXMinusY,
    ];

    /// The move with wire number `v`, if any.
    pub fn from_u8(v: u8) -> Option<Move> {
        Move::ALL.get(v as usize).copied()
    }

    /// Whether the move is diagonal.
    pub fn is_diagonal(self) -> bool {
        self as u8 >= 5
    }

    fn offset(self) -> (isize, isize) {
        match self {
            Move::Stay => (0, 0),
            Move::PlusX => (1, 0),
            Move::PlusY => (0, 1),
            Move::MinusX => (-1, 0),
            Move::MinusY => (0, -1),
            Move::PlusXPlusY => (1, 1),
            Move::MinusXPlusY => (-1, 1),
            Move::MinusXMinusY => (-1, -1),
            Move::PlusXMinusY => (1, -1),
        }
    }
}

/// A preference over the moves, best first, packed 4 bits a move (wire format).
pub fn pack_moves(order: &[Move]) -> u64 {
    order
        .iter()
        .take(MOVES)
        .enumerate()
        .fold(0u64, |acc, (k, m)| acc | ((*m as u64) << (4 * k)))
}

/// Unpacks [`pack_moves`]: unknown or repeated entries are dropped and the moves missing from
/// the list are appended in wire order, so any 64 bits give a full preference.
pub fn unpack_moves(bits: u64) -> [Move; MOVES] {
    let mut out = [Move::Stay; MOVES];
    let mut seen = [false; MOVES];
    let mut n = 0;
    for k in 0..MOVES {
        if let Some(m) = Move::from_u8(((bits >> (4 * k)) & 0b1111) as u8)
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
    /// The bridges and the parts they split.
    pockets: Pockets,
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
            pockets: Pockets::default(),
        };
        let parking: Vec<u32> = (0..g.free.len() as u32)
            .filter(|&c| g.is_parking(c))
            .collect();
        g.parking = g.bfs(&parking);
        g.pockets = Pockets::new(&g);
        g
    }

    /// The cheapest possible cost between cells `a` and `b` on an open grid (octile with
    /// [`SIDE_COST`] and [`DIAGONAL_COST`]): a consistent lower bound of the true cost.
    pub fn octile(&self, a: u32, b: u32) -> u32 {
        let w = self.width.max(1) as u32;
        let (dx, dy) = ((a % w).abs_diff(b % w), (a / w).abs_diff(b / w));
        let (lo, hi) = (dx.min(dy), dx.max(dy));
        DIAGONAL_COST * lo + SIDE_COST * (hi - lo)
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
        if !self.is_free(cell) {
            return None;
        }
        let (dc, dr) = m.offset();
        let next = self.offset(cell, dc, dr)?;
        if !self.is_free(next) {
            return None;
        }
        if m.is_diagonal() {
            let [a, b] = self.sides(cell, m)?;
            if !self.is_free(a) || !self.is_free(b) {
                return None;
            }
        }
        Some(next)
    }

    /// The two cells beside diagonal move `m` from `cell` (on the map, free or not); `None` for
    /// a side move or off the map.
    pub fn sides(&self, cell: u32, m: Move) -> Option<[u32; 2]> {
        if !m.is_diagonal() {
            return None;
        }
        let (dc, dr) = m.offset();
        Some([self.offset(cell, dc, 0)?, self.offset(cell, 0, dr)?])
    }

    /// The cell `(dc, dr)` from `cell`, if on the map.
    fn offset(&self, cell: u32, dc: isize, dr: isize) -> Option<u32> {
        let i = cell as usize;
        let c = (i % self.width).checked_add_signed(dc)?;
        let r = (i / self.width).checked_add_signed(dr)?;
        (c < self.width && r < self.height).then_some((r * self.width + c) as u32)
    }

    /// The free side neighbours of `cell`.
    pub fn neighbours(&self, cell: u32) -> impl Iterator<Item = u32> + '_ {
        Move::ALL[1..5]
            .iter()
            .filter_map(move |&m| self.step(cell, m))
    }

    /// The cells (free or not, on the map) at most two moves from `cell`, diagonals included
    /// (Chebyshev distance ≤ 2), `cell` excluded: the robots there may compete with one on
    /// `cell` for a cell in one step.
    pub fn within_two(&self, cell: u32) -> impl Iterator<Item = u32> + '_ {
        (-2isize..=2)
            .flat_map(|dr| (-2isize..=2).map(move |dc| (dc, dr)))
            .filter(|&d| d != (0, 0))
            .filter_map(move |(dc, dr)| self.offset(cell, dc, dr))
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

    /// Whether a step from `from` into `into` enters a dead end: the side move between them is
    /// the only way between their parts of the map, and `into`'s part is the smaller
    /// ([`Pockets::is_pocket`]): a dead-end corridor, a branch of a maze, a room with one door.
    /// A robot pushed there by robots that want in comes out only once they made way. A
    /// diagonal step never enters one.
    pub fn is_dead_end(&self, from: u32, into: u32) -> bool {
        self.neighbours(from).any(|n| n == into) && self.pockets.is_pocket(from, into)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::CellField;

    fn graph(rows: &[&str]) -> CellGraph {
        CellGraph::new(&GridMap::from_rows(rows, 0.5).unwrap())
    }

    #[test]
    fn moves_pack_and_unpack_and_any_bits_give_a_full_preference() {
        let mut order = Move::ALL;
        order.reverse();
        order.swap(2, 6);
        assert_eq!(unpack_moves(pack_moves(&order)), order);
        for bits in [0u64, u64::MAX, 0x1111_2222_3333_9999] {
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
        assert_eq!(g.step(0, Move::PlusXPlusY), Some(4));
        assert_eq!(
            g.step(1, Move::PlusXPlusY),
            None,
            "would cut the wall's corner"
        );
        assert_eq!(g.step(3, Move::PlusXMinusY), Some(1));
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
        assert!(g.is_dead_end(mouth, first));
        assert!(!g.is_dead_end(first, mouth), "back into the room");
        // The corridor down (col 1, row 3) leads to the lower room and nowhere else: with the
        // corridor that room (7 cells) is the smaller part, a pocket; back up is not.
        assert!(g.is_dead_end(2 * w + 1, 3 * w + 1));
        assert!(!g.is_dead_end(3 * w + 1, 2 * w + 1));
        assert!(!g.is_dead_end(mouth, mouth - w - 1), "a diagonal");
        assert_eq!(g.parking_distance(w + 5), 3);
        let mut f = CellField::new(&g, w + 5);
        assert_eq!(f.distance(&g, w + 4), SIDE_COST, "next to the goal");
        // (0,0) → (1,1) diagonally, then four side moves.
        assert_eq!(f.distance(&g, 0), DIAGONAL_COST + 4 * SIDE_COST);
        assert_eq!(f.distance(&g, ipc_schema::NO_CELL), u32::MAX);
        assert_eq!(f.distance(&g, 3), u32::MAX, "a wall");
        // The lazy search gives what a complete one gives, in any order of questions, and so
        // does the search aimed at any cell.
        let mut full = CellField::new(&g, w + 5);
        let all: Vec<u32> = (0..g.len() as u32)
            .rev()
            .map(|c| full.distance(&g, c))
            .collect();
        for aim in [None, Some(0), Some(3 * w + 1), Some(w + 5)] {
            let mut lazy = match aim {
                None => CellField::new(&g, w + 5),
                Some(a) => CellField::toward(&g, w + 5, a),
            };
            for c in 0..g.len() as u32 {
                assert_eq!(
                    lazy.distance(&g, c),
                    all[g.len() - 1 - c as usize],
                    "cell {c}, aim {aim:?}"
                );
            }
        }
    }
}
