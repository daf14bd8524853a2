//! One step of the grid protocol: priority inheritance with backtracking (PIBT, Okumura et al.,
//! IJCAI 2019 / AIJ 2022) over the robots that can move now, with a rule for dead ends.
//!
//! Robots are taken in decreasing priority. A robot tries its moves in its own order of
//! preference; a cell already reserved for the next step, held by a robot that cannot move now
//! (`blocked`), or the current cell of the robot that pushed it is skipped. Moving into the cell
//! of a robot not yet decided asks that robot to move first, with the pusher's priority; if it
//! cannot, the next move is tried (backtracking). A robot with no move left stays.
//!
//! **Dead ends.** PIBT's guarantee needs every two neighbouring cells to share a cycle; a
//! dead-end corridor has none, and robots pushed into it by robots that want in can never come
//! back out. So a robot whose first wish is a step out of a dead end, into the cell of a robot
//! that wishes to step in, goes first, before any priority ([`must_leave_dead_end`]): it pushes
//! the ones that want in back out of the corridor, ahead of it, until it opens and those can
//! step aside. Out before in, as at a lift door.
//!
//! **Diagonals.** A diagonal move passes the two cells beside it at `cell/√2`; it is taken only
//! if nobody enters those cells in this step, nobody who cannot move stands on them, and nobody
//! leaves them for the mover's cell (a robot cutting in behind a diagonal comes too close).
//!
//! Every robot of a connected group evaluates this on the same inputs (the snapshot) and gets
//! the same answer: no central planner.

use super::graph::{CellGraph, MOVES, Move};
use std::sync::Arc;

use super::ids::{CellSet, IdMap};

/// A robot that can move in this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mover {
    /// Robot id.
    pub id: u32,
    /// The cell it stands on.
    pub cell: u32,
    /// Its preference over the moves, best first.
    pub moves: [Move; MOVES],
    /// Its priority (higher first); ties are broken by `tie`, then by id.
    pub priority: u32,
    /// The tie-breaker.
    pub tie: u64,
}

/// The step being solved: who stands where, who is decided, what is reserved. It can be solved
/// in parts ([`Step::solve_until`]): the robots of one process ask for their own moves one by
/// one, and each answer is the one a full solve gives.
#[derive(Debug)]
pub struct Step {
    movers: Vec<Mover>,
    /// Cells no mover may enter: held by robots that cannot move now.
    blocked: Arc<CellSet>,
    occupant: IdMap<usize>,
    reserved: IdMap<usize>,
    next: Vec<Option<u32>>,
    /// The diagonal moves taken: (mover, its cell, the two cells beside the diagonal).
    diagonals: Vec<(usize, u32, [u32; 2])>,
    /// The order the movers are taken in ([`Step::order`]), and how far it was taken.
    order: Vec<usize>,
    taken: usize,
}

impl Step {
    /// A step over `movers` (distinct cells) on `graph`; `blocked` holds the cells of robots
    /// that cannot move now.
    pub fn new(graph: &CellGraph, movers: Vec<Mover>, blocked: Arc<CellSet>) -> Self {
        let occupant = movers
            .iter()
            .enumerate()
            .map(|(i, m)| (m.cell, i))
            .collect();
        let order = Self::order(graph, &movers);
        let n = movers.len();
        Self {
            movers,
            blocked,
            occupant,
            reserved: IdMap::with_capacity_and_hasher(n, Default::default()),
            next: vec![None; n],
            diagonals: Vec::new(),
            order,
            taken: 0,
        }
    }

    /// The movers of the step.
    pub fn movers(&self) -> &[Mover] {
        &self.movers
    }

