//! The allocation front door: every policy runs an episode through `dcmrta sim`, the
//! attention policy loads the shipped weights or those named by `[policy] weights`, and
//! `dcmrta train` / `dcmrta eval` write what they promise (curve, checkpoints, resume, one row
//! per run, a summary).

mod common;

use std::time::Duration;

use common::*;

const WATCHDOG: Duration = Duration::from_secs(300);

fn sim(args: &[&str]) -> std::process::Output {
    let mut c = dcmrta();
    c.args(args);
    run_watched(c, WATCHDOG)
}

#[test]
fn every_policy_completes_the_quick_episode() {
    for policy in ["auction", "attention", "lookahead"] {
        let out = scratch(&format!("policy-{policy}"));
        let o = sim(&[
            "sim",
            "scenarios/quick.toml",
            "--policy",
            policy,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_ok(&o, policy);
        let s = summary(&out);
        assert_eq!(s["policy"], policy);
        assert_eq!(s["outcome"], "completed", "{s}");
        assert_eq!(s["tasks_lost"], 0);
    }
}

#[test]
fn weights_key_is_relative_to_the_scenario_and_errors_name_it() {
    let dir = scratch("weights-key");
    std::fs::copy(
        repo("models/attention.safetensors"),
        dir.join("w.safetensors"),
    )
    .unwrap();
    std::fs::copy(repo("models/attention.json"), dir.join("w.json")).unwrap();
    let scenario = dir.join("s.toml");
    std::fs::write(
        &scenario,
        format!(
            "[map]\npath = \"{}\"\n[robots]\ncount = 4\n[tasks]\ncount = 8\n[policy]\nname = \"attention\"\nweights = \"w.safetensors\"\n",
            repo("maps/open_64.map").display()
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let o = sim(&[
        "sim",
        scenario.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o, "sim with weights key");
    assert_eq!(summary(&out)["outcome"], "completed");

    std::fs::remove_file(dir.join("w.json")).unwrap();
    let o = sim(&["sim", scenario.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("policy.weights") && err.contains("w.json"),
        "{err}"
    );
}

#[test]
fn train_writes_curve_and_checkpoints_and_resumes() {
    let out = scratch("train");
    let o = out.to_str().unwrap();
    let args = |steps: &'static str, resume: bool| {
        let mut v = vec![
            "train",
            "scenarios/quick.toml",
            "--out",
            o,
            "--steps",
            steps,
            "--batch",
            "2",
            "--episode-tasks",
            "12",
            "--checkpoint-every",
            "1",
            "--validate-every",
            "2",
            "--validate-instances",
            "2",
        ];
        if resume {
            v.push("--resume");
        }
        v
    };
    let r = sim(&args("2", false));
    assert_ok(&r, "train");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("[train]") && err.contains("2/2"), "{err}");
    for f in [
        "curve.csv",
        "checkpoint.safetensors",
        "checkpoint.json",
        "state.json",
        "best.safetensors",
        "attention.safetensors",
        "attention.json",
        "train.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let r = sim(&args("3", true));
    assert_ok(&r, "train --resume");
    let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let steps: Vec<&str> = curve
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(steps, ["0", "1", "2", "3"], "{curve}");
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("state.json")).unwrap()).unwrap();
    assert_eq!(state["step"], 3);
    // The trained weights drive a simulation.
    let sim_out = out.join("sim");
    let r = sim(&[
        "eval",
        "scenarios/quick.toml",
        "--policies",
        "nearest,attention",
        "--seeds",
        "1..=2",
        "--tasks",
        "10",
        "--agents",
        "3,5",
        "--weights",
        out.join("attention.safetensors").to_str().unwrap(),
        "--out",
        sim_out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_ok(&r, "eval");
    let runs = std::fs::read_to_string(sim_out.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 2 * 2 * 2, "{runs}");
    let md = std::fs::read_to_string(sim_out.join("summary.md")).unwrap();
    assert!(md.contains("| quick | 3 | attention |"), "{md}");
    assert!(md.contains("| quick | 5 | nearest |"), "{md}");
}

#[test]
fn attention_agents_as_processes_match_the_simulator() {
    // Every agent process loads the weights and decides on one thread; in lockstep the
    // episode must be the one `sim` computes.
    let dir = scratch("attention-run");
    let (run, simd) = (dir.join("run"), dir.join("sim"));
    for (cmd, out) in [("run", &run), ("sim", &simd)] {
        let o = sim(&[
            cmd,
            "scenarios/quick.toml",
            "--policy",
            "attention",
            "--agents",
            "6",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_ok(&o, cmd);
    }
    let a = std::fs::read_to_string(run.join("tasks.csv")).unwrap();
    let b = std::fs::read_to_string(simd.join("tasks.csv")).unwrap();
    assert_eq!(a, b);
    assert_eq!(summary(&run)["outcome"], "completed");
}

#[test]
fn calibrate_wait_tries_each_reach_and_keeps_the_rule_s_choice() {
    let out = scratch("calibrate-wait");
    // A best.* left by an earlier run in the folder must not survive this one.
    std::fs::write(out.join("best.safetensors"), b"stale").unwrap();
    // quick.toml has 10 robots: calibrate the reach for 10, keep the shipped one for 5.
    let r = sim(&[
        "calibrate-wait",
        "scenarios/quick.toml",
        "--weights",
        "models/attention.safetensors",
        "--reaches",
        "0.5,40",
        "--keep-robots",
        "5",
        "--seeds",
        "1..=2",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let (_, shipped) = attention::model::WaitReach::read(&repo("models/attention.safetensors"))
        .expect("shipped weights have a wait slot");
    for (file, reach) in [
        ("reach-0.5m.safetensors", 0.5),
        ("reach-40m.safetensors", 40.0),
    ] {
        let (cfg, law) = attention::model::WaitReach::read(&out.join(file)).unwrap();
        let scale = cfg.distance_scale_m as f64;
        assert!(
            (law.metres(10, scale) - reach).abs() < 1e-3 * reach,
            "{file}: {law:?}"
        );
        // The reach for 5 robots is the trained one.
        let kept = shipped.metres(5, scale);
        assert!(
            (law.metres(5, scale) - kept).abs() < 1e-3 * kept,
            "{file}: {law:?}"
        );
    }
    let md = std::fs::read_to_string(out.join("calibration.md")).unwrap();
    assert_eq!(
        md.lines().filter(|l| l.contains("| quick |")).count(),
        2,
        "{md}"
    );
    // Two baselines and two candidates, two seeds each.
    for dir in ["baselines", "reach-0.5m", "reach-40m"] {
        let runs = std::fs::read_to_string(out.join(dir).join("runs.csv")).unwrap();
        let want = if dir == "baselines" { 1 + 2 * 2 } else { 1 + 2 };
        assert_eq!(runs.lines().count(), want, "{dir}: {runs}");
    }
    // Either a candidate qualified (exit 0, best.* written, marked in the table) or none did
    // (exit 1, said so, nothing written): the rule's verdict, whichever it is, is consistent.
    let best = out.join("best.safetensors");
    if r.status.success() {
        attention::model::WaitReach::read(&best).expect("best.* is a chosen candidate");
        assert!(md.contains("(chosen)"), "{md}");
        assert!(String::from_utf8_lossy(&r.stdout).contains("chosen:"));
    } else {
        assert_eq!(r.status.code(), Some(1));
        assert!(!best.exists());
        assert!(!md.contains("(chosen)"), "{md}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains("no candidate reach"), "{err}");
    }
}

#[test]
fn calibrate_wait_refuses_a_model_without_a_wait_slot_by_flag() {
    let out = scratch("calibrate-nowait");
    let r = sim(&[
        "calibrate-wait",
        "scenarios/quick.toml",
        "--weights",
        "models/attention-nowait.safetensors",
        "--reaches",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("--weights") && err.contains("wait_action"),
        "{err}"
    );
}

#[test]
fn a_binary_copied_anywhere_still_has_the_shipped_model() {
    // The shipped weights are built into the binary (`attention::model::SHIPPED_WEIGHTS`, whose
    // bytes the attention crate's tests compare with models/): a copy in another folder, run
    // from the root directory, decides with them.
    let dir = scratch("moved-binary");
    let bin = dir.join("dcmrta");
    std::fs::copy(env!("CARGO_BIN_EXE_dcmrta"), &bin).unwrap();
    let out = dir.join("out");
    let mut c = std::process::Command::new(&bin);
    c.current_dir("/").args([
        "sim",
        repo("scenarios/quick.toml").to_str().unwrap(),
        "--policy",
        "attention",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let o = run_watched(c, WATCHDOG);
    assert_ok(&o, "moved binary, attention");
    let s = summary(&out);
    assert_eq!(s["policy"], "attention");
    assert_eq!(s["outcome"], "completed", "{s}");
}
