//! Another user against a run: the tests run as root (CI does) and play the other user as a
//! throwaway uid with no account on the machine ([`OTHER`]), through `setpriv`. That user can neither list, read, write, rename nor
//! clean a root run's files, nor join it; and a run space planted for a user (a symlink, a
//! folder of someone else) is refused by that user's processes before they create anything.
//!
//! Each test runs in a private mount namespace with a tmpfs of its own on `/dev/shm`
//! (`unshare --mount`, the test binary started again inside it), so what the other user plants
//! and what the runs create never touch the machine's `/dev/shm`.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::*;

const WATCHDOG: Duration = Duration::from_secs(120);
/// The other user: a uid no account has (checked), made up for these tests.
const OTHER: u32 = 64_999;

/// Both tests use the other user's run space: one at a time.
static OTHERS_SPACE: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Whether this test can switch users (root, with setpriv); if not it says so and does nothing.
fn can_switch_users() -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let setpriv = Path::new("/usr/bin/setpriv").exists();
    if !(root && setpriv) {
        eprintln!("skipped: needs root and /usr/bin/setpriv to play another user");
        return false;
    }
    let uid = OTHER.to_string();
    let taken = std::fs::read_to_string("/etc/passwd")
        .unwrap_or_default()
        .lines()
        .any(|l| l.split(':').nth(2) == Some(uid.as_str()));
    assert!(
        !taken,
        "uid {OTHER} has an account here: these tests need one nobody uses"
    );
    true
}

/// Set in the copy of the test binary that runs inside the private mount namespace.
const INSIDE: &str = "DCMRTA_TEST_PRIVATE_SHM";

/// Runs test `name` again in a private mount namespace with its own tmpfs on `/dev/shm` and
/// checks that it passed there; true when it did (the caller then returns). False inside that
/// namespace, or where no mount namespace can be made (said on stderr): the caller runs the test.
fn ran_in_private_shm(name: &str) -> bool {
    if std::env::var_os(INSIDE).is_some() {
        let mounts = std::fs::read_to_string("/proc/self/mountinfo").unwrap();
        assert!(
            mounts
                .lines()
                .any(|l| l.contains(" /dev/shm ") && l.contains(" dcmrta-test ")),
            "inside, /dev/shm is the test's own tmpfs:\n{mounts}"
        );
        return false;
    }
    let exe = std::env::current_exe().unwrap();
    let probe = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "true"])
        .status();
    if !probe.is_ok_and(|s| s.success()) {
        eprintln!("no private mount namespace here: running against the machine's /dev/shm");
        return false;
    }
    let mut c = Command::new("unshare");
    c.args(["--mount", "--propagation", "private", "/bin/sh", "-c"])
        .arg(r#"mount -t tmpfs -o mode=1777 dcmrta-test /dev/shm && exec "$@""#)
        .arg("sh")
        .arg(&exe)
        .args(["--exact", name, "--nocapture", "--test-threads", "1"])
        .env(INSIDE, "1")
        .stdin(Stdio::null());
    let o = run_watched(c, WATCHDOG + Duration::from_secs(30));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{name} in a private /dev/shm: {text}");
    assert!(
        text.contains("1 passed"),
        "{name} did not run there: {text}"
    );
    true
}

/// `program args` run as the other user, from the repository folder.
fn as_other(program: &str, args: &[&str]) -> Output {
    let mut c = Command::new("/usr/bin/setpriv");
    c.args([
        "--reuid",
        &OTHER.to_string(),
        "--regid",
        &OTHER.to_string(),
        "--clear-groups",
        "--",
        program,
    ])
    .args(args)
    .current_dir(env!("CARGO_MANIFEST_DIR"))
    .stdin(Stdio::null());
    run_watched(c, WATCHDOG)
}

