//! The command line: bad input gets one clear error naming file, line and key.

mod common;

use std::time::Duration;

use common::*;

const WATCHDOG: Duration = Duration::from_secs(60);

fn stderr_of(args: &[&str]) -> (i32, String) {
    let mut c = dcmrta();
    c.args(args);
    let out = run_watched(c, WATCHDOG);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn misspelt_scenario_key_names_file_line_and_key() {
    let dir = scratch("badkey");
    let file = dir.join("bad.toml");
    std::fs::write(
        &file,
        format!(
            "[map]\npath = \"{}\"\n[robots]\ncuont = 4\n",
            repo("maps/open_64.map").display()
        ),
    )
    .unwrap();
    let (code, err) = stderr_of(&["sim", file.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("line 4") && err.contains("cuont"),
        "{err}"
    );
}

#[test]
fn more_robots_than_room_is_refused_before_any_process_starts_naming_the_scenario() {
    for cmd in ["run", "sim"] {
        let (code, err) = stderr_of(&[
            cmd,
            "scenarios/narrow-maze-10.toml",
            "--agents",
            "900",
            "--quiet",
        ]);
        assert_eq!(code, 2, "{cmd}: {err}");
        assert!(
            err.contains("narrow-maze-10.toml") && err.contains("robots.count"),
            "{cmd}: {err}"
        );
        // No agent was started for `run`: the error is the only line.
        assert_eq!(err.lines().count(), 1, "{cmd}: {err}");
    }
}

#[test]
fn bad_map_names_map_file_and_line() {
    let dir = scratch("badmap");
    std::fs::write(
        dir.join("m.map"),
        "type octile\nheight 2\nwidth 2\nmap\n..\n.x\n",
    )
    .unwrap();
    std::fs::write(dir.join("s.toml"), "[map]\npath = \"m.map\"\n").unwrap();
    let (code, err) = stderr_of(&["sim", dir.join("s.toml").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("m.map:6") && err.contains("column 2"), "{err}");
}

#[test]
fn bad_flags_are_refused() {
    let (code, err) = stderr_of(&["run", "scenarios/quick.toml", "--mode", "fast"]);
    assert_eq!(code, 2);
    assert!(err.contains("fast") && err.contains("lockstep"), "{err}");
    let (code, err) = stderr_of(&["sim", "scenarios/quick.toml", "--policy", "psychic"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("policy.name") && err.contains("psychic"),
        "{err}"
    );
    let (code, err) = stderr_of(&["sim", "scenarios/quick.toml", "--agents", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("robots.count"), "{err}");
    let (code, err) = stderr_of(&["sim", "no/such.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such.toml"), "{err}");
    // `eval` and `train` name a missing scenario once, as `sim` does.
    for args in [
        &["eval", "no/such.toml", "--policies", "nearest", "--quiet"][..],
        &["train", "no/such.toml", "--steps", "1"][..],
    ] {
        let (code, err) = stderr_of(args);
        assert_eq!(code, 2, "{args:?}");
        assert_eq!(err.matches("no/such.toml").count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn sim_writes_every_result_file_with_seed_and_scenario() {
    let dir = scratch("simout");
    let mut c = dcmrta();
    c.args([
        "sim",
        "scenarios/quick.toml",
        "--quiet",
        "--seed",
        "5",
        "--policy",
        "regret",
        "--out",
    ])
    .arg(&dir);
    let out = run_watched(c, WATCHDOG);
    assert_ok(&out, "sim");
    let s = summary(&dir);
    for key in [
        "scenario",
        "seed",
        "policy",
        "mode",
        "agents",
        "tasks_total",
        "tasks_delivered",
        "tasks_lost",
        "makespan_s",
        "ttd_s",
        "pickup_delay_s",
        "throughput_per_min",
        "collisions_agent_agent",
        "collisions_agent_obstacle",
        "min_separation_m",
        "deadline_misses",
        "ticks",
        "wall_s",
        "ticks_per_s",
        "git_rev",
    ] {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(s["seed"], 5);
    assert_eq!(s["policy"], "regret");
    assert_eq!(s["scenario"], "quick");
    let tasks = std::fs::read_to_string(dir.join("tasks.csv")).unwrap();
    let header = tasks.lines().next().unwrap();
    assert!(header.starts_with("id,origin_x,origin_y,destination_x,destination_y,release_s,claim_s,pickup_s,delivery_s,robot"));
    assert_eq!(
        tasks.lines().count(),
        1 + s["tasks_total"].as_u64().unwrap() as usize
    );
    // TTD sums pickup − claim, the pickup delay pickup − the order's release (0 for the
    // generated tasks of quick.toml), over the tasks picked up; each task enters the window
    // (tasks.csv's release_s) at or after its order's release.
    let (mut ttd, mut delay, mut in_window) = (0.0, 0.0, 0.0);
    for row in tasks.lines().skip(1) {
        let c: Vec<&str> = row.split(',').collect();
        let t = |k: usize| c[k].parse::<f64>().ok();
        if let (Some(entry), Some(claim), Some(pickup)) = (t(5), t(6), t(7)) {
            ttd += pickup - claim;
            delay += pickup;
            in_window += pickup - entry;
        }
    }
    assert!(delay >= in_window - 1e-6);
    let (s_ttd, s_delay) = (
        s["ttd_s"].as_f64().unwrap(),
        s["pickup_delay_s"].as_f64().unwrap(),
    );
    assert!(
        (s_ttd - ttd).abs() < 0.1 && (s_delay - delay).abs() < 0.1,
        "{s_ttd} {ttd} {s_delay} {delay}"
    );
    assert!(s_delay > s_ttd, "tasks wait before they are claimed");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("delivered") && stdout.contains("makespan"),
        "{stdout}"
    );
}

/// An `--out` that cannot take files is refused before the episode, naming the path.
#[test]
fn an_unwritable_out_is_refused_before_the_episode() {
    for cmd in ["sim", "run"] {
        let mut c = dcmrta();
        c.args([
            cmd,
            "scenarios/quick.toml",
            "--quiet",
            "--out",
            "/proc/1/dcmrta-out",
        ]);
        let out = run_watched(c, Duration::from_secs(120));
        assert_eq!(out.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--out: cannot write /proc/1/dcmrta-out"),
            "{cmd}: {err}"
        );
    }
}

/// A scenario path that is a device (`/dev/zero` would read forever) is refused at once, named.
#[test]
fn a_device_as_scenario_is_refused_at_once() {
    for cmd in ["sim", "run"] {
        let mut c = dcmrta();
        c.args([cmd, "/dev/zero", "--quiet"]);
        let out = run_watched(c, Duration::from_secs(60));
        assert_eq!(out.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("/dev/zero") && err.contains("not a regular file"),
            "{cmd}: {err}"
        );
    }
}
