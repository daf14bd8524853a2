//! Tracing a grid map into obstacle polygons, in the orientation and with the corner rule of the
//! parent module's doc.

use glam::Vec2;
use scenario::map::GridMap;

/// No edge.
const NONE: u32 = u32::MAX;

/// Boundary polygons between blocked and free cells (outside blocked), free side on the right,
/// collinear edges merged; metres.
pub(super) fn trace_grid(map: &GridMap) -> Vec<Vec<Vec2>> {
    let (w, h) = (map.width, map.height);
    let vw = w + 1;
    let vertex = |i: usize, j: usize| (j * vw + i) as u32;
    // Unit edges (from, to, direction), emitted per free cell in row-major order. Directions are
    // numbered counter-clockwise, `0: +x, 1: +y, 2: −x, 3: −y`, so a left turn is `+1 mod 4`.
    let mut edges: Vec<(u32, u32, u8)> = Vec::new();
    for row in 0..h {
        for col in 0..w {
            let (c, r) = (col as isize, row as isize);
            if map.is_blocked(c, r) {
                continue;
            }
            // Each edge keeps the free cell (col, row) on its right.
            if map.is_blocked(c, r - 1) {
                edges.push((vertex(col + 1, row), vertex(col, row), 2));
            }
            if map.is_blocked(c, r + 1) {
                edges.push((vertex(col, row + 1), vertex(col + 1, row + 1), 0));
            }
            if map.is_blocked(c - 1, r) {
                edges.push((vertex(col, row), vertex(col, row + 1), 1));
            }
            if map.is_blocked(c + 1, r) {
                edges.push((vertex(col + 1, row + 1), vertex(col + 1, row), 3));
            }
        }
    }
    let mut outgoing = vec![[NONE; 2]; vw * (h + 1)];
    for (e, &(from, _, _)) in edges.iter().enumerate() {
        let slot = &mut outgoing[from as usize];
        let k = usize::from(slot[0] != NONE);
        slot[k] = e as u32;
    }
    let s = map.cell_size;
    let point = |v: u32| Vec2::new((v as usize % vw) as f32 * s, (v as usize / vw) as f32 * s);
    let mut used = vec![false; edges.len()];
    let mut polygons = Vec::new();
    let mut loop_edges = Vec::new();
    for first in 0..edges.len() {
        if used[first] {
            continue;
        }
        loop_edges.clear();
        let mut e = first;
        while !used[e] {
            used[e] = true;
            loop_edges.push(e);
            let (_, to, dir) = edges[e];
            let [a, b] = outgoing[to as usize];
            // Where blocked cells touch at a corner (two ways out), turn left.
            e = if b == NONE || edges[a as usize].2 == (dir + 1) % 4 {
                a as usize
            } else {
                b as usize
            };
        }
        debug_assert_eq!(e, first, "boundary loop did not close");
        let n = loop_edges.len();
        let polygon: Vec<Vec2> = (0..n)
            .filter(|&k| edges[loop_edges[k]].2 != edges[loop_edges[(k + n - 1) % n]].2)
            .map(|k| point(edges[loop_edges[k]].0))
            .collect();
        polygons.push(polygon);
    }
    polygons
}
