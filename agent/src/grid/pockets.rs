//! Pockets: the parts of a map that hang on the rest by a single cell-to-cell passage.
//!
//! A side move between two cells is a *bridge* when it is the only way between them: removing
//! it splits the map's component in two (Tarjan's bridge test, 1974, on the side-move graph; a
//! diagonal move needs both cells beside it free, so it never joins what side moves do not).
//! Of the two parts, the *pocket* is the one away from the component's *hub*: a cell of its
//! largest two-edge-connected part (the biggest area where robots can pass each other round a
//! loop), a junction before a corridor cell where the map has no loop, and the most central
//! such cell (the one whose largest pocket is smallest). A dead-end corridor, a branch of a
//! maze, a room with one door are pockets. Every bridge has its pocket on the same side for
//! every robot, and a pocket's own bridges lead into smaller pockets: a robot that walks on
//! into a pocket never finds itself walking out of one, so "out before in" cannot flip back
//! and forth along a corridor.
//!
//! A robot pushed into a pocket by robots that want in can only come out once they made way,
//! so the grid protocol lets robots leave a pocket before others enter
//! ([`super::pibt::must_leave_dead_end`]) and keeps idle robots out of pockets.

use std::collections::VecDeque;

use super::graph::{CellGraph, Move};

/// Not visited yet.
const UNSEEN: u32 = u32::MAX;

/// A depth-first search of one component of the side-move graph: per cell its discovery time,
/// its low-link (the earliest discovery reachable through its subtree and one back edge), the
/// size of its subtree and the cell it was reached from.
struct Search {
    tin: Vec<u32>,
    low: Vec<u32>,
    subtree: Vec<u32>,
    parent: Vec<u32>,
}

impl Search {
    fn new(n: usize) -> Self {
        Self {
            tin: vec![UNSEEN; n],
            low: vec![0; n],
            subtree: vec![1; n],
            parent: vec![UNSEEN; n],
        }
    }

    /// Searches the component of `root` (iteratively: a corridor of a million cells does not
    /// overflow the stack), numbering from `time`; returns its cells in discovery order.
    fn run(&mut self, graph: &CellGraph, root: u32, time: &mut u32) -> Vec<u32> {
        let mut members = Vec::new();
        let mut visit = |s: &mut Self, cell: u32, parent: u32| {
            let c = cell as usize;
            (s.tin[c], s.low[c], s.subtree[c], s.parent[c]) = (*time, *time, 1, parent);
            *time += 1;
            members.push(cell);
        };
        visit(self, root, UNSEEN);
        // (cell, the next side move to try)
        let mut stack: Vec<(u32, usize)> = vec![(root, 1)];
        while let Some(top) = stack.last_mut() {
            let (u, k) = *top;
            let parent = self.parent[u as usize];
            if k < 5 {
                top.1 += 1;
                match graph.step(u, Move::ALL[k]) {
                    Some(v) if v == parent => {}
                    Some(v) if self.tin[v as usize] == UNSEEN => {
                        visit(self, v, u);
                        stack.push((v, 1));
                    }
                    Some(v) => {
                        self.low[u as usize] = self.low[u as usize].min(self.tin[v as usize]);
                    }
                    None => {}
                }
            } else {
                stack.pop();
                if parent != UNSEEN {
                    let (u, p) = (u as usize, parent as usize);
                    self.low[p] = self.low[p].min(self.low[u]);
                    self.subtree[p] += self.subtree[u];
                }
            }
        }
        members
    }

    /// Whether the side move between `a` and `b` is a bridge.
    fn is_bridge(&self, a: u32, b: u32) -> bool {
        let (a, b) = (a as usize, b as usize);
        let (parent, child) = if self.tin[b] > self.tin[a] {
            (a, b)
        } else {
            (b, a)
        };
        // Every edge joins an ancestor and a descendant; it is a bridge iff the descendant's
        // subtree reaches no higher than itself.
        self.low[child] > self.tin[parent]
    }
}

