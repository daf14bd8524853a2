//! Helpers shared by the end-to-end tests: run the real `dcmrta` binary under a watchdog.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Flags every headless Chromium of the tests starts with: no sandbox (root in CI), no GPU, and
/// none of the background connections this machine's closed network refuses.
pub const CHROMIUM_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
];

/// The binary under test.
pub fn dcmrta() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dcmrta"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Path of a file in the repository.
pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A fresh empty folder for one test's results.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dcmrta-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `cmd` to completion; kills it and panics if it is still running after `limit` (a
/// watchdog against hangs, not a speed assertion).
pub fn run_watched(mut cmd: Command, limit: Duration) -> Output {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn dcmrta");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "watchdog: command still running after {limit:?}\nstdout:\n{}\nstderr:\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The text of `scenarios/{name}.toml` with its map path made absolute, to write a variant of it
/// anywhere.
pub fn shipped_scenario(name: &str) -> String {
    std::fs::read_to_string(repo(&format!("scenarios/{name}.toml")))
        .unwrap()
        .replace("\"../maps/", &format!("\"{}/", repo("maps").display()))
}

/// All violations a `summary.json` counts, every kind summed.
pub fn violations(summary: &serde_json::Value) -> u64 {
    summary["violations"]
        .as_object()
        .expect("summary.json has a violations table")
        .values()
        .map(|v| v.as_u64().expect("a violation count"))
        .sum()
}

/// The parsed `summary.json` of a results folder.
pub fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .unwrap_or_else(|e| panic!("{}/summary.json: {e}", dir.display()));
    serde_json::from_str(&text).unwrap()
}

/// Every file of any dcmrta run under /dev/shm whose name mentions `run_id`.
pub fn shm_files_of(run_id: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let tag = run_id.replace('-', "_");
    for e in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.contains(&tag) {
            out.push(e.path());
        }
    }
    let root = ipc_transport::shm_base().join(run_id);
    if root.exists() {
        out.push(root);
    }
    out
}

/// Asserts the command succeeded, printing its output otherwise.
pub fn assert_ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed with {}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The live (not zombie) child processes of `parent`, from /proc.
pub fn children_of(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: comm may hold spaces, so read after the last ')'.
        let after = &stat[stat.rfind(')').map_or(0, |i| i + 1)..];
        let mut fields = after.split_whitespace();
        let (state, ppid) = (fields.next(), fields.next());
        if ppid.and_then(|p| p.parse::<u32>().ok()) == Some(parent) && state != Some("Z") {
            out.push(pid);
        }
    }
    out
}

/// `dcmrta run SCENARIO EXTRA... --quiet --out OUT` in the background, all output dropped.
pub fn spawn_run(scenario: &Path, extra: &[&str], out: &Path) -> std::process::Child {
    dcmrta()
        .arg("run")
        .arg(scenario)
        .args(extra)
        .args(["--quiet", "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Waits (up to `limit`) until `run` has started `n` children (world and agents); their pids.
pub fn wait_for_children(run: &std::process::Child, n: usize, limit: Duration) -> Vec<u32> {
    let started = Instant::now();
    loop {
        let c = children_of(run.id());
        if c.len() == n {
            return c;
        }
        assert!(
            started.elapsed() < limit,
            "run started {} of {n} children",
            c.len()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The word after `flag` on the command line of process `pid` (e.g. its `--run-id`).
pub fn arg_of(pid: u32, flag: &str) -> Option<String> {
    let cmd = std::fs::read_to_string(format!("/proc/{pid}/cmdline")).ok()?;
    let mut args = cmd.split('\0');
    args.find(|a| *a == flag)?;
    args.next().map(str::to_owned)
}

/// A realtime scenario file in `dir` on the open layout.
pub fn scenario(
    dir: &Path,
    robots: usize,
    tasks: usize,
    window: usize,
    extra_sim: &str,
) -> PathBuf {
    let path = dir.join("scenario.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"robustness\"\nseed = 3\n[map]\npath = \"{}\"\n[robots]\ncount = {robots}\n\
             [tasks]\ncount = {tasks}\nwindow = {window}\n[sim]\nmode = \"realtime\"\n\
             max_time_s = 3000.0\n{extra_sim}\n",
            repo("maps/open_64.map").display()
        ),
    )
    .unwrap();
    path
}

/// `dcmrta ARGS...` in the background, stdout and stderr piped.
pub fn spawn(args: &[&str]) -> Child {
    dcmrta()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A hand-started world of run `run_id` writing into `out`.
pub fn spawn_world(scenario: &str, run_id: &str, out: &Path) -> Child {
    spawn(&[
        "world",
        scenario,
        "--quiet",
        "--run-id",
        run_id,
        "--out",
        out.to_str().unwrap(),
    ])
}

/// A hand-started agent for robot `id` of run `run_id`.
pub fn spawn_agent(scenario: &str, run_id: &str, id: usize) -> Child {
    spawn(&[
        "agent",
        scenario,
        "--run-id",
        run_id,
        "--id",
        &id.to_string(),
    ])
}

/// Sends `signal` to process `pid`.
pub fn kill(pid: u32, signal: i32) {
    // SAFETY: kill(2) with a pid of a process this test started.
    unsafe { libc::kill(pid as libc::pid_t, signal) };
}
