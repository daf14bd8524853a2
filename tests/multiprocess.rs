//! End-to-end tests with real processes: one world and N agents over iceoryx2.

mod common;

use std::time::Duration;

use common::*;

const WATCHDOG: Duration = Duration::from_secs(240);

#[test]
fn lockstep_run_matches_sim_exactly() {
    run_matches_sim("scenarios/quick.toml", "equiv", &[]);
}

/// The learned policy reads every open task's path distance (in grid navigation, from the
/// origins' distance fields): in `run` its agents map the complete origin fields the world
/// wrote (`world::fields`) instead of searching them, and decide exactly as the robots of
/// `sim`, which search them in one process.
#[test]
fn lockstep_run_with_the_learned_policy_reads_the_worlds_fields_and_matches_sim() {
    let run = run_matches_sim(
        "scenarios/quick.toml",
        "equiv-fields",
        &["--policy", "attention", "--navigation", "grid"],
    );
    let mut mapped = 0;
    for e in std::fs::read_dir(run.join("logs")).unwrap() {
        let e = e.unwrap();
        if !e.file_name().to_string_lossy().starts_with("agent-") {
            continue;
        }
        let log = std::fs::read_to_string(e.path()).unwrap();
        let count = |key: &str| -> u64 {
            let at = log.find(key).unwrap_or_else(|| panic!("no {key} in {log}")) + key.len();
            log[at..]
                .split(|c: char| !c.is_ascii_digit())
                .next()
                .unwrap()
                .parse()
                .unwrap()
        };
        assert_eq!(count("origin_fields_searched="), 0, "{log}");
        mapped += count("origin_fields_mapped=");
    }
    assert!(mapped > 0, "no agent mapped a field");
}

/// Grid navigation: the protocol's intents travel through the world's relay between
/// processes, and every robot still gets the answer it gets in one process.
#[test]
fn lockstep_run_matches_sim_exactly_in_grid_navigation() {
    run_matches_sim("tests/data/grid/door.toml", "equiv-grid", &[]);
}

#[test]
fn lockstep_run_with_pausing_robots_pauses_them_as_sim_does() {
    let run = run_matches_sim("tests/data/delays.toml", "equiv-delays", &[]);
    let s = summary(&run);
    assert!(s["pauses"].as_u64().unwrap() > 0, "{s}");
    assert!(s["paused_robot_s"].as_f64().unwrap() > 0.0, "{s}");
    assert_eq!(s["tasks_delivered"], s["tasks_total"], "{s}");
}

/// `dcmrta run --mode lockstep` of `scenario` (with `extra` arguments) writes what
/// `dcmrta sim` writes; returns the run's output folder.
fn run_matches_sim(scenario: &str, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let dir = scratch(name);
    let (sim, run) = (dir.join("sim"), dir.join("run"));
    let mut c = dcmrta();
    c.args(["sim", scenario, "--quiet", "--out"])
        .arg(&sim)
        .args(extra);
    assert_ok(&run_watched(c, WATCHDOG), "sim");
    let mut c = dcmrta();
    c.args(["run", scenario, "--quiet", "--mode", "lockstep", "--out"])
        .arg(&run)
        .args(extra);
    assert_ok(&run_watched(c, WATCHDOG), "run");
    for file in ["tasks.csv", "positions.csv"] {
        let a = std::fs::read_to_string(sim.join(file)).unwrap();
        let b = std::fs::read_to_string(run.join(file)).unwrap();
        assert!(a.lines().count() > 10, "{file} too short");
        assert_eq!(a, b, "{file} differs between sim and run");
    }
    let (s, r) = (summary(&sim), summary(&run));
    for key in [
        "ticks",
        "makespan_s",
        "ttd_s",
        "pickup_delay_s",
        "collisions_agent_agent",
        "tasks_delivered",
        "pauses",
        "paused_robot_s",
    ] {
        assert_eq!(s[key], r[key], "{key}");
    }
    assert_eq!(s["mode"], "sim");
    assert_eq!(r["mode"], "lockstep");
    run
}

#[test]
fn ten_agent_processes_deliver_every_task_and_leave_nothing_behind_even_two_runs_at_once() {
    let dir = scratch("pair");
    let outs = [dir.join("a"), dir.join("b")];
    // Two runs at once, different seeds: they must not see each other's processes.
    let handles: Vec<_> = outs
        .iter()
        .enumerate()
        .map(|(i, out)| {
            let mut c = dcmrta();
            c.args(["run", "scenarios/quick.toml", "--quiet", "--agents", "12"])
                .args(["--seed", &(10 + i).to_string(), "--out"])
                .arg(out);
            std::thread::spawn(move || run_watched(c, WATCHDOG))
        })
        .collect();
    let results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    for (i, (out, res)) in outs.iter().zip(&results).enumerate() {
        assert_ok(res, &format!("run {i}"));
        let s = summary(out);
        assert_eq!(s["outcome"], "completed");
        assert_eq!(s["agents"], 12);
        assert_eq!(s["seed"], 10 + i as u64);
        assert_eq!(s["tasks_delivered"], s["tasks_total"]);
        assert_eq!(s["tasks_lost"], 0);
        assert_eq!(s["deadline_misses"], 0);
        assert_eq!(violations(&s), 0, "violations in a clean run");
        let run_id = s["run_id"].as_str().unwrap();
        assert_eq!(
            shm_files_of(run_id),
            Vec::<std::path::PathBuf>::new(),
            "leftovers"
        );
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert!(!stderr.contains("left behind"), "{stderr}");
        // Every robot of the run delivered through its own process.
        let tasks = std::fs::read_to_string(out.join("tasks.csv")).unwrap();
        let robots: std::collections::BTreeSet<&str> = tasks
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(9).unwrap())
            .collect();
        assert!(robots.len() >= 10, "only robots {robots:?} delivered");
        let logs: Vec<String> = std::fs::read_dir(out.join("logs"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            logs.iter().filter(|n| n.starts_with("agent-")).count(),
            12,
            "one log per agent: {logs:?}"
        );
        let world_log = std::fs::read_to_string(out.join("logs/world.log")).unwrap();
        assert!(world_log.contains("episode over"), "{world_log}");
    }
    let (a, b) = (summary(&outs[0]), summary(&outs[1]));
    assert_ne!(a["run_id"], b["run_id"]);
}