/// The pockets of a [`CellGraph`]: a search from each component's hub, kept as discovery
/// times and low-links (8 bytes a cell).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pockets {
    tin: Vec<u32>,
    low: Vec<u32>,
}

impl Pockets {
    /// The pockets of `graph`.
    pub fn new(graph: &CellGraph) -> Self {
        let n = graph.len();
        let mut first = Search::new(n);
        let mut hubs = Vec::new();
        let mut time = 0;
        let (mut part, mut largest_child) = (vec![UNSEEN; n], vec![0; n]);
        for start in 0..n as u32 {
            if graph.is_free(start) && first.tin[start as usize] == UNSEEN {
                let members = first.run(graph, start, &mut time);
                hubs.push(hub(graph, &first, &members, &mut part, &mut largest_child));
            }
        }
        let mut by_hub = Search::new(n);
        let mut time = 0;
        for hub in hubs {
            by_hub.run(graph, hub, &mut time);
        }
        Self {
            tin: by_hub.tin,
            low: by_hub.low,
        }
    }

    /// Whether stepping from `from` into `into` (side neighbours) enters a pocket: the
    /// passage is a bridge and `into` is on the side away from the hub.
    pub fn is_pocket(&self, from: u32, into: u32) -> bool {
        let (f, i) = (from as usize, into as usize);
        match (self.tin.get(f), self.tin.get(i)) {
            // `into` was discovered from `from`'s side and its subtree has no other way back.
            (Some(&tf), Some(&ti)) if tf != UNSEEN && ti != UNSEEN => ti > tf && self.low[i] > tf,
            _ => false,
        }
    }
}

