//! The trajectory log and `replay.html` at the largest size the runtime supports: 1000 robots
//! over 10 000 ticks (random walks driven straight into the referee, so the run takes seconds,
//! with many collision events). Checks the size bounds of the log and the page; prints the
//! writer's cost per tick, the build time and, with Chromium, the page's load and draw times.
//!
//! Ignored by default (it writes ~60 MB and takes a while on two cores):
//! `cargo test --release --test replay_scale -- --ignored --nocapture`.

mod common;

use std::fs::File;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use ipc_schema::{AgentState, BodyStatus, SCHEMA_VERSION};
use scenario::{Overrides, Scenario};
use world::referee::World;
use world::trajectory::{
    EVENT_BYTES, FILE_NAME, FRAME_HEAD_BYTES, ROBOT_BYTES, TrajectoryWriter, default_stride,
};

const ROBOTS: usize = 1000;
const TICKS: u64 = 10_000;

#[test]
#[ignore = "writes ~60 MB; run with --ignored"]
fn thousand_robots_ten_thousand_ticks_stay_practical() {
    let dir = scratch("replay-scale");
    let scenario = Scenario::load(
        &repo("scenarios/quick.toml"),
        &Overrides {
            agents: Some(ROBOTS),
            ..Overrides::default()
        },
    )
    .unwrap();
    let mut world = World::new(&scenario).unwrap();
    for id in 0..ROBOTS as u32 {
        world.join(id, 0).unwrap();
    }
    let stride = default_stride(ROBOTS);
    let mut log = TrajectoryWriter::create(&dir.join(FILE_NAME), &world, "sim", stride).unwrap();
    // xorshift64*: a seeded stream without another dependency.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut heading: Vec<f32> = (0..ROBOTS)
        .map(|_| uniform() * std::f32::consts::TAU)
        .collect();
    let size = scenario.map.size_m();
    // m/s; `DCMRTA_SCALE_SPEED=0` measures the writer without any collision.
    let speed: f32 = std::env::var("DCMRTA_SCALE_SPEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.8);
    let mut in_log = Duration::ZERO;
    let started = Instant::now();
    for _ in 0..TICKS {
        let tick = world.tick();
        for (id, h) in heading.iter_mut().enumerate() {
            *h += (uniform() - 0.5) * 0.6;
            let p = world.robots()[id].position;
            let inside = (1.0..size.x - 1.0).contains(&p.x) && (1.0..size.y - 1.0).contains(&p.y);
            if !inside {
                // Head back to the centre.
                *h = (size.y * 0.5 - p.y).atan2(size.x * 0.5 - p.x);
            }
            world.receive(&AgentState {
                schema_version: SCHEMA_VERSION,
                robot_id: id as u32,
                tick,
                status: BodyStatus::Idle as u8,
                cmd_velocity: [h.cos() * speed, h.sin() * speed],
                ..AgentState::default()
            });
        }
        world.step();
        let t = Instant::now();
        log.record(&world).unwrap();
        in_log += t.elapsed();
    }
    let frames = log.finish(&world).unwrap();
    let total = started.elapsed();
    let log_bytes = std::fs::metadata(dir.join(FILE_NAME)).unwrap().len();
    let m = world.metrics();
    eprintln!(
        "log: {frames} frames, {:.1} MB, writer {:.1} us/tick ({:.2} s of {:.2} s), {} collisions",
        log_bytes as f64 / 1e6,
        in_log.as_secs_f64() * 1e6 / TICKS as f64,
        in_log.as_secs_f64(),
        total.as_secs_f64(),
        m.collisions_agent_agent + m.collisions_agent_obstacle
    );
    assert_eq!(frames, TICKS / stride as u64 + 1);
    // Robot records (at most ~256 per tick), open tasks, events (one per collision here), header.
    let events = m.collisions_agent_agent + m.collisions_agent_obstacle;
    let per_frame = (FRAME_HEAD_BYTES + ROBOTS * ROBOT_BYTES + 64 * 4) as u64;
    let bound = frames * per_frame + events * EVENT_BYTES as u64 + (1 << 20);
    assert!(log_bytes < bound, "{log_bytes} bytes > {bound}");

    let t = Instant::now();
    let mut c = dcmrta();
    c.arg("replay").arg(&dir);
    assert_ok(&run_watched(c, Duration::from_secs(300)), "dcmrta replay");
    let page = dir.join("replay.html");
    let page_bytes = std::fs::metadata(&page).unwrap().len();
    eprintln!(
        "page: {:.1} MB, built in {:.2} s",
        page_bytes as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    // 2 000 000 positions of 4 bytes, base64, plus the change lists.
    assert!(page_bytes < 16_000_000, "{page_bytes} bytes");

    if Command::new("chromium").arg("--version").output().is_ok() {
        let profile = scratch("replay-scale-profile");
        let mut c = Command::new("chromium");
        c.args(common::CHROMIUM_FLAGS)
            .args([
                "--window-size=1280,800",
                // No virtual time: the page draws and benchmarks synchronously before its load
                // event, and the DOM is dumped at load.
                "--dump-dom",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("file://{}#tick=5000&bench=1", page.display()))
            // The dump is megabytes: into a file, not a pipe the child would block on.
            .stdin(Stdio::null())
            .stdout(File::create(profile.join("dom.html")).unwrap())
            .stderr(Stdio::null());
        let t = Instant::now();
        let mut child = c.spawn().unwrap();
        while child.try_wait().unwrap().is_none() {
            assert!(
                t.elapsed() < Duration::from_secs(300),
                "watchdog: chromium hangs"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        let dom = std::fs::read_to_string(profile.join("dom.html")).unwrap();
        let body = dom
            .find("<body")
            .map(|i| &dom[i..i + dom[i..].find('>').unwrap()]);
        let body = body.expect("no <body> in the dump");
        let attr = |k: &str| {
            body.split(&format!("{k}=\""))
                .nth(1)
                .map(|r| r[..r.find('"').unwrap()].to_string())
        };
        eprintln!(
            "chromium: ready {:?}, load {:?} ms, draw mean {:?} ms, max {:?} ms, tick {:?}",
            attr("data-ready"),
            attr("data-load-ms"),
            attr("data-draw-ms"),
            attr("data-draw-max-ms"),
            attr("data-tick")
        );
        assert_eq!(attr("data-ready").as_deref(), Some("1"));
        assert_eq!(attr("data-robots").as_deref(), Some("1000"));
    }
}
