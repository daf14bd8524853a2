//! The static map: a MovingAI octile grid (`type octile`, `height H`, `width W`, `map`, then H rows
//! of W characters).
//!
//! Frame: cell `(col, row)` covers `[col·s, (col+1)·s] × [row·s, (row+1)·s]` in metres, where `s`
//! is the cell size. Row 0 is the first map line, so `y` grows downward on a printout of the
//! file; every process uses the same frame, so handedness never matters.

use std::fmt;
use std::path::{Path, PathBuf};

use glam::Vec2;

/// A grid cell index: `(col, row)`.
pub type Cell = (usize, usize);

/// Characters that the MovingAI format treats as passable.
const FREE_CHARS: &[char] = &['.', 'G', 'S', 'E'];
/// Characters that the MovingAI format treats as blocked.
const BLOCKED_CHARS: &[char] = &['@', 'O', 'T', 'W'];

/// Centre of `cell` on a grid of `cell_size`-metre cells whose cell (0, 0) starts at the
/// origin; metres. The one cell geometry of the runtime (the map, the robots' planning grid).
pub fn cell_center(cell_size: f32, cell: Cell) -> Vec2 {
    Vec2::new(
        (cell.0 as f32 + 0.5) * cell_size,
        (cell.1 as f32 + 0.5) * cell_size,
    )
}

/// The cell containing point `p` on a `width` × `height` grid of `cell_size`-metre cells, or
/// `None` outside it or for NaN.
pub fn cell_of(cell_size: f32, width: usize, height: usize, p: Vec2) -> Option<Cell> {
    let c = (p.x / cell_size).floor();
    let r = (p.y / cell_size).floor();
    if !(c >= 0.0 && r >= 0.0) || c as usize >= width || r as usize >= height {
        return None;
    }
    Some((c as usize, r as usize))
}

/// Largest map side; cells.
pub const MAX_SIDE: usize = 65_536;
/// Largest map; cells (the largest MovingAI and LoRR maps have about 1.2 M).
pub const MAX_CELLS: usize = 1 << 26;

/// A parsed, validated grid map.
#[derive(Clone, Debug, PartialEq)]
pub struct GridMap {
    /// Number of columns (x direction).
    pub width: usize,
    /// Number of rows (y direction).
    pub height: usize,
    /// Edge length of one cell; metres, > 0.
    pub cell_size: f32,
    /// Row-major occupancy, `blocked[row * width + col]`.
    blocked: Vec<bool>,
}

/// Why a map file could not be read.
#[derive(Debug)]
pub enum MapError {
    /// The file could not be opened or read.
    Io {
        /// The map file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The file's content is not a valid MovingAI map.
    Parse {
        /// The map file (or `<string>` for in-memory text).
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong, naming the header key where there is one.
        message: String,
    },
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapError::Io { path, source } => {
                write!(f, "map {}: cannot read: {source}", path.display())
            }
            MapError::Parse {
                path,
                line,
                message,
            } => write!(f, "map {}:{line}: {message}", path.display()),
        }
    }
}

impl std::error::Error for MapError {}

impl GridMap {
    /// Reads a MovingAI `.map` file; `cell_size` in metres (> 0).
    pub fn load(path: &Path, cell_size: f32) -> Result<Self, MapError> {
        let text = crate::text_file::read_text(path).map_err(|source| MapError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path, cell_size)
    }

