//! The C allocator's two thresholds, set once at the start of every `dcmrta` process.
//!
//! One attention decision over a large window (64 tasks × 1000 robots) builds and drops
//! intermediate tensors of a few hundred KiB to a few MiB. With glibc's defaults each of those
//! is an `mmap` and `munmap`, or heap that is trimmed back to the kernel, so every decision
//! touches fresh pages: about 2 400 minor page faults a decision, a third of its time
//! (`docs/performance.md`). Serving allocations below 4 MiB from the heap and keeping up to
//! 16 MiB of freed heap makes that case about 1.6× faster at the same peak memory; small
//! windows allocate below the default thresholds and do not change. Arithmetic, and so every
//! decision and result, is the same either way.
//!
//! Skipped when `DCMRTA_MALLOC=system` (glibc's defaults) or when `GLIBC_TUNABLES` already
//! sets a `glibc.malloc` tunable (the user's choice wins), and off glibc.

/// Heap requests at or above this many bytes go to `mmap`.
pub const MMAP_THRESHOLD: i32 = 4 << 20;
/// Freed heap above this many bytes at the top is returned to the kernel.
pub const TRIM_THRESHOLD: i32 = 16 << 20;

/// What [`tune`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Malloc {
    /// The thresholds above are set.
    Tuned,
    /// The allocator's own settings are kept (opted out, user tunables, or not glibc).
    Untouched,
}

/// Sets the thresholds unless opted out; call before the process starts threads.
pub fn tune() -> Malloc {
    if user_chose() {
        return Malloc::Untouched;
    }
    set_thresholds()
}

/// True when `DCMRTA_MALLOC=system` or `GLIBC_TUNABLES` sets a `glibc.malloc` tunable.
fn user_chose() -> bool {
    std::env::var("DCMRTA_MALLOC").is_ok_and(|v| v == "system")
        || std::env::var("GLIBC_TUNABLES").is_ok_and(|v| v.contains("glibc.malloc"))
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn set_thresholds() -> Malloc {
    // SAFETY: mallopt only changes allocator parameters; it is called with valid constants.
    let ok = unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
            && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
    };
    if ok { Malloc::Tuned } else { Malloc::Untouched }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_thresholds() -> Malloc {
    Malloc::Untouched
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thresholds_are_set_on_glibc_unless_the_user_chose() {
        let expected = if user_chose() || !cfg!(all(target_os = "linux", target_env = "gnu")) {
            Malloc::Untouched
        } else {
            Malloc::Tuned
        };
        assert_eq!(tune(), expected);
        // Setting them again is harmless.
        assert_eq!(tune(), expected);
    }
}
