//! Readers of other tools' problem formats, so that a DC-MRTA scenario can start from the same
//! instance as a MAPF or lifelong-MAPF benchmark:
//!
//! - [`scen`]: MovingAI `.scen` files (the MAPF benchmark's start/goal pairs), used by the
//!   scenario key `robots.scen` for the robots' start cells;
//! - [`lorr`]: League of Robot Runners problem files (JSON naming a map, an agent file and a task
//!   file), which `dcmrta import lorr` turns into a scenario with an explicit task list.
//!
//! Every reader works in map cells `(col, row)` and leaves metres to [`crate::map::GridMap`], so
//! imported cells map to the very same cell centres as every other cell in the runtime. Every
//! error is one [`FileError`] naming the file, the 1-based line and the field.

pub mod lorr;
pub mod scen;

use std::fmt;
use std::path::{Path, PathBuf};

/// A problem with one line of an input file; `Display` gives it as one line,
/// `KIND PATH:LINE: field `FIELD`: MESSAGE`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileError {
    /// What the file is, e.g. `scen`, `tasks`, `lorr problem`.
    pub kind: &'static str,
    /// The file.
    pub path: PathBuf,
    /// 1-based line number; 0 when the problem is the whole file (e.g. it cannot be read).
    pub line: usize,
    /// The field (column or key) at fault, if one is.
    pub field: Option<String>,
    /// What is wrong, with the value found.
    pub message: String,
}

impl FileError {
    /// Reads the whole file at `path`; a failure is a `kind` error naming it.
    pub fn read(kind: &'static str, path: &std::path::Path) -> Result<String, Self> {
        crate::text_file::read_text(path)
            .map_err(|e| Self::at(kind, path, 0, None, format!("cannot read: {e}")))
    }

    /// An error at `line` of `path` about `field`.
    pub fn at(
        kind: &'static str,
        path: impl Into<PathBuf>,
        line: usize,
        field: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            kind,
            path: path.into(),
            line,
            field: field.map(str::to_owned),
            message: message.into(),
        }
    }
}

/// A parsed line-oriented input file (`.scen`, task lists): where it came from (for errors)
/// and its entries in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct LineFile<E> {
    /// The file (for errors).
    pub path: PathBuf,
    /// The entries, in file order.
    pub entries: Vec<E>,
}

/// One line-oriented format: what an entry is and how the file's text becomes entries.
pub trait LineFormat: Sized {
    /// What the file is, in errors (`scen`, `tasks`).
    const KIND: &'static str;

    /// The entries of `text`; `reader` names the file, line and field in errors.
    fn parse_entries(text: &str, reader: &LineReader) -> Result<Vec<Self>, FileError>;
}

impl<E: LineFormat> LineFile<E> {
    /// Reads and parses the file at `path`.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        let text = FileError::read(E::KIND, path)?;
        Self::parse(&text, path)
    }

    /// Parses the text of a file; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, FileError> {
        let entries = E::parse_entries(text, &LineReader::new(E::KIND, path))?;
        Ok(Self {
            path: path.to_path_buf(),
            entries,
        })
    }
}

/// The line-by-line reading the text formats share: errors that name the file, the line and
/// the field, and the whole numbers of cell coordinates.
#[derive(Clone, Copy, Debug)]
pub struct LineReader<'a> {
    kind: &'static str,
    path: &'a Path,
}

impl<'a> LineReader<'a> {
    /// A reader of the `kind` file at `path`.
    pub fn new(kind: &'static str, path: &'a Path) -> Self {
        Self { kind, path }
    }

    /// An error at `line` about `field`.
    pub fn err(&self, line: usize, field: Option<&str>, message: String) -> FileError {
        FileError::at(self.kind, self.path, line, field, message)
    }

    /// `value` of `field` at `line` as a whole number.
    pub fn whole(&self, line: usize, field: &str, value: &str) -> Result<usize, FileError> {
        value
            .trim()
            .parse::<usize>()
            .map_err(|_| self.err(line, Some(field), format!("not a whole number: {value:?}")))
    }
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.kind, self.path.display())?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for FileError {}