    /// The movers' indices in the order the protocol takes them: those that must leave a dead
    /// end first ([`must_leave_dead_end`]), then by decreasing priority.
    pub fn order(graph: &CellGraph, movers: &[Mover]) -> Vec<usize> {
        let on: IdMap<usize> = movers
            .iter()
            .enumerate()
            .map(|(i, m)| (m.cell, i))
            .collect();
        let mut keyed: Vec<_> = movers
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let first = must_leave_dead_end(graph, m, |c| on.get(&c).map(|&k| &movers[k]));
                (std::cmp::Reverse((first, m.priority, m.tie, m.id)), i)
            })
            .collect();
        keyed.sort_unstable();
        keyed.into_iter().map(|(_, i)| i).collect()
    }

    /// Goes on with the step in priority order until mover `until` (an index) is decided, or to
    /// the end if `None`; returns `until`'s next cell.
    pub fn solve_until(&mut self, graph: &CellGraph, until: Option<usize>) -> Option<u32> {
        while until.is_none_or(|u| self.next[u].is_none()) && self.taken < self.order.len() {
            let i = self.order[self.taken];
            self.taken += 1;
            if self.next[i].is_none() {
                self.pibt(graph, i, None);
            }
        }
        until.and_then(|u| self.next[u])
    }

    /// Solves the whole step; each mover's next cell.
    pub fn solve(mut self, graph: &CellGraph) -> Vec<Option<u32>> {
        self.solve_until(graph, None);
        self.next
    }

    /// Whether mover `i` may take `cell` next: free, not blocked, not reserved, not the
    /// current cell of its pusher `parent` (that would be a swap), and not off limits by a
    /// diagonal move (see [`Self::diagonal_clear`]).
    fn open_for(&self, i: usize, cell: u32, parent: Option<usize>) -> bool {
        let from = self.movers[i].cell;
        !self.blocked.contains(&cell)
            && !self.reserved.contains_key(&cell)
            && parent.is_none_or(|p| self.movers[p].cell != cell)
            && self.diagonals.iter().all(|&(g, origin, sides)| {
                g == i
                    || cell == from
                    || !(sides.contains(&cell) || cell == origin && sides.contains(&from))
            })
    }

    /// Whether mover `i` may move diagonally from its cell past `sides`: no robot that cannot
    /// move now is on them, none enters them, and none leaves them for our cell. Then, while
    /// the move stands, no one enters them and no one from them enters our cell: a robot
    /// cutting in behind a diagonal would come closer than `cell/√2`.
    fn diagonal_clear(&self, i: usize, sides: [u32; 2]) -> bool {
        let from = self.movers[i].cell;
        sides.iter().all(|&s| {
            !self.blocked.contains(&s)
                && self
                    .reserved
                    .get(&s)
                    .is_none_or(|&k| self.movers[k].cell == s)
                && self
                    .occupant
                    .get(&s)
                    .is_none_or(|&k| self.next[k] != Some(from))
        })
    }

    /// The undecided mover standing on `cell`, other than `me`.
    fn undecided_on(&self, cell: u32, me: usize) -> Option<usize> {
        self.occupant
            .get(&cell)
            .copied()
            .filter(|&k| k != me && self.next[k].is_none())
    }

    fn take(&mut self, i: usize, cell: u32) {
        self.next[i] = Some(cell);
        self.reserved.insert(cell, i);
    }

    /// PIBT for mover `i`, pushed by `parent`; false if it had to stay.
    fn pibt(&mut self, graph: &CellGraph, i: usize, parent: Option<usize>) -> bool {
        let me = self.movers[i];
        for m in me.moves {
            let Some(cell) = graph.step(me.cell, m) else {
                continue;
            };
            if !self.open_for(i, cell, parent) {
                continue;
            }
            let sides = graph.sides(me.cell, m);
            if let Some(sides) = sides {
                if !self.diagonal_clear(i, sides) {
                    continue;
                }
                self.diagonals.push((i, me.cell, sides));
            }
            self.take(i, cell);
            if cell == me.cell {
                return true;
            }
            match self.undecided_on(cell, i) {
                Some(k) if !self.pibt(graph, k, Some(i)) => {
                    // `k` stays on `cell` and now holds it.
                    if self.next[i] == Some(cell) {
                        self.next[i] = None;
                    }
                    if sides.is_some() {
                        self.diagonals.retain(|d| d.0 != i);
                    }
                    continue;
                }
                _ => return true,
            }
        }
        // No move: stay (the pusher, if any, tries its next move).
        self.next[i] = Some(me.cell);
        self.reserved.insert(me.cell, i);
        false
    }
}

