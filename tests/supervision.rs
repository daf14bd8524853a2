//! Supervision with real processes: a run whose parent dies, an agent or the world stopped
//! (SIGSTOP) in realtime, an agent in another pid namespace, a hello without the run's
//! secret, and a hand-started world interrupted before its agents joined.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::*;

const WATCHDOG: Duration = Duration::from_secs(240);

/// Sends SIGTERM to `term`, then waits (under the watchdog) for them and for `wait` to exit,
/// whatever their exit codes (an interrupted world exits 1).
fn stop_all(term: &mut [Child], wait: &mut [Child]) {
    for c in term.iter() {
        kill(c.id(), libc::SIGTERM);
    }
    let stopped = Instant::now();
    for c in term.iter_mut().chain(wait.iter_mut()) {
        while c.try_wait().unwrap().is_none() {
            assert!(
                stopped.elapsed() < WATCHDOG,
                "a process of the run did not stop"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// Whether process `pid` still runs (exists and is not a zombie).
fn running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        !s[s.rfind(')').map_or(0, |i| i + 1)..]
            .trim_start()
            .starts_with('Z')
    })
}

/// `run` killed by SIGKILL mid-episode: the kernel sends its world and agents SIGTERM
/// (PR_SET_PDEATHSIG); the world, its stderr gone with the parent, still writes its summary,
/// every process of the run stops within 5 s and no shared memory of it is left.
#[test]
fn killing_the_run_parent_stops_every_child_and_leaves_nothing() {
    let dir = scratch("parent-death");
    let scn = scenario(&dir, 6, 400, 10, "realtime_factor = 1.0");
    let out = dir.join("out");
    let mut parent = spawn_run(&scn, &[], &out);
    let children = wait_for_children(&parent, 7, WATCHDOG);
    let run_id = arg_of(children[0], "--run-id").expect("a child names its run");
    // Let the episode run a little (the agents join, ticks go on in real time).
    std::thread::sleep(Duration::from_secs(2));
    assert!(parent.try_wait().unwrap().is_none(), "run ended early");
    kill(parent.id(), libc::SIGKILL);
    parent.wait().unwrap();
    let killed_at = Instant::now();
    for pid in &children {
        while running(*pid) {
            assert!(
                killed_at.elapsed() < Duration::from_secs(5),
                "process {pid} of the run still running 5 s after run died"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let s = summary(&out);
    assert_eq!(s["outcome"], "interrupted", "{s}");
    assert_eq!(shm_files_of(&run_id), Vec::<PathBuf>::new());
}

/// An agent stopped (SIGSTOP) for 10 s in a realtime episode: the command watchdog brakes its
/// robot, the others treat it as an obstacle; then the world stopped for 5 s skips the ticks it
/// missed instead of bursting through them. Neither causes a contact.
#[test]
fn a_stopped_agent_brakes_and_a_stopped_world_skips_ticks_without_contacts() {
    let dir = scratch("sigstop");
    let scn = dir.join("scenario.toml");
    std::fs::write(
        &scn,
        format!(
            "name = \"sigstop\"\nseed = 5\n[map]\npath = \"{}\"\n[robots]\ncount = 10\n\
             [navigation]\nmode = \"grid\"\n[tasks]\ncount = 400\ngenerator = \"uniform\"\n\
             [sim]\nmode = \"realtime\"\nmax_time_s = 3000.0\n",
            repo("maps/narrow-rooms.map").display()
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let mut parent = spawn_run(&scn, &[], &out);
    let children = wait_for_children(&parent, 11, WATCHDOG);
    let role = |pid: u32| {
        std::fs::read_to_string(format!("/proc/{pid}/cmdline"))
            .unwrap_or_default()
            .split('\0')
            .nth(1)
            .unwrap_or("")
            .to_owned()
    };
    let world = *children.iter().find(|&&p| role(p) == "world").unwrap();
    let agent = *children.iter().find(|&&p| role(p) == "agent").unwrap();
    std::thread::sleep(Duration::from_secs(3));
    kill(agent, libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(10));
    kill(agent, libc::SIGCONT);
    std::thread::sleep(Duration::from_secs(1));
    kill(world, libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(5));
    kill(world, libc::SIGCONT);
    std::thread::sleep(Duration::from_secs(2));
    assert!(parent.try_wait().unwrap().is_none(), "run ended early");
    kill(parent.id(), libc::SIGTERM);
    let waited = Instant::now();
    while parent.try_wait().unwrap().is_none() {
        assert!(waited.elapsed() < WATCHDOG, "run did not stop");
        std::thread::sleep(Duration::from_millis(50));
    }
    let s = summary(&out);
    assert_eq!(s["outcome"], "interrupted", "{s}");
    assert_eq!(s["collisions_agent_agent"], 0, "{s}");
    assert_eq!(s["collisions_agent_obstacle"], 0, "{s}");
    // 10 s of a stopped agent at 4 ticks/s, and the world's 5 s stall skipped, not replayed.
    assert!(s["deadline_misses"].as_u64().unwrap() >= 30, "{s}");
    assert!(s["ticks_skipped"].as_u64().unwrap() >= 12, "{s}");
    assert_eq!(s["robots_failed"], 0, "{s}");
}

/// An agent in another pid namespace reports a pid that means nothing to the world (its own
/// namespace's, 1); the world takes the pid the kernel says holds the agent's iceoryx2 node
/// instead (counted as `wrong_pid`), so killed, the agent is seen dead, its robot fails and its
/// task is re-opened. Needs root and `unshare`; otherwise it says so and passes.
#[test]
fn a_killed_agent_in_another_pid_namespace_fails_and_its_task_is_reopened() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 || !Path::new("/usr/bin/unshare").exists() {
        eprintln!("skipped: needs root and /usr/bin/unshare for a pid namespace");
        return;
    }
    let dir = scratch("pidns");
    let scn = scenario(&dir, 2, 200, 4, "realtime_factor = 1.0");
    let run_id = format!("pn{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let out = dir.join("out");
    let world = spawn_world(scn_s, &run_id, &out);
    let agent0 = spawn_agent(scn_s, &run_id, 0);
    let unshared = std::process::Command::new("/usr/bin/unshare")
        .args(["-p", "-f", env!("CARGO_BIN_EXE_dcmrta"), "agent", scn_s])
        .args(["--run-id", &run_id, "--id", "1"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let inner = wait_for_children(&unshared, 1, WATCHDOG)[0];
    // Let both join and take tasks.
    std::thread::sleep(Duration::from_secs(3));
    kill(inner, libc::SIGKILL);
    // The node monitor runs once a second off the tick path.
    std::thread::sleep(Duration::from_secs(3));
    // SIGTERM reaches the unshared agent's namespace only through its `unshare` parent's
    // exit, which follows the agent's death above.
    stop_all(&mut [world, agent0], &mut [unshared]);
    let s = summary(&out);
    assert_eq!(s["robots_failed"], 1, "{s}");
    assert_eq!(s["tasks_reopened"], 1, "{s}");
    assert_eq!(s["tasks_lost"], 0, "{s}");
    // The namespaced agent's hellos (it says hello until admitted): its reported pid is not
    // the kernel's; the agent in this namespace reports its own truly.
    assert!(s["violations"]["wrong_pid"].as_u64().unwrap() >= 1, "{s}");
    assert_eq!(s["violations"]["unknown_node"], 0, "{s}");
    assert_eq!(shm_files_of(&run_id), Vec::<PathBuf>::new());
}

/// A world given a run secret (as `dcmrta run` gives its world and agents) admits only hellos
/// that carry it: an agent started without it is refused and counted (`bad_secret`), and its
/// robot never joins.
#[test]
fn a_hello_without_the_run_secret_is_refused_and_counted() {
    let dir = scratch("secret");
    let scn = scenario(&dir, 3, 200, 4, "realtime_factor = 1.0\nmin_agents = 2");
    let run_id = format!("se{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let out = dir.join("out");
    let secret = "00000000c0ffee01";
    let with_secret = |args: &[&str]| {
        dcmrta()
            .args(args)
            .env(ipc_transport::RUN_SECRET_ENV, secret)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let world = with_secret(&[
        "world",
        scn_s,
        "--quiet",
        "--run-id",
        &run_id,
        "--out",
        out.to_str().unwrap(),
    ]);
    let a0 = with_secret(&["agent", scn_s, "--run-id", &run_id, "--id", "0"]);
    let a1 = with_secret(&["agent", scn_s, "--run-id", &run_id, "--id", "1"]);
    // No secret: a process `run` did not start.
    let stranger = spawn_agent(scn_s, &run_id, 2);
    std::thread::sleep(Duration::from_secs(4));
    stop_all(&mut [world, a0, a1, stranger], &mut []);
    let s = summary(&out);
    assert!(s["violations"]["bad_secret"].as_u64().unwrap() >= 1, "{s}");
    let positions = std::fs::read_to_string(out.join("positions.csv")).unwrap();
    let robot2 = positions.lines().find(|l| l.starts_with("2,")).unwrap();
    assert!(robot2.starts_with("2,Waiting"), "{robot2}");
    assert!(
        positions
            .lines()
            .any(|l| l.starts_with("0,") && !l.contains("Waiting"))
    );
    assert_eq!(shm_files_of(&run_id), Vec::<PathBuf>::new());
}

#[test]
fn a_hand_started_world_interrupted_while_agents_join_exits_1_and_leaves_nothing() {
    let run_id = format!("interrupted-join-{}", std::process::id());
    let out = scratch("interrupted-join");
    let mut world = spawn_world("scenarios/quick.toml", &run_id, &out);
    // Interrupted once it is waiting for agents (its run space exists), none of which comes.
    let root = ipc_transport::shm_base().join(&run_id);
    let started = Instant::now();
    while !root.join("tick.bell").exists() {
        assert!(
            started.elapsed() < WATCHDOG,
            "the world never set up its run space"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    kill(world.id(), libc::SIGINT);
    let status = loop {
        if let Some(s) = world.try_wait().unwrap() {
            break s;
        }
        assert!(started.elapsed() < WATCHDOG, "the world did not stop");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut world.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("interrupted while agents were joining"),
        "{err}"
    );
    assert_eq!(shm_files_of(&run_id), Vec::<PathBuf>::new(), "{err}");
}
