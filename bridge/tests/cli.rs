//! The bridge's command line refuses bad input by name, before it touches the network or the
//! run's shared memory. (Its integration tests also make cargo build the `dcmrta-bridge`
//! binary, which `tests/two_hosts.rs` of the workspace runs through `scripts/two-hosts`.)

use std::process::Command;

fn bridge(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dcmrta-bridge"))
        .args(args)
        .output()
        .expect("run dcmrta-bridge")
}

#[test]
fn a_host_name_that_would_break_the_keys_is_refused_by_name() {
    let o = bridge(&["join", "--run-id", "x1", "--host", "a/b"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--host \"a/b\""), "{err}");
}

#[test]
fn a_negative_link_timeout_is_refused_by_name() {
    let o = bridge(&["host", "--run-id", "x1", "--link-timeout-s=-1"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--link-timeout-s -1"), "{err}");
}
