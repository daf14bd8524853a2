//! Reading an input file as text, bounded: a scenario, map, `.scen`, task list or LoRR file is
//! read only if it is a regular file (or a pipe) and at most [`MAX_TEXT_BYTES`] long, so a path
//! such as `/dev/zero` is refused at once instead of being read forever.

use std::io::{self, Read as _};
use std::os::unix::fs::FileTypeExt as _;
use std::path::Path;

/// The largest input file read; bytes. The largest maps the runtime takes
/// ([`crate::map::MAX_CELLS`] cells, one byte each plus line ends) fit.
pub const MAX_TEXT_BYTES: u64 = 1 << 27;

/// The text of `path`: an error (with the system's reason, or why the file is refused) if it
/// cannot be opened, is a device or a folder, is longer than [`MAX_TEXT_BYTES`] or is not UTF-8.
pub fn read_text(path: &Path) -> io::Result<String> {
    let file = std::fs::File::open(path)?;
    let kind = file.metadata()?.file_type();
    if !(kind.is_file() || kind.is_fifo()) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    let mut bytes = Vec::new();
    file.take(MAX_TEXT_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_TEXT_BYTES {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("longer than {} MiB", MAX_TEXT_BYTES >> 20),
        ));
    }
    String::from_utf8(bytes)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "not UTF-8 text"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_folders_are_refused_and_files_are_read() {
        let e = read_text(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.to_string(), "not a regular file");
        assert!(read_text(Path::new("/")).is_err());
        let p = std::env::temp_dir().join(format!("dcmrta-text-{}", std::process::id()));
        std::fs::write(&p, "type octile\n").unwrap();
        assert_eq!(read_text(&p).unwrap(), "type octile\n");
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert_eq!(read_text(&p).unwrap_err().to_string(), "not UTF-8 text");
        std::fs::remove_file(&p).ok();
    }
}