/// The hub of the component `members` (searched by `s`): a cell of its largest
/// two-edge-connected part, a junction (three or more side neighbours) before other cells,
/// then the one whose largest pocket is smallest, then the lowest index. `part` (all
/// [`UNSEEN`] on the component) and `largest_child` (all 0 there) are scratch, one per map.
fn hub(
    graph: &CellGraph,
    s: &Search,
    members: &[u32],
    part: &mut [u32],
    largest_child: &mut [u32],
) -> u32 {
    let n = members.len() as u32;
    // The two-edge-connected parts: flood fills that never cross a bridge.
    let mut part_size: Vec<u32> = Vec::new();
    for &m in members {
        if part[m as usize] != UNSEEN {
            continue;
        }
        let id = part_size.len() as u32;
        let mut size = 0;
        let mut queue = VecDeque::from([m]);
        part[m as usize] = id;
        while let Some(c) = queue.pop_front() {
            size += 1;
            for v in graph.neighbours(c) {
                if part[v as usize] == UNSEEN && !s.is_bridge(c, v) {
                    part[v as usize] = id;
                    queue.push_back(v);
                }
            }
        }
        part_size.push(size);
    }
    // The largest part a cell would leave if it were removed from the search tree: its
    // children's subtrees and the rest above it.
    for &m in members {
        let p = s.parent[m as usize];
        if p != UNSEEN {
            let l = &mut largest_child[p as usize];
            *l = (*l).max(s.subtree[m as usize]);
        }
    }
    *members
        .iter()
        .min_by_key(|&&m| {
            let c = m as usize;
            let spread = largest_child[c].max(n - s.subtree[c]);
            let junction = graph.neighbours(m).count() >= 3;
            (
                std::cmp::Reverse(part_size[part[c] as usize]),
                !junction,
                spread,
                m,
            )
        })
        .expect("a component has a cell")
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenario::map::GridMap;

    fn graph(rows: &[&str]) -> CellGraph {
        CellGraph::new(&GridMap::from_rows(rows, 0.5).unwrap())
    }

    /// The cells reached from `b` without the passage `b → a`; `None` if `a` is among them.
    fn side(g: &CellGraph, a: u32, b: u32) -> Option<Vec<bool>> {
        let mut seen = vec![false; g.len()];
        let mut stack = vec![b];
        seen[b as usize] = true;
        while let Some(c) = stack.pop() {
            for n in g.neighbours(c) {
                if (c == b && n == a) || seen[n as usize] {
                    continue;
                }
                seen[n as usize] = true;
                stack.push(n);
            }
        }
        (seen.get(a as usize) != Some(&true)).then_some(seen)
    }

    #[test]
    fn every_bridge_has_its_pocket_on_the_side_away_from_the_hub_on_random_maps() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..60 {
            let (w, h) = (9, 7);
            let rows: Vec<String> = (0..h)
                .map(|_| {
                    (0..w)
                        .map(|_| {
                            state = allocator::rng::mix(state);
                            if state % 100 < 38 { '@' } else { '.' }
                        })
                        .collect()
                })
                .collect();
            let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
            let g = graph(&rows);
            let p = Pockets::new(&g);
            // A component's hub is the cell it was searched from: its lowest discovery time.
            let hub_of = |c: u32| {
                let seen = side(&g, u32::MAX, c).unwrap();
                (0..g.len())
                    .filter(|&k| seen[k])
                    .min_by_key(|&k| p.tin[k])
                    .unwrap()
            };
            for a in 0..g.len() as u32 {
                for b in g.neighbours(a).collect::<Vec<_>>() {
                    let pocket = p.is_pocket(a, b);
                    match side(&g, a, b) {
                        None => assert!(!pocket, "{rows:?}: {a} → {b} is no bridge"),
                        Some(beyond) => {
                            // Every bridge points away from the one hub: so inside a pocket
                            // every bridge leads deeper, never out.
                            assert_eq!(pocket, !beyond[hub_of(a)], "{rows:?}: {a} → {b}");
                            assert_ne!(pocket, p.is_pocket(b, a), "one side of {a} – {b}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn branches_and_one_door_rooms_are_pockets_seen_from_the_largest_loop() {
        let g = graph(&[
            "...@.....", //
            "...@.@@@.", //
            ".........", //
            "@@.@@@@@@", //
            ".........",
        ]);
        let p = Pockets::new(&g);
        let w = 9u32;
        // The loop on the right (rows 0–2, columns 4–8, 12 cells) is the largest: the hub is
        // there, and it has no bridge inside.
        assert!(!p.is_pocket(4, 5) && !p.is_pocket(5, 4));
        assert!(!p.is_pocket(2 * w + 4, 2 * w + 5));
        // The room on the left (9 cells) hangs on it by a door, (row 2, column 3): a pocket.
        assert!(p.is_pocket(2 * w + 4, 2 * w + 3));
        assert!(p.is_pocket(2 * w + 3, 2 * w + 2));
        assert!(!p.is_pocket(2 * w + 2, 2 * w + 3));
        // Row 4 hangs on the room by column 2: a pocket in the pocket.
        assert!(p.is_pocket(2 * w + 2, 3 * w + 2));
        assert!(p.is_pocket(3 * w + 2, 4 * w + 2));
        assert!(!p.is_pocket(4 * w + 2, 3 * w + 2));
        // Inside the room (a loop) there is no bridge.
        assert!(!p.is_pocket(0, 1) && !p.is_pocket(1, 0));
    }

    #[test]
    fn a_loop_free_maze_hangs_on_its_most_central_junction() {
        // A comb: a corridor along row 0 with teeth down from columns 0, 4 and 8.
        let g = graph(&[
            ".........", //
            ".@@@.@@@.", //
            ".@@@.@@@.",
        ]);
        let p = Pockets::new(&g);
        // Column 4 (the middle tooth's root, a junction) is the hub: every way from it is in.
        for m in [3, 5, 13] {
            assert!(p.is_pocket(4, m), "{m}");
            assert!(!p.is_pocket(m, 4), "{m}");
        }
        // Walking along row 0 away from the middle goes in all the way to the end teeth.
        assert!(p.is_pocket(1, 0) && p.is_pocket(0, 9) && p.is_pocket(7, 8));
    }
}
