//! Complete distance fields of task origins as files, written once by the world of a run and
//! mapped read-only by every robot process: the path distance from anywhere to a task's origin
//! is map knowledge, the same for every robot, so it is searched once per task instead of once
//! per task and robot process.
//!
//! A field file lives in the run's private folder (`fields/`, on tmpfs: shared memory), named by
//! the origin's `f32` bits ([`file_name`]). It is a 32-byte header — the magic `DCMRTAF1`, the
//! grid's width and height, the `f32` bits of its planning radius, cell size and the origin's x
//! and y, little-endian — then one `f32` per cell, row-major: the field's distance, `+inf` where
//! no path reaches. The writer writes a temporary file and renames it, so a reader sees a whole
//! file or none; a file removed while mapped stays readable to whoever mapped it.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use super::{DistanceField, PlanningGrid};

/// The first eight bytes of a field file.
pub const MAGIC: [u8; 8] = *b"DCMRTAF1";

/// Bytes before the distances.
pub const HEADER_BYTES: usize = 32;

/// The file name of `origin`'s field: its coordinates' `f32` bits in hex.
pub fn file_name(origin: [f32; 2]) -> String {
    format!(
        "{:08x}-{:08x}.field",
        origin[0].to_bits(),
        origin[1].to_bits()
    )
}

fn header(grid: &PlanningGrid, origin: [f32; 2]) -> [u8; HEADER_BYTES] {
    let mut h = [0u8; HEADER_BYTES];
    h[..8].copy_from_slice(&MAGIC);
    let words = [
        grid.width() as u32,
        grid.height() as u32,
        grid.radius().to_bits(),
        grid.cell_size().to_bits(),
        origin[0].to_bits(),
        origin[1].to_bits(),
    ];
    for (k, w) in words.iter().enumerate() {
        h[8 + 4 * k..12 + 4 * k].copy_from_slice(&w.to_le_bytes());
    }
    h
}

/// Searches `origin`'s whole field on `grid` and writes it into `dir` (atomically: a
/// temporary file, then a rename). Returns the file's path; `Ok(None)` where the grid has no
/// free cell.
pub fn write(dir: &Path, grid: &PlanningGrid, origin: [f32; 2]) -> io::Result<Option<PathBuf>> {
    let Some(mut field) = DistanceField::new(grid, origin) else {
        return Ok(None);
    };
    field.complete(grid);
    let name = file_name(origin);
    let path = dir.join(&name);
    let tmp = dir.join(format!(".{name}.tmp"));
    let mut bytes = Vec::with_capacity(HEADER_BYTES + 4 * grid.width() * grid.height());
    bytes.extend_from_slice(&header(grid, origin));
    for d in field.values() {
        bytes.extend_from_slice(&d.to_le_bytes());
    }
    // Owner only, as every file of a run (the run's folder is the owner's alone as well).
    let mut f = std::os::unix::fs::OpenOptionsExt::mode(
        std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true),
        0o600,
    )
    .open(&tmp)?;
    f.write_all(&bytes)?;
    drop(f);
    std::fs::rename(&tmp, &path)?;
    Ok(Some(path))
}

/// A field file mapped read-only: the distances of every cell.
#[derive(Debug)]
pub struct MappedField {
    ptr: *const u8,
    len: usize,
    cells: usize,
}

// SAFETY: the mapping is read-only and private to this value; nothing writes through it.
unsafe impl Send for MappedField {}
// SAFETY: as above: shared reads of immutable memory.
unsafe impl Sync for MappedField {}

/// Why a field file could not be used.
#[derive(Debug)]
pub enum SharedFieldError {
    /// Opening, reading its size or mapping it failed.
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The file is not the field of this origin on this grid.
    Mismatch {
        /// The file.
        path: PathBuf,
        /// What differs.
        what: &'static str,
    },
}

impl std::fmt::Display for SharedFieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "field file {}: {source}", path.display()),
            Self::Mismatch { path, what } => write!(
                f,
                "field file {}: {what} differs from this robot's planning grid and origin",
                path.display()
            ),
        }
    }
}

impl std::error::Error for SharedFieldError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Mismatch { .. } => None,
        }
    }
}

