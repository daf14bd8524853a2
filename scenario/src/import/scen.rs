//! MovingAI `.scen` files: the start/goal pairs of the MAPF benchmark
//! (<https://movingai.com/benchmarks/formats.html>).
//!
//! ```text
//! version 1
//! bucket <TAB> map <TAB> map_width <TAB> map_height <TAB> start_x <TAB> start_y <TAB> goal_x <TAB> goal_y <TAB> optimal_length
//! ```
//!
//! One agent per line after the `version` line, fields separated by tabs (or, in files without
//! tabs, by spaces). `x` is the column and `y` the row of a cell, origin top-left, which is the
//! runtime's cell `(col, row)`: a start `(x, y)` becomes the centre of cell `(x, y)`
//! ([`GridMap::cell_center`]). The scenario key `robots.scen` takes the first `robots.count`
//! starts of a file ([`Scen::starts_on`]); goals are parsed but not used for pickup-and-delivery.

use std::fmt::Write as _;

use crate::import::{FileError, LineFile, LineFormat, LineReader};
use crate::map::{Cell, GridMap};

/// The kind named in errors.
const KIND: &str = "scen";
/// The fields of a line, in order.
const FIELDS: [&str; 9] = [
    "bucket",
    "map",
    "map_width",
    "map_height",
    "start_x",
    "start_y",
    "goal_x",
    "goal_y",
    "optimal_length",
];

/// One agent of a `.scen` file.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenEntry {
    /// 1-based line in the file (for errors).
    pub line: usize,
    /// Difficulty bucket.
    pub bucket: u32,
    /// The map's file name as the file gives it (not checked; the size is).
    pub map: String,
    /// Columns of the map the file was made for.
    pub map_width: usize,
    /// Rows of the map the file was made for.
    pub map_height: usize,
    /// Start cell `(col, row)` = `(start_x, start_y)`.
    pub start: Cell,
    /// Goal cell `(col, row)` = `(goal_x, goal_y)`.
    pub goal: Cell,
    /// Length of an optimal path from start to goal; cells (octile distance in the benchmark).
    pub optimal_length: f64,
}

/// A parsed `.scen` file: its agents in file order.
pub type Scen = LineFile<ScenEntry>;

impl LineFormat for ScenEntry {
    const KIND: &'static str = KIND;

    fn parse_entries(text: &str, reader: &LineReader) -> Result<Vec<Self>, FileError> {
        let err =
            |line: usize, field: Option<&str>, message: String| reader.err(line, field, message);
        let mut entries = Vec::new();
        let mut seen_data = false;
        for (i, raw) in text.lines().enumerate() {
            let n = i + 1;
            let line = raw.trim_end_matches(['\r', '\n']);
            if line.trim().is_empty() {
                continue;
            }
            if !seen_data && entries.is_empty() && line.trim_start().starts_with("version") {
                let v = line.trim_start()["version".len()..].trim();
                if v.parse::<f64>().is_err() {
                    return Err(err(n, Some("version"), format!("not a number: {v:?}")));
                }
                seen_data = true;
                continue;
            }
            seen_data = true;
            let fields: Vec<&str> = if line.contains('\t') {
                line.split('\t').collect()
            } else {
                line.split_whitespace().collect()
            };
            if fields.len() != FIELDS.len() {
                return Err(err(
                    n,
                    None,
                    format!(
                        "expected {} fields ({}), found {}",
                        FIELDS.len(),
                        FIELDS.join(" "),
                        fields.len()
                    ),
                ));
            }
            let whole = |k: usize| reader.whole(n, FIELDS[k], fields[k]);
            let optimal_length = fields[8]
                .trim()
                .parse::<f64>()
                .map_err(|_| err(n, Some(FIELDS[8]), format!("not a number: {:?}", fields[8])))?;
            entries.push(ScenEntry {
                line: n,
                bucket: whole(0)? as u32,
                map: fields[1].trim().to_owned(),
                map_width: whole(2)?,
                map_height: whole(3)?,
                start: (whole(4)?, whole(5)?),
                goal: (whole(6)?, whole(7)?),
                optimal_length,
            });
        }
        Ok(entries)
    }
}

