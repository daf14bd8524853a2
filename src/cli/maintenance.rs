//! `dcmrta replay`, `dcmrta ls`, `dcmrta watch` and `dcmrta clean`: looking at runs and what
//! they left.

use std::path::PathBuf;
use std::process::ExitCode;

/// Rebuilds `dir/replay.html` and prints what it holds.
pub fn replay(dir: PathBuf) -> anyhow::Result<ExitCode> {
    let r = crate::replay::build(&dir)?;
    println!(
        "{}: {} of {} logged frames, {} KiB{}",
        r.path.display(),
        r.frames,
        r.log_frames,
        r.bytes.div_ceil(1024),
        if r.truncated { " (log truncated)" } else { "" }
    );
    Ok(ExitCode::SUCCESS)
}

/// Lists this user's runs.
pub fn ls() -> anyhow::Result<ExitCode> {
    print!("{}", crate::ls::table(&crate::ls::list()));
    Ok(ExitCode::SUCCESS)
}

/// Replaces this process with `dcmrta-bridge ARGS` from beside this executable.
pub fn bridge(args: &[String]) -> anyhow::Result<ExitCode> {
    use std::os::unix::process::CommandExt;
    let exe = std::env::current_exe()?;
    let bridge = exe.with_file_name("dcmrta-bridge");
    let err = std::process::Command::new(&bridge).args(args).exec();
    anyhow::bail!(
        "cannot start {}: {err} (build it: cargo build --release -p dcmrta-bridge)",
        bridge.display()
    )
}

/// Serves the live view of a run until SIGINT or SIGTERM.
pub fn watch(run_id: Option<String>, port: u16) -> anyhow::Result<ExitCode> {
    crate::watch::watch(&crate::watch::WatchOptions { run_id, port })?;
    Ok(ExitCode::SUCCESS)
}

/// Removes the shared memory of crashed runs (all, or `run_id`) and prints each run.
pub fn clean(run_id: Option<String>) -> anyhow::Result<ExitCode> {
    let report = crate::clean::clean(run_id.as_deref())?;
    for (id, what) in &report {
        match what {
            crate::clean::Cleaned::Removed { removed, left: 0 } => {
                println!("run {id}: removed {removed} files")
            }
            crate::clean::Cleaned::Removed { removed, left } => {
                println!("run {id}: removed {removed} files, {left} could not be removed")
            }
            crate::clean::Cleaned::Alive(n) => println!("run {id}: {n} live processes, skipped"),
            crate::clean::Cleaned::NotYours { uid, files } => {
                println!("run {id}: {files} files belong to uid {uid}, not to you: skipped")
            }
        }
    }
    let removed = report
        .iter()
        .filter(|(_, w)| matches!(w, crate::clean::Cleaned::Removed { left: 0, .. }))
        .count();
    println!("cleaned {removed} runs");
    Ok(ExitCode::SUCCESS)
}
