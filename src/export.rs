//! `dcmrta export mapf-visualizer DIR`: an episode's trajectory log as the plan format of
//! Kei18/mapf-visualizer (<https://github.com/Kei18/mapf-visualizer>), so an episode can be
//! watched next to discrete MAPF solvers' plans in the same tool.
//!
//! The visualizer reads a MovingAI map and a plan of one line per timestep,
//! `t:(x,y),(x,y),...,` — every agent's cell as `(column, row)`, origin top-left, each pair
//! followed by a comma; lines without `:(` are skipped. Both files are written into DIR:
//!
//! - [`MAP_NAME`]: the map as the log's header has it (`@` blocked, `.` free), so the plan and the
//!   map always agree, whatever characters the scenario's map file used;
//! - [`PLAN_NAME`]: one line per logged frame of `trajectory.bin` (every tick up to 256 robots,
//!   see `world::trajectory`), labelled with the frame's tick, robots in id order.
//!
//! The visualizer's reader (`src/main.cpp` of that repository) finds each `(x,y),` with a regex
//! search and then moves on by the *length* of the match, not to its end, so it stays as many
//! characters behind as the line's label `t:` is long; a pair no longer than the label is read
//! twice (from tick 10 000 on, a robot in a cell `(3,4)` became two agents). Coordinates are
//! therefore written with leading zeros to a width that keeps every pair longer than its line's
//! label ([`coordinate_width`]): `10000:(03,04),…`, which the reader parses exactly; below tick
//! 10 000 nothing changes.
//!
//! A robot's continuous position is rounded to the cell containing its centre
//! (`GridMap::cell_of`, the same cells as everywhere in the runtime), clamped into the map.
//! The visualizer has no vertex for a blocked cell, so a centre inside an obstacle (only during a
//! deep robot–map contact) is written as the nearest free cell instead and counted in
//! [`ExportReport::moved_off_obstacles`]. Every robot is written, whatever its status (waiting,
//! failed and left robots stand where they are).

use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use glam::Vec2;
use scenario::map::{Cell, GridMap};
use world::trajectory::{FILE_NAME, Frame, Header, TrajectoryReader};

/// The map file written into the results folder.
pub const MAP_NAME: &str = "mapf-visualizer.map";
/// The plan file written into the results folder.
pub const PLAN_NAME: &str = "mapf-visualizer.txt";

/// What [`mapf_visualizer`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportReport {
    /// The map file.
    pub map: PathBuf,
    /// The plan file.
    pub plan: PathBuf,
    /// Plan lines (logged frames).
    pub lines: usize,
    /// Robots per line.
    pub agents: usize,
    /// Robot positions whose centre was inside an obstacle, written as the nearest free cell.
    pub moved_off_obstacles: usize,
    /// The log ended inside a frame (its host was stopped); the plan has the whole frames.
    pub truncated: bool,
}

impl ExportReport {
    /// A few lines for the terminal, with the command that opens the plan.
    pub fn human(&self) -> String {
        let mut s = format!(
            "wrote {} ({} timesteps x {} agents{}) and {}",
            self.plan.display(),
            self.lines,
            self.agents,
            if self.truncated {
                ", log truncated"
            } else {
                ""
            },
            self.map.display()
        );
        if self.moved_off_obstacles > 0 {
            let _ = write!(
                s,
                "\n  note     {} positions inside an obstacle were written as the nearest free cell",
                self.moved_off_obstacles
            );
        }
        let _ = write!(
            s,
            "\n  open it  mapf-visualizer {} {}",
            self.map.display(),
            self.plan.display()
        );
        s
    }
}

