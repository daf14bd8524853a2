//! An explicit task list, the scenario key `tasks.file`: a CSV file of pickup-and-delivery tasks
//! given as map cells, used instead of the generated stream (`crate::task_stream::generate`).
//!
//! ```text
//! # comments and blank lines are skipped
//! origin_col,origin_row,destination_col,destination_row,release_s
//! 3,4,10,12,0
//! 7,1,2,30,12.5
//! ```
//!
//! The header is required; `release_s` may be left out of it (every task then has release time
//! 0) or left empty on a line (0). Task ids are the data lines' order, from 0. Origins and
//! destinations are cells `(col, row)` of free cells in the map's largest connected free region;
//! a task's points are the centres of its cells ([`GridMap::cell_center`]), as for generated
//! tasks. Origin and destination may be the same cell (a single visit: the task is delivered the
//! tick after its pickup). Release times are seconds of simulated time, ≥ 0 and non-decreasing
//! in id order: the window releases tasks in id order, a task no earlier than the first tick
//! whose time is ≥ its `release_s` (the world's task book releases it then).

use std::fmt::Write as _;

use crate::import::{FileError, LineFile, LineFormat, LineReader};
use crate::map::{Cell, GridMap};
use crate::task_stream::TaskSpec;

/// The kind named in errors.
const KIND: &str = "tasks";
/// The columns, in order; the last may be missing from the header.
pub const COLUMNS: [&str; 5] = [
    "origin_col",
    "origin_row",
    "destination_col",
    "destination_row",
    "release_s",
];

/// One line of a task list.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskEntry {
    /// 1-based line in the file (for errors).
    pub line: usize,
    /// Pickup cell `(col, row)`.
    pub origin: Cell,
    /// Delivery cell `(col, row)`.
    pub destination: Cell,
    /// Earliest release into the open window; seconds, ≥ 0.
    pub release_s: f64,
}

/// A parsed task list: its tasks by id.
pub type TaskList = LineFile<TaskEntry>;

impl LineFormat for TaskEntry {
    const KIND: &'static str = KIND;

    fn parse_entries(text: &str, reader: &LineReader) -> Result<Vec<Self>, FileError> {
        let err =
            |line: usize, field: Option<&str>, message: String| reader.err(line, field, message);
        let mut columns = None;
        let mut entries = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let n = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let Some(ncols) = columns else {
                let full = COLUMNS.join(",");
                let short = COLUMNS[..4].join(",");
                let header = fields.join(",");
                if header != full && header != short {
                    return Err(err(
                        n,
                        None,
                        format!("the header must be `{full}` (release_s optional), got `{line}`"),
                    ));
                }
                columns = Some(fields.len());
                continue;
            };
            if fields.len() != ncols {
                return Err(err(
                    n,
                    None,
                    format!(
                        "expected {ncols} fields as in the header, found {}",
                        fields.len()
                    ),
                ));
            }
            let whole = |k: usize| reader.whole(n, COLUMNS[k], fields[k]);
            let release_s = match fields.get(4) {
                None | Some(&"") => 0.0,
                Some(v) => match v.parse::<f64>() {
                    Ok(t) if t.is_finite() && t >= 0.0 => t,
                    _ => {
                        return Err(err(
                            n,
                            Some(COLUMNS[4]),
                            format!("must be a number of seconds >= 0, got {v:?}"),
                        ));
                    }
                },
            };
            if let Some(prev) = entries.last().map(|e: &TaskEntry| e.release_s)
                && release_s < prev
            {
                return Err(err(
                    n,
                    Some(COLUMNS[4]),
                    format!(
                        "{release_s} is earlier than the previous task's {prev}; release times must not decrease"
                    ),
                ));
            }
            entries.push(TaskEntry {
                line: n,
                origin: (whole(0)?, whole(1)?),
                destination: (whole(2)?, whole(3)?),
                release_s,
            });
        }
        if columns.is_none() {
            return Err(err(0, None, "no header line".into()));
        }
        Ok(entries)
    }
}

