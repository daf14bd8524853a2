//! The trajectory log and `replay.html` end to end: `dcmrta sim` writes both, `dcmrta replay`
//! rebuilds the page from the log, and headless Chromium opens the page, moves its slider (via
//! the `#tick=N` fragment, which drives the slider's own input handler) and plays it; the test
//! reads what the page shows from `<body data-*>` and saves a screenshot under
//! `target/replay-artifacts/`. The live view, `dcmrta watch`, is opened the same way on a live
//! realtime run.
//!
//! The browser tests need Chromium (`apt-get install chromium`; `DCMRTA_CHROMIUM` names another
//! binary). Without it they print `SKIPPED` and pass, unless `DCMRTA_REQUIRE_CHROMIUM=1` is set
//! (as `.ci/run` does), which turns a missing browser into a failure.

mod common;

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::*;
use world::trajectory::{FILE_NAME, Frame, TrajectoryReader};

const WATCHDOG: Duration = Duration::from_secs(120);

/// One `dcmrta sim scenarios/quick.toml --out DIR` shared by the tests of this file.
fn quick_run() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("replay-quick");
        let mut c = dcmrta();
        c.args(["sim", "scenarios/quick.toml", "--quiet", "--out"])
            .arg(&dir);
        assert_ok(&run_watched(c, WATCHDOG), "dcmrta sim");
        dir
    })
}

/// Every frame of the log in `dir`.
fn log_frames(dir: &Path) -> Vec<Frame> {
    let mut r = TrajectoryReader::open(&dir.join(FILE_NAME)).unwrap();
    let mut out = Vec::new();
    let mut f = Frame::default();
    while r.next_frame(&mut f).unwrap() {
        out.push(f.clone());
    }
    assert!(!r.truncated());
    out
}

