//! A* search (Hart, Nilsson, Raphael, "A Formal Basis for the Heuristic Determination of Minimum
//! Cost Paths", IEEE Trans. SSC 1968) on the 8-connected [`PlanningGrid`].
//!
//! Moves: orthogonal (cost 1 cell) and diagonal (cost √2 cells); a diagonal move needs both
//! orthogonal neighbours free, so a path never cuts a blocked corner. The heuristic is the octile
//! distance `max(dx, dy) + (√2 − 1)·min(dx, dy)`, which is consistent for these moves, so the
//! first time the goal is closed its cost is optimal.
//!
//! Determinism: the open list pops the lowest `f`, then the lowest `h` (the node deepest along its
//! path), then the lowest row-major cell index; neighbours are expanded in a fixed order. The same
//! query on the same grid always returns the same path.
//!
//! Buffers are generation-stamped: a node's `g`/parent are valid only when its stamp equals the
//! current query's generation, so a query touches only the nodes it visits.

use std::collections::BinaryHeap;
use std::f32::consts::SQRT_2;

use scenario::map::Cell;

use super::grid::{NEIGHBOURS_8, PlanningGrid};

/// One entry of the open list: `(f bits, h bits, index)` as one integer, `f = g + h` and `h`
/// in cells. Both are finite and non-negative, and the bits of such an f32 order like the
/// number, so the integer orders like (lower `f`, then lower `h`, then lower index), and the
/// max-heap pops the greatest of the complements.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct OpenNode(u128);

impl OpenNode {
    fn new(f: f32, h: f32, index: u32) -> Self {
        let key = (u128::from(f.to_bits()) << 64) | (u128::from(h.to_bits()) << 32);
        Self(!(key | u128::from(index)))
    }

    fn index(self) -> u32 {
        !self.0 as u32
    }
}

/// Octile distance between two cells; cells.
pub fn octile_distance(a: Cell, b: Cell) -> f32 {
    let dx = a.0.abs_diff(b.0) as f32;
    let dy = a.1.abs_diff(b.1) as f32;
    dx.max(dy) + (SQRT_2 - 1.0) * dx.min(dy)
}

/// The search state of one cell, valid where `stamp` equals the query's generation (one
/// record per cell, so an expansion touches one cache line per neighbour).
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    /// Cost from the start; cells.
    g: f32,
    /// Predecessor cell index.
    parent: u32,
    /// Query generation that last touched the cell.
    stamp: u32,
    /// Closed flag.
    closed: bool,
}

/// A reusable A* planner; holds its buffers between queries.
#[derive(Clone, Debug, Default)]
pub struct AStar {
    /// Per cell, row-major.
    nodes: Vec<Node>,
    /// Current query's generation (never 0 during a query, so fresh buffers read as untouched).
    generation: u32,
    /// Open list.
    open: BinaryHeap<OpenNode>,
    /// Nodes closed by the last query (diagnostics).
    expanded: usize,
}

impl AStar {
    /// An empty planner; buffers grow on the first query.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes the last query closed.
    pub fn expanded(&self) -> usize {
        self.expanded
    }

    /// Prepares the buffers for a grid of `cells` cells and starts a new generation.
    fn begin(&mut self, cells: usize) {
        if self.nodes.len() != cells {
            self.nodes = vec![Node::default(); cells];
            self.generation = 0;
        }
        if self.generation == u32::MAX {
            self.nodes.fill(Node::default());
            self.generation = 0;
        }
        self.generation += 1;
        self.open.clear();
        self.expanded = 0;
    }

    /// Shortest 8-connected path from `start` to `goal`, both included; `None` when either cell is
    /// not free or the goal is unreachable. `start == goal` gives `[start]`.
    pub fn plan(&mut self, grid: &PlanningGrid, start: Cell, goal: Cell) -> Option<Vec<Cell>> {
        let (Some(s), Some(t)) = (grid.index(start), grid.index(goal)) else {
            return None;
        };
        if !grid.is_free(start) || !grid.is_free(goal) {
            return None;
        }
        let width = grid.width();
        self.begin(width * grid.height());
        let generation = self.generation;
        self.nodes[s] = Node {
            g: 0.0,
            parent: s as u32,
            stamp: generation,
            closed: false,
        };
        let h = octile_distance(start, goal);
        self.open.push(OpenNode::new(h, h, s as u32));
        while let Some(node) = self.open.pop() {
            let i = node.index() as usize;
            if self.nodes[i].closed {
                continue; // stale duplicate
            }
            self.nodes[i].closed = true;
            self.expanded += 1;
            if i == t {
                return Some(self.reconstruct(width, t));
            }
            let (c, r) = ((i % width) as isize, (i / width) as isize);
            let g_here = self.nodes[i].g;
            // The free moves (no corner cutting), in the fixed order of `NEIGHBOURS_8`.
            let mut moves = grid.moves_from(i);
            while moves != 0 {
                let k = moves.trailing_zeros() as usize;
                moves &= moves - 1;
                let (dc, dr) = NEIGHBOURS_8[k];
                let (nc, nr) = (c + dc, r + dr);
                let diagonal = dc != 0 && dr != 0;
                let j = nr as usize * width + nc as usize;
                let g_new = g_here + if diagonal { SQRT_2 } else { 1.0 };
                let node = &mut self.nodes[j];
                if node.stamp == generation && (node.closed || g_new >= node.g) {
                    continue;
                }
                *node = Node {
                    g: g_new,
                    parent: i as u32,
                    stamp: generation,
                    closed: false,
                };
                let h = octile_distance((nc as usize, nr as usize), goal);
                self.open.push(OpenNode::new(g_new + h, h, j as u32));
            }
        }
        None
    }