impl TaskList {
    /// The first `count` tasks as [`TaskSpec`]s on `map`, checked: the file has that many, every
    /// cell is inside the map, free and in its largest connected free region.
    pub fn specs_on(&self, map: &GridMap, count: usize) -> Result<Vec<TaskSpec>, FileError> {
        let err = |line: usize, field: Option<&str>, message: String| {
            FileError::at(KIND, &self.path, line, field, message)
        };
        if self.entries.len() < count {
            return Err(err(
                0,
                None,
                format!(
                    "has {} tasks, tasks.count asks for {count}",
                    self.entries.len()
                ),
            ));
        }
        let mut reachable = vec![false; map.width * map.height];
        for (c, r) in map.largest_component() {
            reachable[r * map.width + c] = true;
        }
        let check = |e: &TaskEntry, cell: Cell, cols: [&str; 2]| -> Result<(), FileError> {
            let (c, r) = cell;
            if c >= map.width {
                return Err(err(
                    e.line,
                    Some(cols[0]),
                    format!("{c} is outside the map's columns 0..{}", map.width),
                ));
            }
            if r >= map.height {
                return Err(err(
                    e.line,
                    Some(cols[1]),
                    format!("{r} is outside the map's rows 0..{}", map.height),
                ));
            }
            if !map.is_free(cell) {
                return Err(err(
                    e.line,
                    Some(cols[0]),
                    format!("cell ({c}, {r}) is a blocked cell of the map"),
                ));
            }
            if !reachable[r * map.width + c] {
                return Err(err(
                    e.line,
                    Some(cols[0]),
                    format!(
                        "cell ({c}, {r}) is free but not connected to the map's largest free region, where the robots are"
                    ),
                ));
            }
            Ok(())
        };
        self.entries[..count]
            .iter()
            .enumerate()
            .map(|(id, e)| {
                check(e, e.origin, [COLUMNS[0], COLUMNS[1]])?;
                check(e, e.destination, [COLUMNS[2], COLUMNS[3]])?;
                Ok(TaskSpec {
                    id: id as u32,
                    origin: map.cell_center(e.origin),
                    destination: map.cell_center(e.destination),
                    release_s: e.release_s,
                })
            })
            .collect()
    }
}

/// Renders a task list of `(origin, destination, release_s)` tasks, with a comment line on top.
pub fn render(comment: &str, tasks: &[(Cell, Cell, f64)]) -> String {
    let mut s = String::new();
    for line in comment.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let _ = writeln!(s, "{}", COLUMNS.join(","));
    for &(o, d, t) in tasks {
        let _ = writeln!(s, "{},{},{},{},{t}", o.0, o.1, d.0, d.1);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn map() -> GridMap {
        GridMap::from_rows(&["....", ".@..", "....", "@@@."], 0.5).unwrap()
    }

    fn list(body: &str) -> Result<TaskList, FileError> {
        TaskList::parse(body, Path::new("t.csv"))
    }

    #[test]
    fn cells_become_cell_centres_in_id_order() {
        let l = list("# x\norigin_col,origin_row,destination_col,destination_row,release_s\n0,0,3,3,0\n2,2,2,2,\n1,0,0,2,4.5\n")
            .unwrap();
        let s = l.specs_on(&map(), 3).unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(
            (s[0].id, s[0].origin, s[0].destination),
            (0, map().cell_center((0, 0)), map().cell_center((3, 3)))
        );
        assert_eq!(s[1].origin, s[1].destination);
        assert_eq!((s[1].release_s, s[2].release_s), (0.0, 4.5));
        assert_eq!(l.specs_on(&map(), 1).unwrap().len(), 1);
    }

    #[test]
    fn release_column_is_optional() {
        let l = list("origin_col,origin_row,destination_col,destination_row\n0,0,3,3\n").unwrap();
        assert_eq!(l.entries[0].release_s, 0.0);
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let e = list("origin,destination\n").unwrap_err().to_string();
        assert!(e.starts_with("tasks t.csv:1: the header must be"), "{e}");
        let h = "origin_col,origin_row,destination_col,destination_row,release_s\n";
        let e = list(&format!("{h}0,0,3,x,0\n")).unwrap_err().to_string();
        assert_eq!(
            e,
            "tasks t.csv:2: field `destination_row`: not a whole number: \"x\""
        );
        let e = list(&format!("{h}0,0,3,3,5\n0,0,3,3,1\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t.csv:3: field `release_s`") && e.contains("must not decrease"),
            "{e}"
        );
        let e = list(&format!("{h}0,0,3,3,-1\n")).unwrap_err().to_string();
        assert!(e.contains("field `release_s`: must be a number"), "{e}");
        let e = list(&format!("{h}0,0,3\n")).unwrap_err().to_string();
        assert!(e.contains("t.csv:2: expected 5 fields"), "{e}");
        let on = |body: &str, n: usize| {
            list(&format!("{h}{body}"))
                .unwrap()
                .specs_on(&map(), n)
                .unwrap_err()
                .to_string()
        };
        let e = on("1,1,0,0,0\n", 1);
        assert!(
            e.contains("t.csv:2: field `origin_col`") && e.contains("blocked"),
            "{e}"
        );
        let e = on("0,0,4,0,0\n", 1);
        assert!(e.contains("field `destination_col`: 4 is outside"), "{e}");
        let e = on("0,0,0,0,0\n", 2);
        assert_eq!(e, "tasks t.csv: has 1 tasks, tasks.count asks for 2");
    }

    #[test]
    fn render_parses_back() {
        let text = render(
            "from a test",
            &[((0, 0), (3, 3), 0.0), ((2, 2), (0, 2), 1.5)],
        );
        let l = list(&text).unwrap();
        assert_eq!(l.entries.len(), 2);
        assert_eq!(
            (
                l.entries[1].origin,
                l.entries[1].destination,
                l.entries[1].release_s
            ),
            ((2, 2), (0, 2), 1.5)
        );
    }
}