impl Scen {
    /// The start cells of the first `count` agents, checked against `map`: the file has that
    /// many agents, its map size is `map`'s, every start is a free cell of the map's largest
    /// connected free region (where tasks are; see [`GridMap::largest_component`]), no two
    /// starts share a cell, and no two robots of radius `radius_m` would overlap.
    pub fn starts_on(
        &self,
        map: &GridMap,
        count: usize,
        radius_m: f32,
    ) -> Result<Vec<Cell>, FileError> {
        let err = |line: usize, field: Option<&str>, message: String| {
            FileError::at(KIND, &self.path, line, field, message)
        };
        if self.entries.len() < count {
            return Err(err(
                0,
                None,
                format!(
                    "has {} agents, robots.count asks for {count}",
                    self.entries.len()
                ),
            ));
        }
        let mut reachable = vec![false; map.width * map.height];
        for (c, r) in map.largest_component() {
            reachable[r * map.width + c] = true;
        }
        let mut taken: Vec<Option<usize>> = vec![None; map.width * map.height];
        let mut out: Vec<Cell> = Vec::with_capacity(count);
        for e in &self.entries[..count] {
            if e.map_width != map.width {
                return Err(err(
                    e.line,
                    Some("map_width"),
                    format!("is {}, the map has {} columns", e.map_width, map.width),
                ));
            }
            if e.map_height != map.height {
                return Err(err(
                    e.line,
                    Some("map_height"),
                    format!("is {}, the map has {} rows", e.map_height, map.height),
                ));
            }
            let (x, y) = e.start;
            if x >= map.width {
                return Err(err(
                    e.line,
                    Some("start_x"),
                    format!("{x} is outside the map's columns 0..{}", map.width),
                ));
            }
            if y >= map.height {
                return Err(err(
                    e.line,
                    Some("start_y"),
                    format!("{y} is outside the map's rows 0..{}", map.height),
                ));
            }
            if !map.is_free(e.start) {
                return Err(err(
                    e.line,
                    Some("start_x"),
                    format!("start ({x}, {y}) is a blocked cell of the map"),
                ));
            }
            let idx = y * map.width + x;
            if !reachable[idx] {
                return Err(err(
                    e.line,
                    Some("start_x"),
                    format!(
                        "start ({x}, {y}) is free but not connected to the map's largest free region, where the tasks are"
                    ),
                ));
            }
            if let Some(other) = taken[idx] {
                return Err(err(
                    e.line,
                    Some("start_x"),
                    format!("start ({x}, {y}) is also the start on line {other}"),
                ));
            }
            taken[idx] = Some(e.line);
            out.push(e.start);
        }
        // Distinct cells are a cell apart; robots wider than a cell could still overlap.
        if 2.0 * radius_m > map.cell_size {
            let min_d_sq = (2.0 * radius_m).powi(2);
            for i in 0..out.len() {
                for j in 0..i {
                    let d = map
                        .cell_center(out[i])
                        .distance_squared(map.cell_center(out[j]));
                    if d < min_d_sq {
                        return Err(err(
                            self.entries[i].line,
                            Some("start_x"),
                            format!(
                                "robots of radius {radius_m} m starting here and on line {} would overlap",
                                self.entries[j].line
                            ),
                        ));
                    }
                }
            }
        }
        Ok(out)
    }
}

