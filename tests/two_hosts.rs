//! Robots on another host over Zenoh (`dcmrta-bridge`, docs/multihost.md), end to end through
//! `scripts/two-hosts`: two network namespaces joined by a veth pair, each with a private
//! `/dev/shm`, the world and its bridge in one, the agents and theirs in the other. A lockstep
//! episode gives `sim`'s `tasks.csv`; a link cut for longer than the bridge's timeout fails the
//! remote robots (their tasks re-open, none is lost) and they rejoin when the link is back.
//!
//! Needs root, `ip` and `unshare`. Without them the tests say so and pass, unless
//! `DCMRTA_REQUIRE_NETNS` is set (as `.ci/run` does), where they fail.

mod common;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use common::*;

const WATCHDOG: Duration = Duration::from_secs(300);

/// Whether network namespaces can be made here; `false` after saying the test is skipped.
fn netns_or_skip(test: &str) -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let tools = ["ip", "unshare"].iter().all(|t| {
        Command::new(t)
            .arg("-V")
            .output()
            .is_ok_and(|o| o.status.success())
    });
    if root && tools {
        return true;
    }
    assert!(
        std::env::var_os("DCMRTA_REQUIRE_NETNS").is_none(),
        "DCMRTA_REQUIRE_NETNS is set but this is not root with ip and unshare"
    );
    eprintln!("SKIPPED {test}: needs root, ip (iproute2) and unshare");
    false
}

/// `scripts/two-hosts SCENARIO OUT EXTRA...` under the watchdog; its output, whatever its exit.
fn two_hosts_output(scenario: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut c = Command::new(repo("scripts/two-hosts"));
    c.arg(scenario)
        .arg(out)
        .args(extra)
        .env("DCMRTA_BIN", env!("CARGO_BIN_EXE_dcmrta"));
    run_watched(c, WATCHDOG)
}

/// `scripts/two-hosts SCENARIO OUT EXTRA...`, which must succeed; its output.
fn two_hosts(scenario: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let o = two_hosts_output(scenario, out, extra);
    assert_ok(&o, "scripts/two-hosts");
    o
}

/// A certificate authority in `dir` (`ca.crt`) and, signed by it, `world.crt`/`world.key`
/// (subjectAltName IP:10.231.0.1, the world host's address in scripts/two-hosts) and
/// `agents.crt`/`agents.key`, made with openssl.
fn certificates(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let script = r#"set -e
openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.crt -days 2 -subj /CN=dcmrta-test-ca
for who in world agents; do
  openssl req -newkey rsa:2048 -nodes -keyout $who.key -out $who.csr -subj /CN=$who
  printf "subjectAltName=IP:10.231.0.1,DNS:$who\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth,clientAuth\n" > $who.ext
  openssl x509 -req -in $who.csr -CA ca.crt -CAkey ca.key -CAcreateserial -out $who.crt -days 2 -extfile $who.ext
done"#;
    let mut c = Command::new("bash");
    c.args(["-c", script]).current_dir(dir);
    assert_ok(&run_watched(c, Duration::from_secs(60)), "openssl");
}

