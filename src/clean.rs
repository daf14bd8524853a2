//! `dcmrta clean`: removes what crashed runs left in shared memory. A run with live processes
//! is never touched: only dead nodes' resources are removed from it.

use anyhow::{Context as _, Result};
use ipc_transport::RunSpace;

/// What happened to one run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Cleaned {
    /// The run had no live process: its files were removed. `removed` counts the files that
    /// are gone now, `left` those still there after the attempt (never claimed as removed).
    Removed {
        /// Files and folders that existed before and are gone.
        removed: usize,
        /// Files and folders that are still there.
        left: usize,
    },
    /// The run still has live processes; only dead ones were cleaned.
    Alive(usize),
    /// Files of the run belong to another user (`uid`): whether its processes live cannot be
    /// told from here, and nothing of it was touched.
    NotYours {
        /// The owner of the first such file.
        uid: u32,
        /// How many of the run's files are that user's (or another's).
        files: usize,
    },
}

/// The owner and count of `files` that belong to another user than this process's.
fn foreign(files: &[std::path::PathBuf]) -> Option<(u32, usize)> {
    use std::os::unix::fs::MetadataExt as _;
    // SAFETY: geteuid has no preconditions.
    let me = unsafe { libc::geteuid() };
    let owners: Vec<u32> = files
        .iter()
        .filter_map(|p| std::fs::symlink_metadata(p).ok())
        .map(|m| m.uid())
        .filter(|&u| u != me)
        .collect();
    owners.first().map(|&u| (u, owners.len()))
}

/// Cleans run `run_id`, or every run on this machine.
pub fn clean(run_id: Option<&str>) -> Result<Vec<(String, Cleaned)>> {
    let ids = match run_id {
        Some(id) => vec![id.to_string()],
        None => RunSpace::list_runs(),
    };
    let mut out = Vec::new();
    for id in ids {
        let space = RunSpace::new(&id)?;
        // Another user's run shows its shm objects in /dev/shm but not its folder, so its live
        // processes would look dead from here: never touch it.
        if let Some((uid, files)) = foreign(&space.leftovers()) {
            out.push((id, Cleaned::NotYours { uid, files }));
            continue;
        }
        space.remove_stale().with_context(|| format!("run {id}"))?;
        let alive = space.alive_nodes().with_context(|| format!("run {id}"))?;
        if alive > 0 {
            out.push((id, Cleaned::Alive(alive)));
            continue;
        }
        let before = space.leftovers();
        let result = space.remove_all();
        // Count what is really gone, whatever remove_all said.
        let removed = before.iter().filter(|p| !p.exists()).count();
        let left = space.leftovers().len();
        result.with_context(|| format!("run {id}"))?;
        out.push((id, Cleaned::Removed { removed, left }));
    }
    Ok(out)
}