/// Renders a `.scen` file for `map_name` (`width × height` cells) with one agent per
/// `(start, goal, optimal_length)`, bucket 0.
pub fn render(map_name: &str, width: usize, height: usize, agents: &[(Cell, Cell, f64)]) -> String {
    let mut s = String::from("version 1\n");
    for &(start, goal, len) in agents {
        let _ = writeln!(
            s,
            "0\t{map_name}\t{width}\t{height}\t{}\t{}\t{}\t{}\t{len}",
            start.0, start.1, goal.0, goal.1
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn map() -> GridMap {
        GridMap::from_rows(&["....", ".@..", "..@@", "...@"], 0.5).unwrap()
    }

    fn scen(body: &str) -> Result<Scen, FileError> {
        Scen::parse(body, Path::new("a.scen"))
    }

    #[test]
    fn starts_are_col_row_in_file_order() {
        let s = scen("version 1\n0\tm.map\t4\t4\t3\t0\t0\t0\t3\n0\tm.map\t4\t4\t0\t3\t1\t1\t2.5\n")
            .unwrap();
        assert_eq!(s.starts_on(&map(), 2, 0.125).unwrap(), vec![(3, 0), (0, 3)]);
        assert_eq!(s.starts_on(&map(), 1, 0.125).unwrap(), vec![(3, 0)]);
        assert_eq!(s.entries[1].optimal_length, 2.5);
        assert_eq!(s.entries[1].line, 3);
    }

    #[test]
    fn files_without_version_or_tabs_are_read() {
        let s = scen("0 m.map 4 4 1 0 0 0 1\n").unwrap();
        assert_eq!(s.entries[0].start, (1, 0));
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let e = scen("version 1\n0\tm.map\t4\t4\tx\t0\t0\t0\t3\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "scen a.scen:2: field `start_x`: not a whole number: \"x\""
        );
        let e = scen("version 1\n0\tm.map\t4\t4\t0\t0\t0\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("scen a.scen:2: expected 9 fields"), "{e}");
        let check = |body: &str, count: usize| {
            scen(body)
                .unwrap()
                .starts_on(&map(), count, 0.125)
                .unwrap_err()
                .to_string()
        };
        let e = check("version 1\n0\tm.map\t5\t4\t0\t0\t0\t0\t0\n", 1);
        assert!(
            e.starts_with("scen a.scen:2: field `map_width`: is 5, the map has 4"),
            "{e}"
        );
        let e = check("version 1\n0\tm.map\t4\t4\t1\t1\t0\t0\t0\n", 1);
        assert!(
            e.contains("a.scen:2: field `start_x`") && e.contains("blocked"),
            "{e}"
        );
        let e = check("version 1\n\n0\tm.map\t4\t4\t0\t9\t0\t0\t0\n", 1);
        assert!(e.contains("a.scen:3: field `start_y`: 9 is outside"), "{e}");
        let e = check("version 1\n0\tm.map\t4\t4\t0\t0\t0\t0\t0\n", 2);
        assert_eq!(e, "scen a.scen: has 1 agents, robots.count asks for 2");
        let e = check(
            "version 1\n0\tm.map\t4\t4\t0\t0\t0\t0\t0\n0\tm.map\t4\t4\t0\t0\t1\t0\t1\n",
            2,
        );
        assert!(
            e.contains(":3:") && e.contains("also the start on line 2"),
            "{e}"
        );
    }

    #[test]
    fn islands_and_overlaps_are_refused() {
        // Column 3 of the top two rows is an island, cut off by the wall in column 2.
        let m = GridMap::from_rows(&["..@.", "..@.", "@@@@"], 1.0).unwrap();
        let s = scen("0 m 4 3 3 0 0 0 0\n").unwrap();
        let e = s.starts_on(&m, 1, 0.125).unwrap_err().to_string();
        assert!(e.contains("largest free region"), "{e}");
        let s = scen("0 m 4 4 0 0 0 0 0\n0 m 4 4 1 0 0 0 0\n").unwrap();
        let e = s.starts_on(&map(), 2, 0.3).unwrap_err().to_string();
        assert!(e.contains(":2:") && e.contains("overlap"), "{e}");
    }

    #[test]
    fn render_parses_back() {
        let text = render(
            "m.map",
            4,
            4,
            &[((3, 0), (3, 0), 0.0), ((0, 3), (1, 0), 4.0)],
        );
        let s = scen(&text).unwrap();
        assert_eq!(s.starts_on(&map(), 2, 0.125).unwrap(), vec![(3, 0), (0, 3)]);
        assert_eq!(s.entries[1].goal, (1, 0));
    }
}