/// Writes [`MAP_NAME`] and [`PLAN_NAME`] into `dir` from `dir/trajectory.bin`.
pub fn mapf_visualizer(dir: &Path) -> Result<ExportReport> {
    let log = dir.join(FILE_NAME);
    if !log.exists() {
        bail!(
            "{}: no {FILE_NAME} (give a results folder of `dcmrta run` or `dcmrta sim`)",
            dir.display()
        );
    }
    let mut reader =
        TrajectoryReader::open(&log).with_context(|| format!("cannot read {}", log.display()))?;
    let header = reader.header().clone();
    let map = map_of(&header)?;
    let map_path = dir.join(MAP_NAME);
    std::fs::write(&map_path, map_text(&header))
        .with_context(|| format!("cannot write {}", map_path.display()))?;
    let plan_path = dir.join(PLAN_NAME);
    let file = std::fs::File::create(&plan_path)
        .with_context(|| format!("cannot write {}", plan_path.display()))?;
    let mut out = BufWriter::new(file);
    let mut frame = Frame::default();
    let mut line = String::new();
    let (mut lines, mut moved) = (0, 0);
    while reader
        .next_frame(&mut frame)
        .with_context(|| format!("cannot read {}", log.display()))?
    {
        line.clear();
        let cells = frame.robots.iter().map(|r| {
            let (cell, was_blocked) = plan_cell(&map, Vec2::from(r.position));
            moved += was_blocked as usize;
            cell
        });
        plan_line(&mut line, frame.tick, cells);
        out.write_all(line.as_bytes())?;
        lines += 1;
    }
    out.flush()?;
    Ok(ExportReport {
        map: map_path,
        plan: plan_path,
        lines,
        agents: header.robots,
        moved_off_obstacles: moved,
        truncated: reader.truncated(),
    })
}

/// The digits every coordinate of the line of tick `tick` is written with (leading zeros): the
/// fewest that make a pair `(x,y),` (4 + 2 × width characters) longer than the label `tick:`,
/// at least 1.
pub fn coordinate_width(tick: u32) -> usize {
    let label = tick.checked_ilog10().unwrap_or(0) as usize + 2;
    // 4 + 2w > label  <=>  w > (label - 4) / 2
    (label.saturating_sub(4) / 2 + 1).max(1)
}

/// Appends the plan line of tick `tick` with robots in `cells` (in id order) to `line`,
/// newline included.
pub fn plan_line(line: &mut String, tick: u32, cells: impl Iterator<Item = Cell>) {
    let w = coordinate_width(tick);
    let _ = write!(line, "{tick}:");
    for (x, y) in cells {
        let _ = write!(line, "({x:0w$},{y:0w$}),");
    }
    line.push('\n');
}

/// The map of a log's header.
fn map_of(h: &Header) -> Result<GridMap> {
    let rows: Vec<&str> = h.map.rows.iter().map(String::as_str).collect();
    GridMap::from_rows(&rows, h.map.cell_size_m).context("the log's header has a bad map")
}

/// The header's map as a MovingAI file.
fn map_text(h: &Header) -> String {
    let mut s = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        h.map.height, h.map.width
    );
    for row in &h.map.rows {
        s.push_str(row);
        s.push('\n');
    }
    s
}

