//! The 60-second version of the soak test: `scripts/soak` with 20 agents, killing and restarting
//! one every 5 s, must end with a PASS verdict (no task lost, no leftover shared memory, no
//! growth of RSS or fds beyond 10 %). The 30-minute, 200-agent soak is run by hand (see
//! docs/performance.md).

mod common;

use std::process::Command;
use std::time::Duration;

use common::*;

#[test]
fn one_minute_soak_passes() {
    let out = scratch("soak");
    let mut c = Command::new("bash");
    c.arg(repo("scripts/soak"))
        .args([
            "--agents",
            "20",
            "--minutes",
            "1",
            "--kill-every",
            "5",
            "--restart-every",
            "5",
        ])
        .arg("--out")
        .arg(&out)
        .env("DCMRTA_BIN", env!("CARGO_BIN_EXE_dcmrta"));
    let res = run_watched(c, Duration::from_secs(300));
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert_ok(&res, "scripts/soak");
    assert!(stdout.contains("soak verdict: PASS"), "{stdout}");
    assert!(stdout.contains("lost 0"), "{stdout}");
    assert!(
        stdout.contains("shared memory left behind: 0 files"),
        "{stdout}"
    );
    let killed: u32 = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("agents killed "))
        .and_then(|r| r.split(',').next())
        .and_then(|n| n.trim().parse().ok())
        .expect("killed count in the verdict");
    assert!(killed >= 5, "{stdout}");
}
