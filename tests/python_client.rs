//! The Python client (`clients/python`) against a live run, through the official iceoryx2
//! Python binding: the example watcher reads 100 consecutive snapshots of a realtime run and sees
//! the robots move; the example brain drives one of ten robots of a lockstep run, delivers tasks
//! of its own, and two such runs give the same `tasks.csv`.
//!
//! Needs a Python with `iceoryx2` (0.10) and `numpy`: `DCMRTA_PYTHON` names it (CI makes a
//! virtual environment, `.ci/run`), else `python3` is tried. Without one the test says so and
//! passes, unless `DCMRTA_REQUIRE_PYTHON_CLIENT` is set (CI), where it fails.

mod common;

use std::path::Path;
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

/// The Python, or `None` after saying the test is skipped (a failure where CI requires one).
fn python_or_skip() -> Option<String> {
    let found = python();
    if found.is_none() {
        assert!(
            std::env::var_os("DCMRTA_REQUIRE_PYTHON_CLIENT").is_none(),
            "DCMRTA_REQUIRE_PYTHON_CLIENT is set but no Python with iceoryx2 and numpy was found \
             (DCMRTA_PYTHON={:?})",
            std::env::var("DCMRTA_PYTHON")
        );
        eprintln!("skipped: no Python with iceoryx2 and numpy (set DCMRTA_PYTHON)");
    }
    found
}

#[test]
fn the_python_watcher_reads_100_consecutive_snapshots_of_a_live_run() {
    let Some(python) = python_or_skip() else {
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

/// One lockstep episode of `scn` as run `run_id`: robots 0-8 are Rust agents, robot 9 is
/// `clients/python/examples/brain.py`. Returns the results folder and the brain's JSON report.
fn run_with_a_python_robot(python: &str, scn: &str, run_id: &str, out: &Path) -> serde_json::Value {
    let mut world = spawn_world(scn, run_id, out);
    let mut agents: Vec<_> = (0..9).map(|k| spawn_agent(scn, run_id, k)).collect();
    let mut c = Command::new(python);
    c.arg(repo("clients/python/examples/brain.py"))
        .args([run_id, "9"])
        .env("PYTHONDONTWRITEBYTECODE", "1");
    let brain = run_watched(c, WATCHDOG);
    let started = Instant::now();
    for p in std::iter::once(&mut world).chain(agents.iter_mut()) {
        while p.try_wait().unwrap().is_none() {
            if started.elapsed() > WATCHDOG {
                for q in std::iter::once(&mut world).chain(agents.iter_mut()) {
                    let _ = q.kill();
                }
                panic!("watchdog: run {run_id} still running after {WATCHDOG:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let world_out = world.wait_with_output().unwrap();
    assert_ok(&world_out, "world");
    assert_ok(&brain, "python brain");
    let stdout = String::from_utf8_lossy(&brain.stdout);
    serde_json::from_str(stdout.lines().last().unwrap_or("")).expect("the brain's JSON report")
}

#[test]
fn a_python_brain_drives_one_of_ten_robots_and_lockstep_runs_repeat_exactly() {
    let Some(python) = python_or_skip() else {
        return;
    };
    let dir = scratch("pybrain");
    let scn = dir.join("scenario.toml");
    std::fs::write(
        &scn,
        format!(
            "name = \"python-brain\"\nseed = 5\n[map]\npath = \"{}\"\n[robots]\ncount = 10\n\
             [tasks]\ncount = 40\nwindow = 10\n[sim]\nmode = \"lockstep\"\nmax_time_s = 1200.0\n",
            repo("maps/open_64.map").display()
        ),
    )
    .unwrap();
    let scn = scn.to_str().unwrap();
    let mut tasks_csv = Vec::new();
    for k in 0..2 {
        let run_id = format!("pb{}-{k}", std::process::id());
        let out = dir.join(format!("out{k}"));
        let report = run_with_a_python_robot(&python, scn, &run_id, &out);
        assert_eq!(report["stopped"], "finished", "{report}");
        let s = summary(&out);
        assert_eq!(s["tasks_delivered"], 40, "every task delivered: {s}");
        assert_eq!(s["tasks_lost"], 0, "{s}");
        assert_eq!(violations(&s), 0, "the Python robot keeps the rules: {s}");
        let csv = std::fs::read_to_string(out.join("tasks.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let (robot, delivery) = (
            header.iter().position(|h| *h == "robot").unwrap(),
            header.iter().position(|h| *h == "delivery_s").unwrap(),
        );
        let by_python = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|r| r[robot] == "9" && !r[delivery].is_empty())
            .count();
        assert!(by_python > 0, "the Python robot delivered none:\n{csv}");
        assert_eq!(report["delivered"], by_python, "{report}");
        assert_eq!(shm_files_of(&run_id), Vec::<std::path::PathBuf>::new());
        tasks_csv.push(csv);
    }
    assert_eq!(
        tasks_csv[0], tasks_csv[1],
        "two lockstep runs with the Python robot differ"
    );
    // The same episode started by `dcmrta run --external 9`: it starts no agent for robot 9 and
    // prints the run id and secret; the brain joins with the secret (the world admits no hello
    // without it) and the episode is the hand-started one.
    let out = dir.join("out-run");
    let err_path = dir.join("run.err");
    let mut run = dcmrta()
        .args(["run", scn, "--external", "9", "--quiet", "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let line = loop {
        let err = std::fs::read_to_string(&err_path).unwrap_or_default();
        if let Some(l) = err.lines().find(|l| l.contains("robot 9 is external")) {
            break l.to_string();
        }
        assert!(
            started.elapsed() < WATCHDOG && run.try_wait().unwrap().is_none(),
            "dcmrta run printed no external robot: {err}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let word_after = |key: &str| {
        let at = line
            .find(key)
            .unwrap_or_else(|| panic!("no {key} in {line}"));
        line[at + key.len()..]
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
            .next()
            .unwrap()
            .to_string()
    };
    let (secret, run_id) = (word_after("DCMRTA_RUN_SECRET="), word_after("for run "));
    let mut c = Command::new(&python);
    c.arg(repo("clients/python/examples/brain.py"))
        .args([run_id.as_str(), "9"])
        .env("DCMRTA_RUN_SECRET", &secret)
        .env("PYTHONDONTWRITEBYTECODE", "1");
    let brain = run_watched(c, WATCHDOG);
    assert_ok(&brain, "python brain in dcmrta run");
    let status = loop {
        if let Some(s) = run.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > WATCHDOG {
            let _ = run.kill();
            panic!("watchdog: dcmrta run --external still running");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "dcmrta run --external 9 exited {status}");
    assert_eq!(
        std::fs::read_to_string(out.join("tasks.csv")).unwrap(),
        tasks_csv[0],
        "dcmrta run --external 9 and the hand-started run differ"
    );
    assert_eq!(shm_files_of(&run_id), Vec::<std::path::PathBuf>::new());
}
