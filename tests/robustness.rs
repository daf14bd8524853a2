//! Robustness with real processes: agents killed mid-episode, the world killed, agents joining
//! mid-run, and a hostile process publishing garbage into the run's channels.

mod common;

use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

use common::*;
use ipc_schema::{AgentState, BodyStatus, EpisodeState, NO_TASK, SCHEMA_VERSION};
use ipc_transport::{AgentPorts, RunSpace, Services};

const WATCHDOG: Duration = Duration::from_secs(240);

fn wait_watched(mut child: Child, what: &str) -> std::process::Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > WATCHDOG {
            let _ = child.kill();
            panic!("watchdog: {what} still running after {WATCHDOG:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    assert_ok(&out, what);
    out
}

/// Rows of tasks.csv as (id, robot, reopened).
fn task_rows(dir: &Path) -> Vec<(u32, Option<u32>, u32)> {
    std::fs::read_to_string(dir.join("tasks.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (
                c[0].parse().unwrap(),
                c[9].parse().ok(),
                c[10].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn killing_three_of_twenty_agents_loses_no_task() {
    let dir = scratch("kill3");
    // Window = robots: every live robot holds a task almost all the time.
    let scn = scenario(&dir, 20, 80, 20, "realtime_factor = 6.0");
    let out = dir.join("out");
    let child = spawn(&[
        "run",
        scn.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    // Wait for the run to be well under way.
    let pids_file = out.join("pids.csv");
    let start = Instant::now();
    while !pids_file.exists() && start.elapsed() < WATCHDOG {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_secs(3));
    let victims = [3u32, 8, 14];
    let pids = std::fs::read_to_string(&pids_file).unwrap();
    for line in pids.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        if c[0] == "agent" && victims.contains(&c[1].parse().unwrap()) {
            kill(c[2].parse().unwrap(), libc::SIGKILL);
        }
    }
    wait_watched(child, "run with killed agents");
    let s = summary(&out);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["tasks_lost"], 0);
    assert_eq!(s["tasks_delivered"], s["tasks_total"]);
    assert_eq!(s["robots_failed"], 3);
    let rows = task_rows(&out);
    let reopened: Vec<_> = rows.iter().filter(|r| r.2 > 0).collect();
    assert!(!reopened.is_empty(), "no killed robot held a task");
    for (id, robot, _) in reopened {
        let r = robot.expect("delivered tasks name their robot");
        assert!(
            !victims.contains(&r),
            "re-opened task {id} credited to killed robot {r}"
        );
    }
    let procs = std::fs::read_to_string(out.join("processes.csv")).unwrap();
    let killed = procs.lines().filter(|l| l.ends_with(",137")).count();
    assert_eq!(killed, 3, "{procs}");
}

#[test]
fn killing_the_world_makes_agents_leave_and_clean_removes_everything() {
    let dir = scratch("killworld");
    let scn = scenario(&dir, 6, 400, 10, "realtime_factor = 1.0");
    let run_id = format!("kw{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let out = dir.join("out");
    let mut world = spawn_world(scn_s, &run_id, &out);
    let mut agents: Vec<Child> = (0..6).map(|k| spawn_agent(scn_s, &run_id, k)).collect();
    std::thread::sleep(Duration::from_secs(2));
    assert!(world.try_wait().unwrap().is_none(), "world ended early");
    // `dcmrta ls` shows the run live: its world's pid, mode, robots and scenario.
    let line_of = |run_id: &str| {
        let mut c = dcmrta();
        c.arg("ls");
        let o = run_watched(c, WATCHDOG);
        assert_ok(&o, "ls");
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        out.lines()
            .find(|l| l.starts_with(run_id))
            .map(str::to_string)
    };
    let live = line_of(&run_id).expect("the run is listed");
    let fields: Vec<&str> = live.split_whitespace().collect();
    assert_eq!(fields[1], world.id().to_string(), "{live}");
    assert_eq!(
        (fields[2], fields[3], fields[4], fields.last().copied()),
        ("live", "realtime", "6", Some("robustness")),
        "{live}"
    );
    world.kill().unwrap();
    world.wait().unwrap();
    let killed_at = Instant::now();
    for (k, a) in agents.iter_mut().enumerate() {
        loop {
            if let Some(status) = a.try_wait().unwrap() {
                assert_eq!(
                    status.code(),
                    Some(3),
                    "agent {k} should report the world gone"
                );
                break;
            }
            assert!(
                killed_at.elapsed() < Duration::from_secs(5),
                "agent {k} still running 5 s after the world died"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let space = RunSpace::new(&run_id).unwrap();
    assert!(
        !space.leftovers().is_empty(),
        "a killed world leaves files to clean"
    );
    let stale = line_of(&run_id).expect("a killed run is still listed");
    assert!(stale.contains("stale (`dcmrta clean`)"), "{stale}");
    let mut c = dcmrta();
    c.args(["clean", "--run-id", &run_id]);
    assert_ok(&run_watched(c, WATCHDOG), "clean");
    assert_eq!(line_of(&run_id), None, "a cleaned run is gone");
    assert_eq!(space.leftovers(), Vec::<PathBuf>::new());
    assert_eq!(shm_files_of(&run_id), Vec::<PathBuf>::new());
}

#[test]
fn agents_joining_mid_run_take_and_deliver_tasks() {
    let dir = scratch("join");
    let scn = scenario(&dir, 10, 60, 10, "realtime_factor = 6.0\nmin_agents = 7");
    let run_id = format!("jn{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let out = dir.join("out");
    let world = spawn_world(scn_s, &run_id, &out);
    let mut agents: Vec<Child> = (0..7).map(|k| spawn_agent(scn_s, &run_id, k)).collect();
    std::thread::sleep(Duration::from_secs(3));
    for k in 7..10 {
        agents.push(spawn(&[
            "agent",
            scn_s,
            "--run-id",
            &run_id,
            "--id",
            &k.to_string(),
        ]));
    }
    wait_watched(world, "world");
    for a in agents {
        wait_watched(a, "agent");
    }
    let s = summary(&out);
    assert_eq!(s["outcome"], "completed");
    assert_eq!(s["tasks_lost"], 0);
    let rows = task_rows(&out);
    for late in 7..10u32 {
        assert!(
            rows.iter().any(|r| r.1 == Some(late)),
            "late robot {late} delivered nothing"
        );
    }
    let late_first = rows.iter().filter(|r| r.1.is_some_and(|x| x >= 7)).count();
    assert!(late_first > 0);
    assert_eq!(
        RunSpace::new(&run_id).unwrap().leftovers(),
        Vec::<PathBuf>::new()
    );
}

#[test]
fn hostile_messages_are_counted_and_the_episode_completes() {
    let dir = scratch("hostile");
    // Robot 9 is driven by this test: it joins, then answers every tick with garbage.
    let scn = scenario(&dir, 10, 40, 10, "realtime_factor = 8.0");
    let run_id = format!("ho{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let out = dir.join("out");
    let world = spawn_world(scn_s, &run_id, &out);
    let agents: Vec<Child> = (0..9).map(|k| spawn_agent(scn_s, &run_id, k)).collect();

    ipc_transport::quiet_logs();
    let space = RunSpace::new(&run_id).unwrap();
    let node = space.node("hostile").unwrap();
    let services = {
        let t = Instant::now();
        loop {
            match Services::open(&space, &node, 10) {
                Ok(s) => break s,
                Err(_) if t.elapsed() < Duration::from_secs(30) => {
                    std::thread::sleep(Duration::from_millis(50))
                }
                Err(e) => panic!("{e}"),
            }
        }
    };
    let me = AgentPorts::new(&services, 9).unwrap();
    let impostor = AgentPorts::new(&services, 9).unwrap();
    let pid = std::process::id();
    // The hello must carry the digest of the world's scenario (the same file, no overrides).
    let digest = scenario::Scenario::load(&scn, &scenario::Overrides::default())
        .unwrap()
        .digest();
    let base = AgentState {
        schema_version: SCHEMA_VERSION,
        robot_id: 9,
        pid,
        status: BodyStatus::Idle as u8,
        scenario_digest: digest,
        ..AgentState::default()
    };
    let mut sent = 0;
    let mut bad_hellos = 0;
    let start = Instant::now();
    let mut last_tick = u64::MAX;
    loop {
        assert!(start.elapsed() < WATCHDOG, "watchdog: hostile loop");
        let Some(sample) = me.snapshot.receive().unwrap() else {
            std::thread::sleep(Duration::from_millis(2));
            continue;
        };
        let snap = ipc_transport::snapshot_view(&sample);
        let (episode, tick, my_status) = (
            snap.episode,
            snap.tick,
            snap.bodies().get(9).map(|b| b.status),
        );
        drop(sample);
        if episode == EpisodeState::Finished as u8 {
            break;
        }
        if my_status == Some(BodyStatus::Waiting as u8) {
            // First a hello from another scenario (refused, counted), from the next snapshot
            // on the right one.
            if bad_hellos == 0 {
                impostor
                    .send(&AgentState {
                        status: BodyStatus::Waiting as u8,
                        scenario_digest: digest ^ 1,
                        ..base
                    })
                    .unwrap();
                bad_hellos += 1;
            } else {
                me.send(&AgentState {
                    status: BodyStatus::Waiting as u8,
                    ..base
                })
                .unwrap();
            }
            continue;
        }
        if episode != EpisodeState::Running as u8 || tick == last_tick {
            continue;
        }
        last_tick = tick;
        let garbage = match sent % 8 {
            0 => AgentState {
                tick,
                cmd_velocity: [f32::NAN, 0.0],
                ..base
            },
            1 => AgentState {
                tick,
                cmd_velocity: [50.0, -80.0],
                ..base
            },
            2 => AgentState {
                tick,
                claim_task: 999_999,
                ..base
            },
            3 => AgentState {
                tick: tick + 100,
                ..base
            },
            4 => AgentState {
                tick,
                schema_version: 77,
                ..base
            },
            5 => AgentState {
                tick,
                status: 250,
                claim_task: NO_TASK,
                ..base
            },
            6 => AgentState {
                tick,
                robot_id: 5000,
                ..base
            },
            _ => AgentState {
                tick,
                cmd_velocity: [f32::INFINITY, 1.0],
                claim_eta_s: f32::NAN,
                ..base
            },
        };
        me.send(&garbage).unwrap();
        // Another publisher pretending to be live robot 0, with robot 0's idea of a command.
        impostor
            .send(&AgentState {
                robot_id: 0,
                tick,
                cmd_velocity: [1.0, 0.0],
                ..base
            })
            .unwrap();
        sent += 1;
    }
    drop((me, impostor));
    drop(services);
    drop(node);
    wait_watched(world, "world");
    for a in agents {
        wait_watched(a, "agent");
    }
    // The world waited for "robot 9" (this test process, still alive) to leave, then kept its
    // files as a live process might still use them; everything of the run goes now.
    space.remove_all().unwrap();
    assert_eq!(space.leftovers(), Vec::<PathBuf>::new());
    assert!(sent >= 16, "only {sent} hostile ticks");
    let s = summary(&out);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["tasks_lost"], 0);
    let v = &s["violations"];
    for kind in [
        "non_finite_velocity",
        "over_speed",
        "bad_claim",
        "wrong_tick",
        "schema_version",
        "bad_status",
        "unknown_robot",
        "foreign_sender",
        "scenario_mismatch",
    ] {
        assert!(
            v[kind].as_u64().unwrap() > 0,
            "no {kind} violation counted: {v}"
        );
    }
}

#[test]
fn a_scribbled_tick_bell_slows_a_lockstep_episode_but_never_hangs_it() {
    let dir = scratch("scribble");
    let scn = dir.join("scenario.toml");
    std::fs::write(
        &scn,
        format!(
            "name = \"scribble\"\nseed = 5\n[map]\npath = \"{}\"\n[robots]\ncount = 6\n\
             [tasks]\ncount = 80\nwindow = 6\n[sim]\nmode = \"lockstep\"\nmax_time_s = 3000.0\n",
            repo("maps/open_64.map").display()
        ),
    )
    .unwrap();
    let run_id = format!("sb{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let out = dir.join("out");
    let world = spawn_world(scn_s, &run_id, &out);
    let agents: Vec<Child> = (0..6).map(|k| spawn_agent(scn_s, &run_id, k)).collect();

    // A hostile process with the bell mapped writes garbage into the counters agents may
    // write (`answers`, the world's `want` mark) every 0.2 ms until the world is done.
    let space = RunSpace::new(&run_id).unwrap();
    let bell = ipc_transport::TickBell::path(&space);
    let start = Instant::now();
    while std::fs::metadata(&bell).map_or(0, |m| m.len()) < 4096 {
        assert!(start.elapsed() < WATCHDOG, "watchdog: no bell");
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut world = world;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(&bell)
        .unwrap();
    // SAFETY: a shared mapping of the bell's one page, written only through atomics below.
    let page = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            4096,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_SHARED,
            std::os::fd::AsRawFd::as_raw_fd(&file),
            0,
        )
    };
    assert_ne!(page, libc::MAP_FAILED);
    assert!(
        world.try_wait().unwrap().is_none(),
        "the episode must still run while the bell is scribbled on"
    );
    let done = std::sync::atomic::AtomicBool::new(false);
    let addr = page as usize;
    let scribbles = std::thread::scope(|s| {
        let scribbler = s.spawn(|| {
            let page = addr as *mut u8;
            // SAFETY: offsets 128 and 192 of the live page are the aligned `answers` and `want`
            // words (ipc-transport's layout assertions).
            let (answers, want) = unsafe {
                (
                    &*(page.add(128) as *const std::sync::atomic::AtomicU32),
                    &*(page.add(192) as *const std::sync::atomic::AtomicU32),
                )
            };
            let mut x = 0x9e37_79b9_u32;
            let mut n = 0u64;
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                answers.store(x, std::sync::atomic::Ordering::SeqCst);
                want.store(x.rotate_left(7), std::sync::atomic::Ordering::SeqCst);
                n += 1;
                std::thread::sleep(Duration::from_micros(200));
            }
            n
        });
        wait_watched(world, "world");
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        scribbler.join().unwrap()
    });
    // SAFETY: unmapping the mapping made above; nothing refers to it any more.
    unsafe { libc::munmap(page, 4096) };
    for a in agents {
        wait_watched(a, "agent");
    }
    assert!(scribbles > 100, "only {scribbles} scribbles");
    let s = summary(&out);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["tasks_lost"], 0);
    assert_eq!(s["tasks_delivered"], s["tasks_total"]);
    drop(file);
    assert_eq!(space.leftovers(), Vec::<PathBuf>::new());
}