/// `scenarios/quick.toml` copied into `dir`, patient with a loaded machine: lockstep equals sim
/// only while every answer meets `sim.deadline_ms`, so it is 20 s here; the world gives up on
/// agents that do not join within 15 s.
fn quick(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("quick.toml");
    let text = shipped_scenario("quick").replace(
        "[sim]\n",
        "[sim]\ndeadline_ms = 20000\njoin_timeout_s = 15.0\n",
    );
    assert!(
        text.contains("deadline_ms = 20000"),
        "quick.toml has no [sim] table"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// `dcmrta sim` of `scn` into `out`.
fn sim(scn: &Path, out: &Path) {
    let mut c = dcmrta();
    c.arg("sim").arg(scn).arg("--quiet").arg("--out").arg(out);
    assert_ok(&run_watched(c, WATCHDOG), "sim");
}

#[test]
fn a_lockstep_run_with_every_robot_on_the_other_host_is_the_sim_episode() {
    if !netns_or_skip("a_lockstep_run_with_every_robot_on_the_other_host_is_the_sim_episode") {
        return;
    }
    let dir = scratch("two-hosts-lockstep");
    let scn = quick(&dir);
    let sim_out = dir.join("sim");
    sim(&scn, &sim_out);
    let out = dir.join("two");
    let o = two_hosts(&scn, &out, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("10 remote agents on host b"), "{stdout}");
    let s = summary(&out);
    assert_eq!(s["mode"], "lockstep", "{s}");
    assert_eq!(s["tasks_delivered"], s["tasks_total"], "{s}");
    assert_eq!(s["tasks_lost"], 0, "{s}");
    assert_eq!(s["deadline_misses"], 0, "{s}");
    assert_eq!(violations(&s), 0, "{s}");
    for file in ["tasks.csv", "positions.csv"] {
        assert_eq!(
            std::fs::read_to_string(sim_out.join(file)).unwrap(),
            std::fs::read_to_string(out.join(file)).unwrap(),
            "{file}: two hosts against sim"
        );
    }
}

#[test]
fn a_cut_link_fails_the_remote_robots_and_they_rejoin_when_it_is_back() {
    if !netns_or_skip("a_cut_link_fails_the_remote_robots_and_they_rejoin_when_it_is_back") {
        return;
    }
    let dir = scratch("two-hosts-cut");
    // Realtime at 8x: the 8 s cut is longer than the bridge's 5 s link timeout. Robots 4 and 5
    // stay on the world's host, so the episode goes on through the cut.
    let scn = scenario(&dir, 6, 40, 10, "realtime_factor = 8.0");
    let out = dir.join("two");
    let o = two_hosts(&scn, &out, &["--agents", "4", "--cut", "3:8"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("link down for 8 s"), "{stderr}");
    let s = summary(&out);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert!(
        s["robots_failed"].as_u64().unwrap() >= 4,
        "every remote robot failed: {s}"
    );
    assert_eq!(
        s["tasks_delivered"], s["tasks_total"],
        "they rejoined and delivered: {s}"
    );
    assert_eq!(s["tasks_lost"], 0, "{s}");
    // Nothing the cut held back reaches the world as a stranger's message.
    assert_eq!(violations(&s), 0, "{s}");
    let host_log = std::fs::read_to_string(out.join("logs/bridge-host.log")).unwrap();
    assert!(host_log.contains("host b silent"), "{host_log}");
    // Back after the cut: a robot that never rejoined would end as Failed.
    let positions = std::fs::read_to_string(out.join("positions.csv")).unwrap();
    for line in positions.lines().skip(1).take(4) {
        assert!(
            !line.contains(",Failed,"),
            "a remote robot did not rejoin: {line}"
        );
    }
}

#[test]
fn mutual_tls_runs_the_episode_and_keeps_a_host_of_another_authority_out() {
    if !netns_or_skip("mutual_tls_runs_the_episode_and_keeps_a_host_of_another_authority_out") {
        return;
    }
    let dir = scratch("two-hosts-tls");
    let (ours, theirs) = (dir.join("ours"), dir.join("theirs"));
    certificates(&ours);
    certificates(&theirs);
    let tls = ours.to_str().unwrap();
    let scn = quick(&dir);

    // Both bridges' certificates signed by one authority: the episode runs over TLS as it does
    // in one process.
    let out = dir.join("tls");
    two_hosts(&scn, &out, &["--tls", tls]);
    let s = summary(&out);
    assert_eq!(s["tasks_delivered"], s["tasks_total"], "{s}");
    let sim_out = dir.join("sim");
    sim(&scn, &sim_out);
    assert_eq!(
        std::fs::read_to_string(sim_out.join("tasks.csv")).unwrap(),
        std::fs::read_to_string(out.join("tasks.csv")).unwrap()
    );
    let host_config = std::fs::read_to_string(out.join("zenoh-host.json5")).unwrap();
    assert!(
        host_config.contains("tls/10.231.0.1:7447") && host_config.contains("enable_mtls: true")
    );

    // An agent host whose certificate another authority signed gets no snapshot, and no robot
    // of it joins.
    let out = dir.join("outsider");
    let o = two_hosts_output(
        &scn,
        &out,
        &["--tls", tls, "--join-tls", theirs.to_str().unwrap()],
    );
    assert!(!o.status.success(), "the outsider's run completed");
    let join_log = std::fs::read_to_string(out.join("logs/bridge-join.log")).unwrap();
    assert!(
        join_log.contains("no snapshot from the world's host"),
        "{join_log}"
    );
    let world_log = std::fs::read_to_string(out.join("logs/world.log")).unwrap();
    assert!(
        world_log.contains("only 0 of 10 agents joined"),
        "{world_log}"
    );
}