/// The plan cell of a robot centred at `p`: the cell containing `p`, clamped into the map; if
/// that cell is blocked, the free cell whose centre is nearest to `p` (true in the second field).
pub fn plan_cell(map: &GridMap, p: Vec2) -> (Cell, bool) {
    let cell = map.cell_of(p).unwrap_or_else(|| {
        let clamp = |v: f32, n: usize| {
            let i = (v / map.cell_size).floor();
            if i.is_nan() || i < 0.0 {
                0
            } else {
                (i as usize).min(n - 1)
            }
        };
        (clamp(p.x, map.width), clamp(p.y, map.height))
    });
    if map.is_free(cell) {
        return (cell, false);
    }
    // Rings of growing Chebyshev radius k around the cell that holds p: every cell of ring k+1
    // has its centre at least (k + 0.5) cells from p, so the search stops once the best free
    // cell found is nearer than that.
    let mut best: Option<(f32, Cell)> = None;
    let reach = map.width.max(map.height) as isize;
    for radius in 1..=reach {
        for dr in -radius..=radius {
            for dc in -radius..=radius {
                if dr.abs() != radius && dc.abs() != radius {
                    continue;
                }
                let (c, r) = (cell.0 as isize + dc, cell.1 as isize + dr);
                if map.is_blocked(c, r) {
                    continue;
                }
                let d = map
                    .cell_center((c as usize, r as usize))
                    .distance_squared(p);
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, (c as usize, r as usize)));
                }
            }
        }
        if let Some((d, _)) = best {
            let ring = (radius as f32 + 0.5) * map.cell_size;
            if d.sqrt() <= ring {
                break;
            }
        }
    }
    (best.map_or(cell, |(_, c)| c), true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cells Kei18/mapf-visualizer's plan loop reads from `line`, by its algorithm: search
    /// for the first `(x,y),` that ends within 128 characters of the cursor, then move the cursor
    /// on by the match's length (not to its end); stop when nothing matches.
    fn read_like_mapf_visualizer(line: &str) -> Vec<(usize, usize)> {
        // One match of `\((\d+),(\d+)\),` starting at `p` (our lines have no orientation).
        fn match_at(b: &[u8], p: usize) -> Option<(usize, (usize, usize))> {
            let digits = |mut i: usize| {
                let s = i;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                (i > s).then_some(i)
            };
            let num = |a: usize, z: usize| -> usize {
                std::str::from_utf8(&b[a..z]).unwrap().parse().unwrap()
            };
            if b.get(p) != Some(&b'(') {
                return None;
            }
            let x_end = digits(p + 1)?;
            (b.get(x_end) == Some(&b',')).then_some(())?;
            let y_end = digits(x_end + 1)?;
            (b.get(y_end..y_end + 2) == Some(b"),")).then_some(())?;
            Some((y_end + 2 - p, (num(p + 1, x_end), num(x_end + 1, y_end))))
        }
        if !line.contains(":(") {
            return Vec::new();
        }
        let b = line.as_bytes();
        let (mut iter, mut out) = (0, Vec::new());
        while iter < b.len() {
            let end = (iter + 128).min(b.len());
            let Some((len, cell)) = (iter..end).find_map(|p| match_at(&b[..end], p)) else {
                break;
            };
            out.push(cell);
            iter += len;
        }
        out
    }

    #[test]
    fn the_visualizers_reader_reads_every_line_back_exactly_at_any_tick() {
        let cells = vec![(0, 0), (3, 4), (9, 9), (10, 2), (123, 7), (5, 4567)];
        let ticks = [
            0,
            9,
            10,
            99,
            999,
            1000,
            9999,
            10_000,
            25_876,
            99_999,
            100_000,
            1_234_567,
            u32::MAX,
        ];
        for tick in ticks {
            let mut line = String::new();
            plan_line(&mut line, tick, cells.iter().copied());
            assert!(line.ends_with("),\n"), "{line}");
            assert_eq!(
                read_like_mapf_visualizer(line.trim_end()),
                cells,
                "tick {tick}: {line}"
            );
            // The label is the tick itself.
            let label = line.split_once(':').unwrap().0;
            assert_eq!(label.parse::<u32>().unwrap(), tick);
        }
        // Below tick 10 000 the lines are the plain format.
        let mut line = String::new();
        plan_line(&mut line, 9999, [(3, 4)].into_iter());
        assert_eq!(line, "9999:(3,4),\n");
        // What the plain format gave at tick 10 000: the first single-digit pair read twice.
        assert_eq!(
            read_like_mapf_visualizer("10000:(3,4),(5,6),"),
            vec![(3, 4), (3, 4), (5, 6)]
        );
    }

    #[test]
    fn centre_cells_are_col_row_and_clamped() {
        let map = GridMap::from_rows(&["...", ".@.", "..."], 0.5).unwrap();
        assert_eq!(plan_cell(&map, Vec2::new(1.4, 0.1)), ((2, 0), false));
        assert_eq!(plan_cell(&map, Vec2::new(0.5, 1.0)), ((1, 2), false));
        assert_eq!(plan_cell(&map, Vec2::new(-0.2, 9.0)), ((0, 2), false));
        assert_eq!(plan_cell(&map, Vec2::NAN), ((0, 0), false));
    }

    #[test]
    fn a_centre_inside_an_obstacle_goes_to_the_nearest_free_cell() {
        let map = GridMap::from_rows(&["...", ".@.", "..."], 1.0).unwrap();
        assert_eq!(plan_cell(&map, Vec2::new(1.5, 1.1)), ((1, 0), true));
        assert_eq!(plan_cell(&map, Vec2::new(1.9, 1.5)), ((2, 1), true));
        let wall = GridMap::from_rows(&["@@@@@", "@@@@@", "@@@@.", "@@@@@"], 1.0).unwrap();
        assert_eq!(plan_cell(&wall, Vec2::new(0.5, 0.5)), ((4, 2), true));
    }
}