    /// Walks the parents back from `goal` and returns the path start-first.
    fn reconstruct(&self, width: usize, goal: usize) -> Vec<Cell> {
        let mut path = vec![(goal % width, goal / width)];
        let mut i = goal;
        while self.nodes[i].parent as usize != i {
            i = self.nodes[i].parent as usize;
            path.push((i % width, i / width));
        }
        path.reverse();
        path
    }
}

/// Length of a cell path; cells (orthogonal step 1, diagonal step √2).
pub fn path_cost(path: &[Cell]) -> f32 {
    path.windows(2)
        .map(|w| {
            let diagonal = w[0].0 != w[1].0 && w[0].1 != w[1].1;
            if diagonal { SQRT_2 } else { 1.0 }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use scenario::map::GridMap;

    fn grid(rows: &[&str]) -> PlanningGrid {
        PlanningGrid::new(&GridMap::from_rows(rows, 1.0).unwrap(), 0.0)
    }

    /// Every step is one 8-connected move between free cells without corner cutting.
    fn assert_valid(g: &PlanningGrid, path: &[Cell]) {
        for &c in path {
            assert!(g.is_free(c), "{c:?} blocked");
        }
        for w in path.windows(2) {
            let (dc, dr) = (
                w[1].0 as isize - w[0].0 as isize,
                w[1].1 as isize - w[0].1 as isize,
            );
            assert!(
                dc.abs() <= 1 && dr.abs() <= 1 && (dc, dr) != (0, 0),
                "{w:?}"
            );
            if dc != 0 && dr != 0 {
                assert!(g.is_free_at(w[0].0 as isize + dc, w[0].1 as isize), "{w:?}");
                assert!(g.is_free_at(w[0].0 as isize, w[0].1 as isize + dr), "{w:?}");
            }
        }
    }

    #[test]
    fn the_open_list_pops_lowest_f_then_lowest_h_then_lowest_index() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        // Few distinct values, so that ties on f and on h are common; 0 and large values too.
        let pick = |rng: &mut ChaCha8Rng| [0.0f32, 1.0, SQRT_2, 2.5, 1e6][rng.random_range(0..5)];
        let mut heap = BinaryHeap::new();
        let mut want = Vec::new();
        for _ in 0..2000 {
            let (h, g) = (pick(&mut rng), pick(&mut rng));
            let index = rng.random_range(0..50u32);
            heap.push(OpenNode::new(g + h, h, index));
            want.push((g + h, h, index));
        }
        want.sort_by(|a, b| {
            a.0.total_cmp(&b.0)
                .then(a.1.total_cmp(&b.1))
                .then(a.2.cmp(&b.2))
        });
        let got: Vec<(f32, f32, u32)> = std::iter::from_fn(|| heap.pop())
            .map(|node| {
                let key = !node.0;
                let f = f32::from_bits((key >> 64) as u32);
                let h = f32::from_bits((key >> 32) as u32);
                (f, h, node.index())
            })
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn straight_line() {
        let g = grid(&["......"]);
        let path = AStar::new().plan(&g, (0, 0), (5, 0)).unwrap();
        assert_eq!(path, (0..6).map(|c| (c, 0)).collect::<Vec<_>>());
    }

    #[test]
    fn around_a_wall() {
        let g = grid(&[".....", "..@..", "..@..", "..@..", "....."]);
        let path = AStar::new().plan(&g, (0, 2), (4, 2)).unwrap();
        assert_valid(&g, &path);
        assert_eq!((path[0], *path.last().unwrap()), ((0, 2), (4, 2)));
        // (2,0) can only be entered and left straight (diagonals would cut (2,1)'s corner):
        // (0,2) -> (1,0) is 1 + √2, then 2 straight, then (3,0) -> (4,2) is 1 + √2.
        assert!(
            (path_cost(&path) - (4.0 + 2.0 * SQRT_2)).abs() < 1e-5,
            "{path:?}"
        );
    }

    #[test]
    fn no_path_when_walled_off() {
        let g = grid(&["..@..", "..@..", "..@.."]);
        assert_eq!(AStar::new().plan(&g, (0, 0), (4, 2)), None);
    }

    #[test]
    fn blocked_or_outside_endpoints_have_no_path() {
        let g = grid(&["..@.."]);
        let mut a = AStar::new();
        assert_eq!(a.plan(&g, (2, 0), (4, 0)), None);
        assert_eq!(a.plan(&g, (0, 0), (9, 0)), None);
    }

    #[test]
    fn start_equals_goal() {
        let g = grid(&["...", "..."]);
        assert_eq!(AStar::new().plan(&g, (1, 1), (1, 1)), Some(vec![(1, 1)]));
    }

    #[test]
    fn corner_cutting_is_forbidden() {
        // The only diagonal from (0,0) to (1,1) would squeeze between two blocked corners.
        let g = grid(&[".@", "@."]);
        assert_eq!(AStar::new().plan(&g, (0, 0), (1, 1)), None);
        // One blocked orthogonal neighbour is enough to forbid the diagonal.
        let g = grid(&["..", "@."]);
        let path = AStar::new().plan(&g, (0, 0), (1, 1)).unwrap();
        assert_eq!(path, vec![(0, 0), (1, 0), (1, 1)]);
    }

    #[test]
    fn same_query_gives_the_same_path_after_other_queries() {
        let g = grid(&["......", "......", "......", "......"]);
        let mut a = AStar::new();
        let first = a.plan(&g, (0, 0), (5, 3)).unwrap();
        a.plan(&g, (5, 0), (0, 3)).unwrap();
        assert_eq!(a.plan(&g, (0, 0), (5, 3)).unwrap(), first);
        assert_eq!(AStar::new().plan(&g, (0, 0), (5, 3)).unwrap(), first);
    }

    /// Plain Dijkstra over the same move set, in f64, as the reference.
    fn dijkstra(g: &PlanningGrid, start: Cell, goal: Cell) -> Option<f64> {
        let w = g.width();
        let mut dist = vec![f64::INFINITY; w * g.height()];
        let mut done = vec![false; w * g.height()];
        dist[start.1 * w + start.0] = 0.0;
        loop {
            let i = (0..dist.len())
                .filter(|&i| !done[i] && dist[i].is_finite())
                .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))?;
            if i == goal.1 * w + goal.0 {
                return Some(dist[i]);
            }
            done[i] = true;
            let (c, r) = ((i % w) as isize, (i / w) as isize);
            for (dc, dr) in NEIGHBOURS_8 {
                let (nc, nr) = (c + dc, r + dr);
                let diagonal = dc != 0 && dr != 0;
                if !g.is_free_at(nc, nr)
                    || (diagonal && !(g.is_free_at(nc, r) && g.is_free_at(c, nr)))
                {
                    continue;
                }
                let j = nr as usize * w + nc as usize;
                let cost = if diagonal {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
                dist[j] = dist[j].min(dist[i] + cost);
            }
        }
    }

    #[test]
    fn optimal_length_matches_dijkstra_on_seeded_random_grids() {
        let mut rng = ChaCha8Rng::seed_from_u64(0xA57A);
        let mut planner = AStar::new();
        let (mut found, mut missing) = (0, 0);
        for _ in 0..60 {
            let (w, h) = (rng.random_range(2..24), rng.random_range(2..24));
            let density = rng.random_range(0.0..0.4);
            let rows: Vec<String> = (0..h)
                .map(|_| {
                    (0..w)
                        .map(|_| if rng.random_bool(density) { '@' } else { '.' })
                        .collect()
                })
                .collect();
            let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
            let g = grid(&refs);
            for _ in 0..8 {
                let a = (rng.random_range(0..w), rng.random_range(0..h));
                let b = (rng.random_range(0..w), rng.random_range(0..h));
                if !g.is_free(a) || !g.is_free(b) {
                    continue;
                }
                match (planner.plan(&g, a, b), dijkstra(&g, a, b)) {
                    (Some(path), Some(best)) => {
                        assert_valid(&g, &path);
                        assert_eq!((path[0], *path.last().unwrap()), (a, b));
                        let cost = path_cost(&path) as f64;
                        assert!((cost - best).abs() < 1e-3, "{cost} vs {best}");
                        found += 1;
                    }
                    (None, None) => missing += 1,
                    (p, d) => panic!("A* {p:?} vs Dijkstra {d:?} on {rows:?} {a:?}->{b:?}"),
                }
            }
        }
        assert!(
            found > 100 && missing > 0,
            "{found} found, {missing} unreachable"
        );
    }
}