impl MappedField {
    /// Maps `origin`'s field file from `dir`, checked against `grid` and `origin`; `Ok(None)`
    /// when there is no such file (not written yet, or already removed).
    pub fn open(
        dir: &Path,
        grid: &PlanningGrid,
        origin: [f32; 2],
    ) -> Result<Option<Self>, SharedFieldError> {
        let path = dir.join(file_name(origin));
        let io = |source| SharedFieldError::Io {
            path: path.clone(),
            source,
        };
        let file = match File::open(&path) {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(e)),
        };
        let cells = grid.width() * grid.height();
        let len = HEADER_BYTES + 4 * cells;
        let size = file.metadata().map_err(io)?.len();
        if size != len as u64 {
            return Err(SharedFieldError::Mismatch {
                path,
                what: "the file size",
            });
        }
        // SAFETY: a read-only private mapping of `len` bytes of a regular file of that size;
        // the writer never modifies a file after renaming it into place (it only removes it,
        // which leaves existing mappings intact).
        let ptr = unsafe {
            use std::os::fd::AsRawFd;
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ,
                libc::MAP_PRIVATE,
                file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            return Err(io(io::Error::last_os_error()));
        }
        let mapped = Self {
            ptr: ptr as *const u8,
            len,
            cells,
        };
        // SAFETY: the first HEADER_BYTES of the mapping.
        let head = unsafe { std::slice::from_raw_parts(mapped.ptr, HEADER_BYTES) };
        let want = header(grid, origin);
        let what = if head[..8] != want[..8] {
            Some("the magic")
        } else if head[8..16] != want[8..16] {
            Some("the grid size")
        } else if head[16..24] != want[16..24] {
            Some("the planning radius or cell size")
        } else if head[24..32] != want[24..32] {
            Some("the origin")
        } else {
            None
        };
        match what {
            Some(what) => Err(SharedFieldError::Mismatch { path, what }),
            None => Ok(Some(mapped)),
        }
    }

    /// The distance of cell `i` (row-major); +inf past the grid.
    pub fn get(&self, i: usize) -> f32 {
        if i >= self.cells {
            return f32::INFINITY;
        }
        // SAFETY: within the mapping; page-aligned base + 32-byte header keeps `f32`s aligned.
        let bytes = unsafe { std::slice::from_raw_parts(self.ptr.add(HEADER_BYTES + 4 * i), 4) };
        f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]])
    }
}

impl Drop for MappedField {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `open`, unmapped once.
        unsafe {
            libc::munmap(self.ptr as *mut libc::c_void, self.len);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::GridMap;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dcmrta-fields-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_mapped_field_answers_as_the_searched_one_and_a_wrong_file_is_named() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../maps/warehouse-10-20-10-2-1.map");
        let map = GridMap::load(&path, 0.5).unwrap();
        let g = PlanningGrid::new(&map, 0.2);
        let dir = scratch("roundtrip");
        let origin = [20.25, 10.75];
        assert!(
            MappedField::open(&dir, &g, origin).unwrap().is_none(),
            "none yet"
        );
        let file = write(&dir, &g, origin).unwrap().unwrap();
        let mode = std::os::unix::fs::PermissionsExt::mode(&file.metadata().unwrap().permissions());
        assert_eq!(mode & 0o777, 0o600, "owner only");
        let mapped = DistanceField::shared(MappedField::open(&dir, &g, origin).unwrap().unwrap());
        let mut mapped = mapped;
        let mut lazy = DistanceField::new(&g, origin).unwrap();
        let mut k = 11usize;
        for _ in 0..300 {
            k = (k * 7919 + 13) % (g.width() * g.height());
            let p = [
                (k % g.width()) as f32 * 0.5 + 0.21,
                (k / g.width()) as f32 * 0.5 + 0.33,
            ];
            assert_eq!(
                mapped.distance_from(&g, p).to_bits(),
                lazy.distance_from(&g, p).to_bits(),
                "{p:?}"
            );
        }
        // Another grid or origin: refused, naming the file and what differs.
        let other = PlanningGrid::new(&map, 0.24);
        let e = MappedField::open(&dir, &other, origin)
            .unwrap_err()
            .to_string();
        assert!(e.contains("planning radius") && e.contains(".field"), "{e}");
        std::fs::copy(dir.join(file_name(origin)), dir.join(file_name([1.0, 2.0]))).unwrap();
        let e = MappedField::open(&dir, &g, [1.0, 2.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("the origin"), "{e}");
        std::fs::write(dir.join(file_name([3.0, 4.0])), b"short").unwrap();
        let e = MappedField::open(&dir, &g, [3.0, 4.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("file size"), "{e}");
        // A removed file stays readable where mapped.
        let kept = MappedField::open(&dir, &g, origin).unwrap().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let i = g.width() * 5 + 7;
        assert_eq!(kept.get(i).to_bits(), {
            let mut f = DistanceField::new(&g, origin).unwrap();
            f.complete(&g);
            f.values()[i].to_bits()
        });
    }
}
