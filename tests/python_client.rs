//! The Python client (`clients/python`) against a live run: the example watcher reads 100
//! consecutive snapshots of a realtime run through the official iceoryx2 Python binding and sees
//! the robots move.
//!
//! Needs a Python with `iceoryx2` (0.10) and `numpy`: `DCMRTA_PYTHON` names it (CI makes a
//! virtual environment, `.ci/run`), else `python3` is tried. Without one the test says so and
//! passes, unless `DCMRTA_REQUIRE_PYTHON_CLIENT` is set (CI), where it fails.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

const WATCHDOG: Duration = Duration::from_secs(180);

/// A Python that can import the client's dependencies, if any.
fn python() -> Option<String> {
    let candidate = std::env::var("DCMRTA_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&candidate)
        .args(["-c", "import iceoryx2, numpy"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(candidate)
}

#[test]
fn the_python_watcher_reads_100_consecutive_snapshots_of_a_live_run() {
    let Some(python) = python() else {
        assert!(
            std::env::var_os("DCMRTA_REQUIRE_PYTHON_CLIENT").is_none(),
            "DCMRTA_REQUIRE_PYTHON_CLIENT is set but no Python with iceoryx2 and numpy was found \
             (DCMRTA_PYTHON={:?})",
            std::env::var("DCMRTA_PYTHON")
        );
        eprintln!("skipped: no Python with iceoryx2 and numpy (set DCMRTA_PYTHON)");
        return;
    };
    let dir = scratch("pyclient");
    // Realtime at 4× (16 ticks/s): the watcher polls every millisecond, so it sees every tick.
    let scn = scenario(&dir, 6, 400, 10, "realtime_factor = 4.0");
    let run_id = format!("py{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let out = dir.join("out");
    let mut world = spawn_world(scn_s, &run_id, &out);
    let mut agents: Vec<_> = (0..6).map(|k| spawn_agent(scn_s, &run_id, k)).collect();
    let script = repo("clients/python/examples/watch.py");
    let started = Instant::now();
    // The services appear once the world is up: retry until the watcher opens them.
    let o = loop {
        let mut c = Command::new(&python);
        c.arg(&script)
            .args([run_id.as_str(), "--snapshots", "100", "--quiet"])
            .env("PYTHONDONTWRITEBYTECODE", "1");
        let o = run_watched(c, WATCHDOG);
        let stderr = String::from_utf8_lossy(&o.stderr);
        if o.status.success() || started.elapsed() > Duration::from_secs(30) {
            break o;
        }
        assert!(
            stderr.contains("DoesNotExist") || stderr.contains("Open"),
            "the watcher failed: {stderr}"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    for a in agents.iter_mut().chain(std::iter::once(&mut world)) {
        kill(a.id(), libc::SIGTERM);
    }
    for a in agents.iter_mut().chain(std::iter::once(&mut world)) {
        let _ = a.wait();
    }
    assert_ok(&o, "python watcher");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let report: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or("")).expect("a JSON report");
    let ticks: Vec<u64> = report["ticks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    assert_eq!(ticks.len(), 100, "{report}");
    assert!(
        ticks.windows(2).all(|w| w[1] == w[0] + 1),
        "100 consecutive ticks: {ticks:?}"
    );
    assert!(
        report["max_displacement_m"].as_f64().unwrap() > 0.5,
        "the robots move: {report}"
    );
    assert_eq!(shm_files_of(&run_id), Vec::<std::path::PathBuf>::new());
}

#[test]
fn the_python_clients_episode_states_are_the_schemas() {
    use ipc_schema::EpisodeState as E;
    let run_py = std::fs::read_to_string(repo("clients/python/dcmrta_client/run.py")).unwrap();
    let line = format!(
        "STARTING, RUNNING, FINISHED = {}, {}, {}",
        E::Starting as u8,
        E::Running as u8,
        E::Finished as u8
    );
    assert!(run_py.lines().any(|l| l == line), "run.py lacks `{line}`");
}
