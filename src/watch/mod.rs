//! `dcmrta watch [RUN_ID]`: a live view of a running fleet in the browser. It serves one page on
//! 127.0.0.1 that draws the robots from the run's snapshots, with the drawing and layout of
//! `replay.html` (`assets/fleet.js` and `assets/fleet.css`, shared by both pages).
//!
//! - The map, every task's points and the robots' radius come from the run's view file
//!   (`ipc_transport::VIEW_FILE`, written by the world before its first tick).
//! - A reader thread copies the newest snapshot out of shared memory every [`POLL`] through an
//!   `ipc_transport::Watcher` (a subscriber on a node of its own; it never writes to the run).
//! - The page fetches `/view.json` once and `/scene.json` (the newest snapshot) in a loop.
//!
//! When the episode finishes or the world dies, the reader lets go of the run's shared memory
//! (so the world can remove it) and the page keeps showing the last snapshot; the server runs
//! until SIGINT or SIGTERM.

mod http;

use std::fmt::Write as _;
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ipc_schema::{BODY_STALE, EpisodeState, NO_TASK, SnapshotBuffer};
use ipc_transport::{RunSpace, Watcher};

use http::Response;

/// How often the reader looks for a new snapshot.
pub const POLL: Duration = Duration::from_millis(20);
/// How often the reader checks that the world still lives.
const LIVENESS: Duration = Duration::from_millis(500);

const PAGE: &str = include_str!("../../assets/watch.html");

/// What the reader thread shares with the server.
#[derive(Default)]
struct Live {
    /// The newest snapshot, once there is one.
    snapshot: Option<SnapshotBuffer>,
    /// Snapshots copied so far.
    received: u64,
    /// The episode is over or the world is gone: no more snapshots will come.
    ended: Option<&'static str>,
}

/// Options of `dcmrta watch`.
#[derive(Clone, Debug)]
pub struct WatchOptions {
    /// The run; `None` for the only live run of this user.
    pub run_id: Option<String>,
    /// Port on 127.0.0.1; 0 for any free one.
    pub port: u16,
}