    /// Parses MovingAI map text; `origin` is only used in error messages.
    pub fn parse(text: &str, origin: &Path, cell_size: f32) -> Result<Self, MapError> {
        let err = |line: usize, message: String| MapError::Parse {
            path: origin.to_path_buf(),
            line,
            message,
        };
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(err(0, format!("cell_size must be > 0 m, got {cell_size}")));
        }
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
        let mut width = None;
        let mut height = None;
        loop {
            let Some((n, line)) = lines.next() else {
                return Err(err(0, "missing `map` line before the grid".into()));
            };
            let mut words = line.split_whitespace();
            match (words.next(), words.next()) {
                (Some("type"), Some(_)) => {}
                (Some("height"), Some(v)) => {
                    height =
                        Some(v.parse::<usize>().map_err(|_| {
                            err(n, format!("key `height`: not a whole number: {v:?}"))
                        })?)
                }
                (Some("width"), Some(v)) => {
                    width =
                        Some(v.parse::<usize>().map_err(|_| {
                            err(n, format!("key `width`: not a whole number: {v:?}"))
                        })?)
                }
                (Some("map"), None) => break,
                (None, _) => {}
                _ => return Err(err(n, format!("unexpected header line {line:?}"))),
            }
        }
        let width = width.ok_or_else(|| err(0, "key `width` missing from header".into()))?;
        let height = height.ok_or_else(|| err(0, "key `height` missing from header".into()))?;
        if width == 0 || height == 0 {
            return Err(err(0, format!("map size {width}x{height} is empty")));
        }
        if width.max(height) > MAX_SIDE || width.saturating_mul(height) > MAX_CELLS {
            return Err(err(
                0,
                format!(
                    "map size {width}x{height} is too large (at most {MAX_SIDE} cells a side and {MAX_CELLS} cells)"
                ),
            ));
        }
        let mut blocked = Vec::with_capacity(width * height);
        let mut rows = 0;
        for (n, line) in lines {
            if rows == height {
                if line.trim().is_empty() {
                    continue;
                }
                return Err(err(n, format!("more than `height` = {height} grid rows")));
            }
            let chars: Vec<char> = line.chars().collect();
            if chars.len() != width {
                return Err(err(
                    n,
                    format!("grid row has {} cells, `width` is {width}", chars.len()),
                ));
            }
            for (col, c) in chars.into_iter().enumerate() {
                if FREE_CHARS.contains(&c) {
                    blocked.push(false);
                } else if BLOCKED_CHARS.contains(&c) {
                    blocked.push(true);
                } else {
                    return Err(err(
                        n,
                        format!("column {}: unknown cell character {c:?}", col + 1),
                    ));
                }
            }
            rows += 1;
        }
        if rows != height {
            return Err(err(
                0,
                format!("grid has {rows} rows, `height` is {height}"),
            ));
        }
        Ok(Self {
            width,
            height,
            cell_size,
            blocked,
        })
    }

    /// Builds a map from rows of `.`/`@` text (tests and generated scenarios).
    pub fn from_rows(rows: &[&str], cell_size: f32) -> Result<Self, MapError> {
        let text = format!(
            "type octile\nheight {}\nwidth {}\nmap\n{}\n",
            rows.len(),
            rows.first().map_or(0, |r| r.chars().count()),
            rows.join("\n")
        );
        Self::parse(&text, Path::new("<rows>"), cell_size)
    }

    /// An obstacle-free map of `width × height` cells.
    pub fn empty(width: usize, height: usize, cell_size: f32) -> Self {
        Self {
            width,
            height,
            cell_size,
            blocked: vec![false; width * height],
        }
    }

    /// True when `(col, row)` is outside the map or an obstacle.
    pub fn is_blocked(&self, col: isize, row: isize) -> bool {
        if col < 0 || row < 0 || col as usize >= self.width || row as usize >= self.height {
            return true;
        }
        self.blocked[row as usize * self.width + col as usize]
    }

    /// True when `cell` is inside the map and free.
    pub fn is_free(&self, cell: Cell) -> bool {
        !self.is_blocked(cell.0 as isize, cell.1 as isize)
    }

    /// Number of blocked cells.
    pub fn blocked_count(&self) -> usize {
        self.blocked.iter().filter(|b| **b).count()
    }

    /// Centre of `cell`; metres, world frame.
    pub fn cell_center(&self, cell: Cell) -> Vec2 {
        cell_center(self.cell_size, cell)
    }

    /// The cell containing point `p`, or `None` outside the map.
    pub fn cell_of(&self, p: Vec2) -> Option<Cell> {
        cell_of(self.cell_size, self.width, self.height, p)
    }

    /// World extent; metres.
    pub fn size_m(&self) -> Vec2 {
        Vec2::new(
            self.width as f32 * self.cell_size,
            self.height as f32 * self.cell_size,
        )
    }

    /// Obstacles as axis-aligned rectangles `(min, max)` in metres: blocked cells merged greedily,
    /// row runs first, then runs of identical spans stacked downward. The map border is not
    /// included; callers that need it add walls themselves (see [`GridMap::border_walls`]).
    pub fn obstacle_rects(&self) -> Vec<(Vec2, Vec2)> {
        let mut used = vec![false; self.width * self.height];
        let mut rects = Vec::new();
        for row in 0..self.height {
            let mut col = 0;
            while col < self.width {
                let idx = row * self.width + col;
                if !self.blocked[idx] || used[idx] {
                    col += 1;
                    continue;
                }
                let start = col;
                while col < self.width
                    && self.blocked[row * self.width + col]
                    && !used[row * self.width + col]
                {
                    col += 1;
                }
                let end = col;
                let mut bottom = row + 1;
                while bottom < self.height
                    && (start..end).all(|c| {
                        self.blocked[bottom * self.width + c] && !used[bottom * self.width + c]
                    })
                {
                    bottom += 1;
                }
                for r in row..bottom {
                    for c in start..end {
                        used[r * self.width + c] = true;
                    }
                }
                let s = self.cell_size;
                rects.push((
                    Vec2::new(start as f32 * s, row as f32 * s),
                    Vec2::new(end as f32 * s, bottom as f32 * s),
                ));
            }
        }
        rects
    }

    /// Four one-cell-thick walls just outside the map, so the border is an obstacle too.
    pub fn border_walls(&self) -> Vec<(Vec2, Vec2)> {
        let s = self.cell_size;
        let size = self.size_m();
        vec![
            (Vec2::new(-s, -s), Vec2::new(size.x + s, 0.0)),
            (Vec2::new(-s, size.y), Vec2::new(size.x + s, size.y + s)),
            (Vec2::new(-s, 0.0), Vec2::new(0.0, size.y)),
            (Vec2::new(size.x, 0.0), Vec2::new(size.x + s, size.y)),
        ]
    }

    /// Free cells of the largest 4-connected component, row-major. Tasks and spawn points are
    /// drawn from these so that every one is reachable from every other.
    pub fn largest_component(&self) -> Vec<Cell> {
        let mut label = vec![usize::MAX; self.width * self.height];
        let mut best: Vec<Cell> = Vec::new();
        for start in 0..self.width * self.height {
            if self.blocked[start] || label[start] != usize::MAX {
                continue;
            }
            let mut comp = Vec::new();
            let mut stack = vec![start];
            label[start] = start;
            while let Some(i) = stack.pop() {
                let (c, r) = ((i % self.width) as isize, (i / self.width) as isize);
                comp.push((c as usize, r as usize));
                for (dc, dr) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                    let (nc, nr) = (c + dc, r + dr);
                    if self.is_blocked(nc, nr) {
                        continue;
                    }
                    let j = nr as usize * self.width + nc as usize;
                    if label[j] == usize::MAX {
                        label[j] = start;
                        stack.push(j);
                    }
                }
            }
            if comp.len() > best.len() {
                best = comp;
            }
        }
        best.sort_by_key(|&(c, r)| (r, c));
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../maps");

    #[test]
    fn loads_the_paper_layouts_with_their_documented_obstacle_counts() {
        for (name, blocked) in [
            ("open_64.map", 560),
            ("usc_64.map", 560),
            ("compact_64.map", 800),
            ("tight_64.map", 1028),
        ] {
            let map = GridMap::load(&Path::new(SHARED).join(name), 0.5).unwrap();
            assert_eq!((map.width, map.height), (64, 64), "{name}");
            assert_eq!(map.blocked_count(), blocked, "{name}");
        }
    }

    #[test]
    fn rects_cover_exactly_the_blocked_cells() {
        let map = GridMap::load(&Path::new(SHARED).join("tight_64.map"), 0.5).unwrap();
        let rects = map.obstacle_rects();
        let area: f32 = rects.iter().map(|(a, b)| (b.x - a.x) * (b.y - a.y)).sum();
        assert!((area - map.blocked_count() as f32 * 0.25).abs() < 1e-3);
        assert!(
            rects.len() < map.blocked_count() / 2,
            "{} rects",
            rects.len()
        );
        for row in 0..map.height {
            for col in 0..map.width {
                let p = map.cell_center((col, row));
                let inside = rects
                    .iter()
                    .any(|(a, b)| p.x > a.x && p.x < b.x && p.y > a.y && p.y < b.y);
                assert_eq!(inside, !map.is_free((col, row)), "cell {col},{row}");
            }
        }
    }

    #[test]
    fn bad_header_names_the_key_and_line() {
        let e = GridMap::parse(
            "type octile\nheight x\nwidth 2\nmap\n..\n",
            Path::new("m"),
            1.0,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("m:2") && e.contains("height"), "{e}");
        let e = GridMap::parse(
            "type octile\nheight 1\nwidth 3\nmap\n..\n",
            Path::new("m"),
            1.0,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("m:5") && e.contains("width"), "{e}");
        let e = GridMap::parse(
            "type octile\nheight 1\nwidth 2\nmap\n.x\n",
            Path::new("m"),
            1.0,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("column 2"), "{e}");
        // A header that asks for more than any map: refused before anything is allocated.
        let e = GridMap::parse(
            "type octile\nheight 3000000000\nwidth 2\nmap\n..\n",
            Path::new("m"),
            1.0,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("too large") && e.contains("2x3000000000"), "{e}");
    }

    #[test]
    fn cell_of_inverts_cell_center_and_rejects_outside() {
        let map = GridMap::empty(4, 3, 0.5);
        assert_eq!(map.cell_of(map.cell_center((3, 2))), Some((3, 2)));
        assert_eq!(map.cell_of(Vec2::new(-0.1, 0.2)), None);
        assert_eq!(map.cell_of(Vec2::new(2.0, 0.2)), None);
        assert_eq!(map.cell_of(Vec2::NAN), None);
    }

    #[test]
    fn largest_component_skips_islands() {
        let map = GridMap::from_rows(&["..@.", "..@.", "@@@@"], 1.0).unwrap();
        assert_eq!(
            map.largest_component(),
            vec![(0, 0), (1, 0), (0, 1), (1, 1)]
        );
    }
}