/// Whether mover `m` must go first: its first wish is a step out of a dead end (the corridor
/// behind it, seen from the cell it wants, ends blind) and the mover on that cell (`mover_on`)
/// wishes first to step into `m`'s cell — head-on, one of them has to back off, and only the
/// one outside can. A robot that merely waits in a side pocket for a robot passing by keeps
/// waiting: it goes first only against the robots that want in.
pub fn must_leave_dead_end<'m>(
    graph: &CellGraph,
    m: &Mover,
    mover_on: impl Fn(u32) -> Option<&'m Mover>,
) -> bool {
    let Some(next) = graph.step(m.cell, m.moves[0]).filter(|&n| n != m.cell) else {
        return false;
    };
    mover_on(next).is_some_and(|p| graph.step(p.cell, p.moves[0]) == Some(m.cell))
        && graph.is_dead_end(next, m.cell)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{CellField, preference};
    use scenario::map::GridMap;

    fn graph(rows: &[&str]) -> CellGraph {
        CellGraph::new(&GridMap::from_rows(rows, 0.5).unwrap())
    }

    /// Robot `id` on `cell` heading for `goal` (idle if `None`), preferring moves as a robot
    /// of the runtime does.
    fn heading(g: &CellGraph, id: u32, cell: u32, goal: Option<u32>, priority: u32) -> Mover {
        let mut field = goal.map(|c| CellField::new(g, c));
        Mover {
            id,
            cell,
            moves: preference(g, cell, field.as_mut(), id as u64),
            priority,
            tie: id as u64,
        }
    }

    /// Runs the protocol as the runtime does with lifelong tasks: a busy robot's priority grows
    /// with its wait, a robot that reached its goal turns idle (heading for parking, priority
    /// 0). Checks every step for jumps, vertex and swap conflicts; returns the steps until
    /// every robot reached its goal once, `None` if that takes over `limit`.
    fn run(g: &CellGraph, robots: &mut [(u32, Option<u32>)], limit: usize) -> Option<usize> {
        let mut age = vec![0u32; robots.len()];
        for step in 0..limit {
            if robots.iter().all(|r| r.1.is_none()) {
                return Some(step);
            }
            let movers: Vec<Mover> = robots
                .iter()
                .enumerate()
                .map(|(k, &(c, goal))| {
                    let p = if goal.is_some() { 1 + age[k] } else { 0 };
                    heading(g, k as u32, c, goal, p)
                })
                .collect();
            let next = Step::new(g, movers, Arc::default()).solve(g);
            let next: Vec<u32> = next.into_iter().map(Option::unwrap).collect();
            for a in 0..next.len() {
                let from = robots[a].0;
                assert!(
                    Move::ALL.iter().any(|&m| g.step(from, m) == Some(next[a])),
                    "step {step}: robot {a} jumped"
                );
                for b in a + 1..next.len() {
                    assert_ne!(next[a], next[b], "step {step}: vertex conflict {a} {b}");
                    assert!(
                        !(next[a] == robots[b].0 && next[b] == from),
                        "step {step}: swap {a} {b}"
                    );
                }
            }
            for (k, r) in robots.iter_mut().enumerate() {
                r.0 = next[k];
                age[k] += 1;
                if r.1 == Some(r.0) {
                    r.1 = None;
                }
            }
        }
        None
    }

    #[test]
    fn two_robots_swap_through_a_one_cell_corridor() {
        // Two rooms joined by a corridor of four cells.
        let g = graph(&[
            "...@@@@...", //
            "..........", //
            "...@@@@...",
        ]);
        let (a, b) = (10, 19);
        let mut robots = [(a, Some(b)), (b, Some(a))];
        let steps = run(&g, &mut robots, 100).expect("both arrive");
        assert!(steps >= 9, "{steps}");
    }

    #[test]
    fn robots_cross_a_door_both_ways() {
        let g = graph(&[
            "...@...", //
            ".......", //
            "...@...",
        ]);
        // Three robots on each side want the other side.
        let left = [0, 7, 14];
        let right = [6, 13, 20];
        let mut robots: Vec<(u32, Option<u32>)> = left
            .iter()
            .zip(right)
            .flat_map(|(&l, r)| [(l, Some(r)), (r, Some(l))])
            .collect();
        assert!(run(&g, &mut robots, 200).is_some());
    }

    #[test]
    fn a_carrier_gets_to_the_end_of_a_dead_end_with_idle_robots_parked_in_it() {
        // A room with a dead-end corridor of four cells on the right; two idle robots parked at
        // its end.
        let g = graph(&[
            "...@@@@", //
            ".......", //
            "...@@@@",
        ]);
        let w = 7;
        let mut robots = [(0, Some(w + 6)), (w + 6, None), (w + 5, None)];
        assert!(run(&g, &mut robots, 200).is_some());
    }

    #[test]
    fn a_carrier_meets_idle_robots_leaving_a_dead_end_head_on() {
        // As above with a longer corridor, the carrier already at its mouth.
        let g = graph(&[
            "...@@@@@@", //
            ".........", //
            "...@@@@@@",
        ]);
        let w = 9;
        let mut robots = [
            (w + 3, Some(w + 8)),
            (w + 5, None),
            (w + 6, None),
            (w + 8, None),
        ];
        assert!(run(&g, &mut robots, 200).is_some());
    }

    #[test]
    fn a_step_solved_in_parts_answers_as_a_whole_and_only_as_far_as_asked() {
        let g = graph(&["....."]);
        let movers = vec![heading(&g, 0, 0, Some(4), 5), heading(&g, 1, 4, Some(0), 1)];
        let mut step = Step::new(&g, movers.clone(), Arc::default());
        assert_eq!(step.solve_until(&g, Some(0)), Some(1));
        assert_eq!(step.next[1], None, "not needed for robot 0's answer");
        assert_eq!(step.solve_until(&g, Some(1)), Some(3));
        assert_eq!(
            Step::new(&g, movers.clone(), Arc::default()).solve(&g),
            vec![Some(1), Some(3)]
        );
        // A blocked cell is never entered.
        let blocked: CellSet = [1].into_iter().collect();
        let next = Step::new(&g, movers, Arc::new(blocked)).solve(&g);
        assert_eq!(next[0], Some(0));
    }
}