#[test]
fn another_user_can_neither_read_write_rename_clean_nor_join_a_run() {
    if !can_switch_users()
        || ran_in_private_shm("another_user_can_neither_read_write_rename_clean_nor_join_a_run")
    {
        return;
    }
    let _one = OTHERS_SPACE.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("other-user");
    let out = dir.join("out");
    let mut run = spawn_run(
        Path::new("scenarios/quick.toml"),
        &["--mode", "realtime"],
        &out,
    );
    let children = wait_for_children(&run, 11, WATCHDOG);
    let run_id = arg_of(children[0], "--run-id").expect("a child names its run");
    std::thread::sleep(Duration::from_secs(1));
    let base = ipc_transport::shm_base();
    let files = shm_files_of(&run_id);
    let flat: Vec<&PathBuf> = files
        .iter()
        .filter(|p| p.parent() == Some(Path::new("/dev/shm")))
        .collect();
    assert!(!flat.is_empty(), "the run has shm objects: {files:?}");
    let denied = |o: &Output, what: &str| {
        assert!(!o.status.success(), "the other user could {what}: {o:?}");
    };
    denied(
        &as_other("/bin/ls", &[base.to_str().unwrap()]),
        "list the run space",
    );
    for f in &flat {
        denied(
            &as_other("/bin/cat", &[f.to_str().unwrap()]),
            "read a shm object",
        );
        denied(
            &as_other("/bin/sh", &["-c", &format!("echo x >> {}", f.display())]),
            "write a shm object",
        );
    }
    denied(
        &as_other("/bin/mv", &[base.to_str().unwrap(), "/dev/shm/stolen"]),
        "rename the run space",
    );
    // `clean` as the other user removes nothing of ours.
    let clean = as_other(
        env!("CARGO_BIN_EXE_dcmrta"),
        &["clean", "--run-id", &run_id],
    );
    for f in &files {
        assert!(
            f.exists(),
            "{} gone after the other user's clean: {clean:?}",
            f.display()
        );
    }
    // And says so, claiming no removal: the run is root's, whose live processes it cannot see.
    let said = String::from_utf8_lossy(&clean.stdout);
    assert!(
        said.contains("belong to uid 0, not to you: skipped") && !said.contains("removed"),
        "{clean:?}"
    );
    // An agent started by the other user with our run id joins its own space, not our run, and
    // gives up for want of a world there.
    let agent = as_other(
        env!("CARGO_BIN_EXE_dcmrta"),
        &[
            "agent",
            "scenarios/quick.toml",
            "--run-id",
            &run_id,
            "--id",
            "3",
            "--world-timeout-s",
            "1",
        ],
    );
    assert!(!agent.status.success(), "{agent:?}");
    // SAFETY: kill(2) on the run this test started.
    unsafe { libc::kill(run.id() as libc::pid_t, libc::SIGTERM) };
    let waited = Instant::now();
    while run.try_wait().unwrap().is_none() {
        assert!(waited.elapsed() < WATCHDOG, "run did not stop");
        std::thread::sleep(Duration::from_millis(50));
    }
    let s = summary(&out);
    assert_eq!(s["outcome"], "interrupted", "{s}");
    assert_eq!(violations(&s), 0, "{s}");
    assert_eq!(s["robots_failed"], 0, "{s}");
    assert_eq!(shm_files_of(&run_id), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(format!("/dev/shm/dcmrta-{OTHER}"));
}

#[test]
fn a_planted_run_space_is_refused_before_anything_is_created() {
    if !can_switch_users()
        || ran_in_private_shm("a_planted_run_space_is_refused_before_anything_is_created")
    {
        return;
    }
    let _one = OTHERS_SPACE.lock().unwrap_or_else(|e| e.into_inner());
    let planted = PathBuf::from(format!("/dev/shm/dcmrta-{OTHER}"));
    let target = scratch("planted-target");
    let out = std::env::temp_dir().join(format!("dcmrta-other-user-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::set_permissions(&out, std::os::unix::fs::PermissionsExt::from_mode(0o777)).unwrap();
    let run_as_other = || {
        as_other(
            env!("CARGO_BIN_EXE_dcmrta"),
            &[
                "run",
                "scenarios/quick.toml",
                "--quiet",
                "--out",
                out.join("r").to_str().unwrap(),
            ],
        )
    };
    // A symlink planted where the other user's runs would live.
    let _ = std::fs::remove_dir_all(&planted);
    let _ = std::fs::remove_file(&planted);
    std::os::unix::fs::symlink(&target, &planted).unwrap();
    let o = run_as_other();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("it is a symbolic link"), "{err}");
    assert_eq!(
        std::fs::read_dir(&target).unwrap().count(),
        0,
        "created through the link"
    );
    std::fs::remove_file(&planted).unwrap();
    // A folder of another user (root) in its place.
    std::fs::create_dir(&planted).unwrap();
    let o = run_as_other();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("belongs to uid 0"), "{err}");
    std::fs::remove_dir(&planted).unwrap();
    let _ = std::fs::remove_dir_all(&out);
}
