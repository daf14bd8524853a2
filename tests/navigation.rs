//! `dcmrta sim` on the goal scenarios (RVO2's Circle and Blocks): every agent reaches its goal,
//! bodies never overlap at a step, no agent enters an obstacle, and the thread count does not
//! change the result.

mod common;

use std::time::Duration;

use common::{assert_ok, dcmrta, repo, run_watched, scratch, shipped_scenario, summary};

fn sim(scenario: &str, extra: &[&str], name: &str) -> serde_json::Value {
    let out = scratch(name);
    let mut cmd = dcmrta();
    cmd.arg("sim")
        .arg(repo(scenario))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .args(extra);
    let result = run_watched(cmd, Duration::from_secs(300));
    assert_ok(&result, &format!("dcmrta sim {scenario} {extra:?}"));
    let s = summary(&out);
    assert!(out.join("final_positions.csv").is_file());
    s
}

#[test]
fn blocks_completes_without_penetration_or_overlap() {
    let s = sim("scenarios/blocks.toml", &[], "blocks");
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["agents"], 100);
    assert_eq!(s["agents_at_goal"], 100);
    assert!(s["ticks"].as_u64().unwrap() > 100, "{s}");
    assert!(
        s["max_obstacle_penetration_m"].as_f64().unwrap() <= 1e-3,
        "{s}"
    );
    assert!(s["min_separation_ratio"].as_f64().unwrap() >= 0.99, "{s}");
    assert_eq!(s["seed"], 1);
    assert!(s["source"].as_str().unwrap().ends_with("blocks.toml"));
}

#[test]
fn circle_is_separated_and_thread_count_does_not_matter() {
    let one = sim("scenarios/circle-250.toml", &["--agents", "80"], "circle-1");
    let two = sim(
        "scenarios/circle-250.toml",
        &["--agents", "80", "--threads", "2"],
        "circle-2",
    );
    for s in [&one, &two] {
        assert_eq!(s["outcome"], "completed", "{s}");
        assert_eq!(s["agents_at_goal"], 80);
        assert!(s["min_separation_ratio"].as_f64().unwrap() >= 0.99, "{s}");
    }
    assert_eq!(two["threads"], 2);
    for key in [
        "ticks",
        "min_separation_m",
        "lp3_agent_steps",
        "stuck_recoveries",
    ] {
        assert_eq!(one[key], two[key], "{key} differs between 1 and 2 threads");
    }
}

#[test]
fn bad_goal_scenarios_name_the_key() {
    let dir = scratch("bad-goals");
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        "name = \"b\"\n[goals]\nlayout = \"blocks\"\nagents = 7\n",
    )
    .unwrap();
    let out = run_watched(
        {
            let mut c = dcmrta();
            c.arg("sim").arg(&path).arg("--quiet");
            c
        },
        Duration::from_secs(60),
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("goals.agents") && err.contains("bad.toml"),
        "{err}"
    );
}

#[test]
fn separation_guard_keeps_warehouse_robots_apart() {
    // tight-100 with `orca.separation_guard = true`: the same 100 robots and 500 tasks, and no
    // two live bodies ever overlap (without the guard this seed has 6 robot-robot contacts).
    let dir = scratch("guard");
    let text = shipped_scenario("tight-100").replace(
        "safety_margin_m = 0.05",
        "safety_margin_m = 0.05\nseparation_guard = true",
    );
    assert!(text.contains("separation_guard = true"));
    let path = dir.join("tight-guard.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let mut cmd = dcmrta();
    cmd.arg("sim")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .arg("--quiet");
    let result = run_watched(cmd, Duration::from_secs(300));
    assert_ok(&result, "dcmrta sim tight-100 with the separation guard");
    let s = summary(&out);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["tasks_delivered"], 500, "{s}");
    assert_eq!(s["collisions_agent_agent"], 0, "{s}");
    let min = s["min_separation_m"].as_f64().unwrap();
    assert!(
        min >= 0.25 - 1e-4,
        "bodies of radius 0.125 m came within {min} m"
    );
}