/// The live run to watch: `wanted`, or the only live run of this user.
fn choose_run(wanted: Option<&str>) -> Result<(String, ipc_transport::RunCard)> {
    let runs = crate::ls::list();
    if let Some(id) = wanted {
        let Some(run) = runs.iter().find(|r| r.id == id) else {
            bail!("run {id}: no such run of this user on this machine (see `dcmrta ls`)");
        };
        if !run.live {
            bail!("run {id}: its world is not running (see `dcmrta ls`)");
        }
        let card = RunSpace::new(id)?
            .card()
            .with_context(|| format!("run {id}: no run card yet (is its world starting?)"))?;
        return Ok((id.to_string(), card));
    }
    let live: Vec<_> = runs.iter().filter(|r| r.live).collect();
    match live.as_slice() {
        [] => bail!("no live run of this user on this machine (see `dcmrta ls`)"),
        [one] => {
            let card = RunSpace::new(&one.id)?
                .card()
                .with_context(|| format!("run {}: no run card yet", one.id))?;
            Ok((one.id.clone(), card))
        }
        many => bail!(
            "{} live runs ({}): name one, `dcmrta watch RUN_ID`",
            many.len(),
            many.iter()
                .map(|r| r.id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// True while process `pid` exists.
fn alive(pid: u32) -> bool {
    // SAFETY: kill with signal 0 only asks whether the process exists.
    unsafe { libc::kill(pid as i32, 0) == 0 }
}

/// Copies snapshots into `live` until the episode ends, the world dies or `stop` is set; the
/// watcher (and with it this process's hold on the run's shared memory) is dropped on return.
fn read_snapshots(watcher: Watcher, world_pid: u32, live: &Mutex<Live>, stop: &AtomicBool) {
    let mut buffer = SnapshotBuffer::new(0);
    let mut checked = Instant::now();
    let ended = loop {
        if stop.load(Ordering::Relaxed) {
            break None;
        }
        match watcher.receive(&mut buffer) {
            Ok(true) => {
                let finished = buffer.header.episode == EpisodeState::Finished as u8;
                let mut l = live.lock().unwrap();
                l.received += 1;
                // Hand the copy over and take the older one back to fill next time.
                match l.snapshot.as_mut() {
                    Some(shown) => std::mem::swap(shown, &mut buffer),
                    None => {
                        l.snapshot = Some(std::mem::replace(&mut buffer, SnapshotBuffer::new(0)))
                    }
                }
                if finished {
                    break Some("finished");
                }
            }
            Ok(false) => {}
            Err(e) => {
                tracing::warn!("snapshot: {e:#}");
                break Some("unreadable");
            }
        }
        if checked.elapsed() >= LIVENESS {
            checked = Instant::now();
            if !alive(world_pid) {
                break Some("world gone");
            }
        }
        std::thread::sleep(POLL);
    };
    drop(watcher);
    if let Some(why) = ended {
        live.lock().unwrap().ended = Some(why);
    }
}

/// The newest snapshot as the page reads it (`/scene.json`): header fields, then per robot
/// `pos` (x, y in metres) and `st` (status, task, claim; -1 for none), the open tasks' ids.
fn scene_json(live: &Live) -> String {
    let mut out = String::with_capacity(64 * 1024);
    let ended = live
        .ended
        .map_or("null".to_string(), |e| format!("\"{e}\""));
    let Some(s) = &live.snapshot else {
        let _ = write!(out, "{{\"received\":0,\"ended\":{ended}}}");
        return out;
    };
    let h = &s.header;
    let n = (h.n_bodies as usize).min(s.bodies.len());
    let id = |t: u32| if t == NO_TASK { -1 } else { i64::from(t) };
    let _ = write!(
        out,
        "{{\"received\":{},\"ended\":{ended},\"tick\":{},\"time_s\":{:.3},\"episode\":{},\"world_pid\":{},\"n\":{n},\"stale\":{},\"pos\":[",
        live.received,
        h.tick,
        h.time_s,
        h.episode,
        h.world_pid,
        s.bodies[..n]
            .iter()
            .filter(|b| b.flags & BODY_STALE != 0)
            .count(),
    );
    for (i, b) in s.bodies[..n].iter().enumerate() {
        let sep = if i == 0 { "" } else { "," };
        let _ = write!(out, "{sep}{:.3},{:.3}", b.position[0], b.position[1]);
    }
    out.push_str("],\"st\":[");
    for (i, b) in s.bodies[..n].iter().enumerate() {
        let sep = if i == 0 { "" } else { "," };
        let _ = write!(
            out,
            "{sep}{},{},{}",
            b.status,
            id(b.task_id),
            id(b.claim_task)
        );
    }
    out.push_str("],\"open\":[");
    let open = (h.n_tasks as usize).min(h.tasks.len());
    for (i, t) in h.tasks[..open].iter().enumerate() {
        let sep = if i == 0 { "" } else { "," };
        let _ = write!(out, "{sep}{}", t.id);
    }
    out.push_str("]}");
    out
}

/// Runs `dcmrta watch`: prints the page's address, serves until SIGINT or SIGTERM.
pub fn watch(opts: &WatchOptions) -> Result<()> {
    ipc_transport::quiet_logs();
    ipc_transport::install_stop_handler();
    let (run_id, card) = choose_run(opts.run_id.as_deref())?;
    let space = RunSpace::new(&run_id)?;
    let view = std::fs::read_to_string(space.view_path()).with_context(|| {
        format!(
            "run {run_id}: cannot read {} (a world of an older build, or one still starting)",
            space.view_path().display()
        )
    })?;
    // The watcher lives on the reader thread (iceoryx2 ports stay on the thread that made them);
    // whether it opened comes back before the server starts.
    let live = Arc::new(Mutex::new(Live::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let (opened_tx, opened) = std::sync::mpsc::sync_channel(1);
    let reader =
        {
            let (live, stop, space) = (Arc::clone(&live), Arc::clone(&stop), space.clone());
            std::thread::Builder::new().name("snapshots".into()).spawn(
                move || match Watcher::open(&space, &format!("watch-{}", std::process::id())) {
                    Ok(watcher) => {
                        let _ = opened_tx.send(Ok(()));
                        read_snapshots(watcher, card.pid, &live, &stop);
                    }
                    Err(e) => {
                        let _ = opened_tx.send(Err(e));
                    }
                },
            )?
        };
    opened
        .recv()
        .context("the snapshot reader stopped")?
        .with_context(|| format!("run {run_id}"))?;
    let listener = TcpListener::bind(("127.0.0.1", opts.port))
        .with_context(|| format!("--port {}: cannot listen on 127.0.0.1", opts.port))?;
    listener.set_nonblocking(true)?;
    let addr = listener.local_addr()?;
    println!(
        "watching run {run_id} ({}, {} robots, {}): http://{addr}/",
        card.scenario, card.robots, card.mode
    );
    eprintln!("Ctrl-C stops the server");

    let page = PAGE
        .replacen(crate::replay::FLEET_CSS_SLOT, crate::replay::FLEET_CSS, 1)
        .replacen(crate::replay::FLEET_SLOT, crate::replay::FLEET_JS, 1);
    let view: Arc<str> = view.into();
    let page: Arc<str> = page.into();
    let mut said_ended = false;
    while !ipc_transport::stop_requested() {
        match listener.accept() {
            Ok((stream, _)) => {
                let (live, view, page) = (Arc::clone(&live), Arc::clone(&view), Arc::clone(&page));
                std::thread::spawn(move || {
                    http::serve(stream, |path| match path {
                        "/" | "/index.html" => {
                            Response::ok("text/html; charset=utf-8", page.as_bytes())
                        }
                        "/view.json" => Response::ok("application/json", view.as_bytes()),
                        "/scene.json" => {
                            Response::ok("application/json", scene_json(&live.lock().unwrap()))
                        }
                        _ => Response::error("404 Not Found", "not here: try /"),
                    });
                });
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => tracing::warn!("accept: {e}"),
        }
        if !said_ended {
            let l = live.lock().unwrap();
            if let Some(why) = l.ended {
                let tick = l.snapshot.as_ref().map_or(0, |s| s.header.tick);
                eprintln!(
                    "run {run_id}: {why} at tick {tick}; the page keeps its last snapshot (Ctrl-C stops the server)"
                );
                said_ended = true;
            }
        }
    }
    stop.store(true, Ordering::Relaxed);
    let _ = reader.join();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_schema::{Body, TaskEntry};

    #[test]
    fn the_page_takes_the_shared_drawing_and_layout_once_and_loads_nothing() {
        for slot in [crate::replay::FLEET_SLOT, crate::replay::FLEET_CSS_SLOT] {
            assert_eq!(PAGE.matches(slot).count(), 1, "{slot}");
        }
        for banned in ["http://", "https://", " src=", "@import", "url("] {
            assert!(!PAGE.contains(banned), "watch.html contains {banned:?}");
        }
    }

    #[test]
    fn the_scene_is_json_with_one_entry_per_robot_and_none_for_no_task() {
        let mut s = SnapshotBuffer::new(2);
        s.header.tick = 7;
        s.header.n_bodies = 2;
        s.header.n_tasks = 1;
        s.header.tasks[0] = TaskEntry {
            id: 4,
            ..TaskEntry::default()
        };
        s.bodies[0] = Body {
            status: 2,
            position: [1.0, 2.5],
            task_id: 3,
            flags: BODY_STALE,
            ..Body::default()
        };
        s.bodies[1] = Body {
            status: 1,
            position: [0.25, 0.0],
            ..Body::default()
        };
        let live = Live {
            snapshot: Some(s),
            received: 5,
            ended: None,
        };
        let v: serde_json::Value = serde_json::from_str(&scene_json(&live)).unwrap();
        assert_eq!(v["tick"], 7);
        assert_eq!(v["n"], 2);
        assert_eq!(v["stale"], 1);
        assert_eq!(v["ended"], serde_json::Value::Null);
        assert_eq!(v["pos"], serde_json::json!([1.0, 2.5, 0.25, 0.0]));
        assert_eq!(v["st"], serde_json::json!([2, 3, -1, 1, -1, -1]));
        assert_eq!(v["open"], serde_json::json!([4]));
        let none = Live {
            ended: Some("world gone"),
            ..Live::default()
        };
        let v: serde_json::Value = serde_json::from_str(&scene_json(&none)).unwrap();
        assert_eq!(v["received"], 0);
        assert_eq!(v["ended"], "world gone");
    }
}
