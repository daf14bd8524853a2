//! The CSV files this program writes, read back for plotting: one header line, comma-separated
//! fields without quoting, one record per line. Errors name the file, the line and the column.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};

/// A CSV file: its header and its records, with their line numbers for error messages.
#[derive(Clone, Debug)]
pub struct Table {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    /// Reads and parses `path`.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(path, &text)
    }

    /// Parses `text`, naming `path` in errors. Blank lines are skipped; a record with another
    /// number of fields than the header is an error.
    pub fn parse(path: impl Into<PathBuf>, text: &str) -> Result<Self> {
        let path = path.into();
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, head)) = lines.next() else {
            bail!("{}: empty file, expected a header line", path.display());
        };
        let header: Vec<String> = head.split(',').map(|h| h.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (i, line) in lines {
            let fields: Vec<String> = line.split(',').map(|f| f.trim().to_string()).collect();
            if fields.len() != header.len() {
                bail!(
                    "{}:{}: {} fields, the header has {}",
                    path.display(),
                    i + 1,
                    fields.len(),
                    header.len()
                );
            }
            rows.push((i + 1, fields));
        }
        Ok(Self { path, header, rows })
    }

    /// The file read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The column names.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no records.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Whether the header has column `name`.
    pub fn has(&self, name: &str) -> bool {
        self.header.iter().any(|h| h == name)
    }

    /// The index of column `name`; an error naming the file and the header if there is none.
    pub fn column(&self, name: &str) -> Result<usize> {
        self.header.iter().position(|h| h == name).with_context(|| {
            format!(
                "{}: no column `{name}` (the header is `{}`)",
                self.path.display(),
                self.header.join(",")
            )
        })
    }

    /// Field `col` of record `row` as text.
    pub fn text(&self, row: usize, col: usize) -> &str {
        &self.rows[row].1[col]
    }

    /// Field `col` of record `row` as a number; `None` when the field is empty. `NaN` (an
    /// interval of a single run) parses as NaN.
    pub fn number(&self, row: usize, col: usize) -> Result<Option<f64>> {
        let (line, fields) = &self.rows[row];
        let f = fields[col].as_str();
        if f.is_empty() {
            return Ok(None);
        }
        f.parse::<f64>().map(Some).with_context(|| {
            format!(
                "{}:{line}: column `{}`: `{f}` is not a number",
                self.path.display(),
                self.header[col]
            )
        })
    }

    /// [`Table::number`], where an empty field is an error too.
    pub fn required(&self, row: usize, col: usize) -> Result<f64> {
        self.number(row, col)?.with_context(|| {
            format!(
                "{}:{}: column `{}` is empty",
                self.path.display(),
                self.rows[row].0,
                self.header[col]
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_numbers_empties_and_nan() {
        let t = Table::parse("t.csv", "a,b,c\n1,,NaN\n\n2.5,3,4\n").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.number(0, 0).unwrap(), Some(1.0));
        assert_eq!(t.number(0, 1).unwrap(), None);
        assert!(t.number(0, 2).unwrap().unwrap().is_nan());
        assert_eq!(t.required(1, 1).unwrap(), 3.0);
        let e = t.required(0, 1).unwrap_err().to_string();
        assert!(e.contains("t.csv:2") && e.contains("`b`"), "{e}");
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = Table::parse("t.csv", "a,b\n1,2\n3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.csv:3"), "{e}");
        let t = Table::parse("t.csv", "a,b\n1,x\n").unwrap();
        let e = t.number(0, 1).unwrap_err().to_string();
        assert!(e.contains("t.csv:2") && e.contains("`x`"), "{e}");
        let e = t.column("c").unwrap_err().to_string();
        assert!(e.contains("`c`") && e.contains("a,b"), "{e}");
        assert!(Table::parse("t.csv", "\n").is_err());
    }
}