#[test]
fn sim_writes_the_log_and_a_self_contained_page_that_replay_rebuilds() {
    let dir = quick_run();
    let summary = summary(dir);
    let ticks = summary["ticks"].as_u64().unwrap();
    let frames = log_frames(dir);
    // 10 robots: stride 1, a frame for tick 0 and for every tick after it.
    assert_eq!(frames.len() as u64, ticks + 1);
    assert!(frames.iter().enumerate().all(|(k, f)| f.tick as usize == k));
    assert_eq!(frames[0].robots.len(), 10);
    assert!(!frames[0].open.is_empty());
    let last = frames.last().unwrap();
    assert_eq!(
        last.delivered as u64,
        summary["tasks_delivered"].as_u64().unwrap()
    );
    // The last frame is the final state of positions.csv, bit for bit.
    let csv = std::fs::read_to_string(dir.join("positions.csv")).unwrap();
    for (line, rec) in csv.lines().skip(1).zip(&last.robots) {
        let cols: Vec<&str> = line.split(',').collect();
        let x: f32 = cols[2].parse().unwrap();
        let y: f32 = cols[3].parse().unwrap();
        assert_eq!(rec.position, [x, y], "{line}");
    }
    // Collision events are the episodes summary.json counts.
    let collisions = frames
        .iter()
        .flat_map(|f| &f.events)
        .filter(|e| (e.kind as u8) <= 1)
        .count() as u64;
    assert_eq!(
        collisions,
        summary["collisions_agent_agent"].as_u64().unwrap()
            + summary["collisions_agent_obstacle"].as_u64().unwrap()
    );

    let page = dir.join("replay.html");
    let html = std::fs::read_to_string(&page).unwrap();
    for banned in [
        "http://",
        "https://",
        "<script src",
        "<link",
        "<iframe",
        "<img",
    ] {
        assert!(!html.contains(banned), "replay.html contains {banned:?}");
    }
    assert!(html.contains(r#"id="meta""#) && html.contains(r#"id="pos""#));

    // `dcmrta replay DIR` rebuilds the same page from the log alone.
    let rebuilt = scratch("replay-rebuilt");
    std::fs::copy(dir.join(FILE_NAME), rebuilt.join(FILE_NAME)).unwrap();
    let mut c = dcmrta();
    c.arg("replay").arg(&rebuilt);
    let out = run_watched(c, WATCHDOG);
    assert_ok(&out, "dcmrta replay");
    assert_eq!(
        std::fs::read_to_string(rebuilt.join("replay.html")).unwrap(),
        html
    );

    // Without a log: exit code 2 and the missing file named.
    let empty = scratch("replay-empty");
    let mut c = dcmrta();
    c.arg("replay").arg(&empty);
    let out = run_watched(c, WATCHDOG);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("trajectory.bin"));
}

#[test]
fn lockstep_run_writes_the_same_log_as_sim_and_its_own_page() {
    let sim = quick_run();
    let dir = scratch("replay-run");
    let mut c = dcmrta();
    c.args(["run", "scenarios/quick.toml", "--quiet", "--out"])
        .arg(&dir);
    assert_ok(&run_watched(c, WATCHDOG), "dcmrta run");
    let header = |d: &Path| {
        TrajectoryReader::open(&d.join(FILE_NAME))
            .unwrap()
            .header()
            .clone()
    };
    assert_eq!(header(&dir).mode, "lockstep");
    assert_eq!(header(sim).mode, "sim");
    assert!(
        log_frames(&dir) == log_frames(sim),
        "run and sim logs differ"
    );
    assert!(dir.join("replay.html").is_file());
}

/// The Chromium binary, or `None` (then the caller skips, unless a browser is required).
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("DCMRTA_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

fn chromium_or_skip(test: &str) -> Option<PathBuf> {
    let found = chromium();
    if found.is_none() {
        assert!(
            std::env::var_os("DCMRTA_REQUIRE_CHROMIUM").is_none(),
            "DCMRTA_REQUIRE_CHROMIUM is set but no chromium was found (apt-get install chromium)"
        );
        eprintln!("SKIPPED {test}: no chromium on PATH (apt-get install chromium)");
    }
    found
}

/// Runs headless Chromium on `url` with a fresh profile and `extra` flags under the watchdog;
/// returns stdout. Output goes through files, not pipes: a dumped DOM is larger than a pipe's
/// buffer, and a child blocked on a full pipe would never exit.
fn headless(chrome: &Path, url: &str, extra: &[&str], profile: &str) -> String {
    let profile = scratch(&format!("chromium-{profile}"));
    let (out_path, err_path) = (profile.join("stdout"), profile.join("stderr"));
    let mut c = Command::new(chrome);
    c.args(common::CHROMIUM_FLAGS)
        .arg("--run-all-compositor-stages-before-draw")
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .stdin(Stdio::null())
        .stdout(File::create(&out_path).unwrap())
        .stderr(File::create(&err_path).unwrap());
    let mut child = c.spawn().expect("spawn chromium");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > WATCHDOG {
            let _ = child.kill();
            let _ = child.wait();
            panic!("watchdog: chromium {url} still running after {WATCHDOG:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = std::fs::read_to_string(&out_path).unwrap_or_default();
    assert!(
        status.success(),
        "chromium {url} failed with {status}\nstderr:\n{}",
        std::fs::read_to_string(&err_path).unwrap_or_default()
    );
    let _ = std::fs::remove_dir_all(&profile);
    stdout
}

/// The `data-*` attributes of the dumped page's `<body>`.
fn body_data(dom: &str) -> BTreeMap<String, String> {
    let start = dom.find("<body").expect("no <body> in the dumped DOM");
    let tag = &dom[start..start + dom[start..].find('>').unwrap()];
    let mut out = BTreeMap::new();
    let mut rest = tag;
    while let Some(i) = rest.find(" data-") {
        rest = &rest[i + 1..];
        let eq = rest.find("=\"").unwrap();
        let end = eq + 2 + rest[eq + 2..].find('"').unwrap();
        let value = rest[eq + 2..end]
            .replace("&quot;", "\"")
            .replace("&amp;", "&");
        out.insert(rest[..eq].to_string(), value);
        rest = &rest[end..];
    }
    out
}

fn shown(
    chrome: &Path,
    page: &Path,
    fragment: &str,
    budget_ms: u32,
    tag: &str,
) -> BTreeMap<String, String> {
    let url = format!("file://{}#{fragment}", page.display());
    let budget = format!("--virtual-time-budget={budget_ms}");
    let data = body_data(&headless(chrome, &url, &[&budget, "--dump-dom"], tag));
    assert_eq!(
        data.get("data-ready").map(String::as_str),
        Some("1"),
        "{url}: {data:?}"
    );
    data
}

fn positions(data: &BTreeMap<String, String>) -> Vec<[f32; 2]> {
    serde_json::from_str(&data["data-positions"]).unwrap()
}

#[test]
fn headless_chromium_moves_the_slider_and_robots_move() {
    let Some(chrome) = chromium_or_skip("headless_chromium_moves_the_slider_and_robots_move")
    else {
        return;
    };
    let dir = quick_run();
    let page = dir.join("replay.html");
    let frames = log_frames(dir);
    let last_tick = frames.last().unwrap().tick;
    let target = 200.min(last_tick / 2);

    let start = shown(&chrome, &page, "tick=0", 1000, "t0");
    assert_eq!(start["data-tick"], "0");
    assert_eq!(start["data-robots"], "10");
    let moved_to = shown(&chrome, &page, &format!("tick={target}"), 1000, "tk");
    assert_eq!(moved_to["data-tick"], target.to_string(), "{moved_to:?}");
    assert_eq!(moved_to["data-frame"], target.to_string());

    // Robots moved between the two ticks, to where the log says they are.
    let (p0, pk) = (positions(&start), positions(&moved_to));
    assert_eq!(p0.len(), 10);
    let moved = p0
        .iter()
        .zip(&pk)
        .filter(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) > 0.5)
        .count();
    assert!(
        moved >= 5,
        "only {moved} of 10 robots moved: {p0:?} -> {pk:?}"
    );
    for (shown, rec) in pk.iter().zip(&frames[target as usize].robots) {
        let d = (shown[0] - rec.position[0]).hypot(shown[1] - rec.position[1]);
        assert!(d < 0.01, "shown {shown:?}, logged {:?}", rec.position);
    }
    assert_eq!(
        moved_to["data-delivered"],
        frames[target as usize].delivered.to_string()
    );

    // Playing advances the shown tick on its own: 3 s of virtual time at 20x is ~240 ticks.
    let played = shown(&chrome, &page, "tick=0&play=1&speed=20", 3000, "play");
    let tick: u32 = played["data-tick"].parse().unwrap();
    assert!(tick > 0 && tick <= last_tick, "{played:?}");

    // A screenshot of the frame as an artifact.
    let target_dir = Path::new(env!("CARGO_BIN_EXE_dcmrta"))
        .ancestors()
        .nth(2)
        .unwrap()
        .join("replay-artifacts");
    std::fs::create_dir_all(&target_dir).unwrap();
    let shot = target_dir.join(format!("replay-quick-tick{target}.png"));
    let _ = std::fs::remove_file(&shot);
    let url = format!("file://{}#tick={target}&labels=1", page.display());
    headless(
        &chrome,
        &url,
        &[
            "--virtual-time-budget=1000",
            "--window-size=1280,800",
            &format!("--screenshot={}", shot.display()),
        ],
        "shot",
    );
    let png = std::fs::read(&shot).unwrap_or_else(|e| panic!("{}: {e}", shot.display()));
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert!(png.len() > 10_000, "screenshot only {} bytes", png.len());
    eprintln!("screenshot: {}", shot.display());
}

/// `GET path` on `dcmrta watch`'s server at `addr` (`127.0.0.1:PORT`): the body.
fn http_get(addr: &str, path: &str) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).unwrap();
    let (head, body) = out.split_once("\r\n\r\n").expect("an HTTP response");
    assert!(head.starts_with("HTTP/1.1 200"), "GET {path}: {head}");
    body.to_string()
}

#[test]
fn headless_chromium_shows_a_live_run_advancing_through_dcmrta_watch() {
    let Some(chrome) =
        chromium_or_skip("headless_chromium_shows_a_live_run_advancing_through_dcmrta_watch")
    else {
        return;
    };
    let dir = scratch("watch-live");
    // Realtime at 4x (16 ticks/s), long enough to outlast the test.
    let scn = scenario(&dir, 6, 400, 10, "realtime_factor = 4.0");
    let run_id = format!("watch{}", std::process::id());
    let scn_s = scn.to_str().unwrap();
    let mut world = spawn_world(scn_s, &run_id, &dir.join("out"));
    let mut agents: Vec<_> = (0..6).map(|k| spawn_agent(scn_s, &run_id, k)).collect();

    // `dcmrta watch RUN_ID --port 0` prints its address once the world's card is up; until
    // then it says the run is not there yet and exits 2: retry.
    let started = Instant::now();
    let (mut watch, addr) = loop {
        let out_path = dir.join("watch.out");
        let mut w = dcmrta()
            .args(["watch", &run_id, "--port", "0"])
            .stdin(Stdio::null())
            .stdout(File::create(&out_path).unwrap())
            .stderr(File::create(dir.join("watch.err")).unwrap())
            .spawn()
            .unwrap();
        let addr = loop {
            let printed = std::fs::read_to_string(&out_path).unwrap_or_default();
            if let Some(url) = printed
                .split_whitespace()
                .find(|w| w.starts_with("http://"))
            {
                break Some(
                    url.trim_start_matches("http://")
                        .trim_end_matches('/')
                        .to_string(),
                );
            }
            if w.try_wait().unwrap().is_some() {
                break None;
            }
            assert!(
                started.elapsed() < WATCHDOG,
                "watchdog: dcmrta watch printed no address"
            );
            std::thread::sleep(Duration::from_millis(50));
        };
        match addr {
            Some(addr) => break (w, addr),
            None => {
                let err = std::fs::read_to_string(dir.join("watch.err")).unwrap_or_default();
                assert!(
                    started.elapsed() < Duration::from_secs(30),
                    "dcmrta watch: {err}"
                );
                std::thread::sleep(Duration::from_millis(200));
            }
        }
    };

    // The page draws the fleet and its tick advances: 20 s of virtual time polling every 100 ms.
    let dom = headless(
        &chrome,
        &format!("http://{addr}/"),
        &["--virtual-time-budget=20000", "--dump-dom"],
        "watch",
    );
    let data = body_data(&dom);
    assert_eq!(data["data-ready"], "1", "{data:?}");
    assert_eq!(data["data-robots"], "6", "{data:?}");
    assert_eq!(data["data-episode"], "running", "{data:?}");
    let (first, tick): (i64, i64) = (
        data["data-first-tick"].parse().unwrap(),
        data["data-tick"].parse().unwrap(),
    );
    assert!(first >= 0 && tick > first, "the tick advances: {data:?}");
    assert!(data["data-scenes"].parse::<u32>().unwrap() >= 2, "{data:?}");
    // The window of 10 open tasks is drawn from the view's task points.
    assert!(
        data["data-open-tasks"].parse::<u32>().unwrap() > 0,
        "{data:?}"
    );
    let shown = positions(&data);
    assert_eq!(shown.len(), 6);
    assert!(
        shown
            .iter()
            .all(|p| (0.0..=32.0).contains(&p[0]) && (0.0..=32.0).contains(&p[1])),
        "positions on the 64 x 0.5 m map: {shown:?}"
    );

    // The run stops: the server says so and keeps the last snapshot; it exits 0 on SIGINT and
    // the run leaves nothing behind.
    for a in agents.iter_mut().chain(std::iter::once(&mut world)) {
        kill(a.id(), libc::SIGTERM);
    }
    for a in agents.iter_mut().chain(std::iter::once(&mut world)) {
        let _ = a.wait();
    }
    let ended = loop {
        let scene: serde_json::Value =
            serde_json::from_str(&http_get(&addr, "/scene.json")).unwrap();
        if !scene["ended"].is_null() {
            break scene;
        }
        assert!(
            started.elapsed() < WATCHDOG,
            "watchdog: the server never saw the run end"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(ended["tick"].as_u64().unwrap() >= tick as u64, "{ended}");
    kill(watch.id(), libc::SIGINT);
    let status = watch.wait().unwrap();
    assert!(
        status.success(),
        "dcmrta watch exited {status}: {}",
        std::fs::read_to_string(dir.join("watch.err")).unwrap_or_default()
    );
    assert_eq!(shm_files_of(&run_id), Vec::<PathBuf>::new());
}
