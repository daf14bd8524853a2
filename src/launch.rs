//! `dcmrta run`: starts one `world` process and N `agent` processes (this same executable with
//! a role subcommand), waits for the episode, stops every child, and reports.
//!
//! Each agent's stderr goes to `OUT/logs/agent-K.log`. The world's stderr comes to us through a
//! pipe: its progress lines drive our progress display (`crate::progress`), every other line
//! goes to `OUT/logs/world.log`, and its warnings and errors are shown on our stderr as well.
//! When the world exits, agents get [`AGENT_GRACE`] to leave on their own, then SIGKILL. Whatever
//! shared memory a crash left is removed here and reported, so a failed run never poisons the
//! next one.

use std::fs::File;
use std::io::{BufRead as _, BufReader, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ipc_transport::RunSpace;
use scenario::{Overrides, Scenario};
use world::progress::EpisodeProgress;
use world::results::Summary;

use crate::progress::{Display, Reporter, episode_status};

/// How long agents may take to leave after the world exited.
pub const AGENT_GRACE: Duration = Duration::from_secs(10);

/// A child process of the run, reaped with `wait4` so its CPU time and peak memory are known.
#[derive(Debug)]
struct Proc {
    role: &'static str,
    id: Option<usize>,
    child: Child,
    usage: Option<Usage>,
}

/// Resources a child used, from `wait4`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Usage {
    /// User CPU time; seconds.
    pub user_s: f64,
    /// System CPU time; seconds.
    pub sys_s: f64,
    /// Peak resident set size; KiB.
    pub max_rss_kb: i64,
    /// Exit code, or 128 + signal number.
    pub exit: i32,
}

impl Proc {
    fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Reaps the child if it has exited (or waits for it when `block`); true once reaped.
    fn reap(&mut self, block: bool) -> bool {
        if self.usage.is_some() {
            return true;
        }
        let mut status = 0;
        // SAFETY: zeroed rusage is a valid out-parameter; wait4 on our own child's pid.
        let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
        let flags = if block { 0 } else { libc::WNOHANG };
        let r = unsafe { libc::wait4(self.pid() as libc::pid_t, &mut status, flags, &mut ru) };
        if r <= 0 {
            return false;
        }
        let exit = if libc::WIFEXITED(status) {
            libc::WEXITSTATUS(status)
        } else {
            128 + libc::WTERMSIG(status)
        };
        let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        self.usage = Some(Usage {
            user_s: secs(ru.ru_utime),
            sys_s: secs(ru.ru_stime),
            max_rss_kb: ru.ru_maxrss,
            exit,
        });
        true
    }

    fn kill(&mut self) {
        if self.usage.is_none() {
            // SAFETY: the child is not reaped yet, so its pid is still ours.
            unsafe { libc::kill(self.pid() as libc::pid_t, libc::SIGKILL) };
            self.reap(true);
        }
    }
}

/// What `run` did.
#[derive(Debug)]
pub struct RunReport {
    /// The world's summary.
    pub summary: Summary,
    /// The run id.
    pub run_id: String,
    /// Agents that had to be killed after the episode.
    pub agents_killed: usize,
    /// Shared-memory files found after every process had exited (removed since).
    pub leftovers: Vec<PathBuf>,
}

/// Makes the child get SIGTERM when this process dies (`PR_SET_PDEATHSIG`), even by SIGKILL:
/// the world then writes its summary and removes the run's shared memory, and agents leave,
/// instead of playing on without anyone to stop them.
fn stop_with_parent(cmd: &mut Command) {
    use std::os::unix::process::CommandExt as _;
    // SAFETY: getpid is async-signal-safe and runs before the fork.
    let parent = unsafe { libc::getpid() };
    // SAFETY: the closure runs in the child between fork and exec and calls only
    // async-signal-safe functions (prctl, getppid, raise).
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong);
            // The parent may have died between the fork and the prctl.
            if libc::getppid() != parent {
                libc::raise(libc::SIGTERM);
            }
            Ok(())
        });
    }
}

/// The command-line flags that must reach every child so all processes see the same scenario.
pub fn override_args(o: &Overrides) -> Vec<String> {
    let mut a = Vec::new();
    if let Some(n) = o.agents {
        a.extend(["--agents".into(), n.to_string()]);
    }
    if let Some(s) = o.seed {
        a.extend(["--seed".into(), s.to_string()]);
    }
    if let Some(p) = &o.policy {
        a.extend(["--policy".into(), p.clone()]);
    }
    if let Some(m) = o.mode {
        a.extend(["--mode".into(), m.to_string()]);
    }
    if let Some(n) = o.navigation {
        a.extend(["--navigation".into(), n.to_string()]);
    }
    a
}

/// Refuses, before any process starts, a run whose snapshot service would need more shared
/// memory than `/dev/shm` has free: it grows with the square of the robot count
/// ([`ipc_transport::snapshot_segment_bytes`]), so this is what bounds the processes of one run.
fn check_shared_memory(robots: usize) -> Result<()> {
    let path = c"/dev/shm";
    // SAFETY: statvfs writes the struct it is given; the path is a valid C string.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut st) } != 0 {
        // Nothing to measure against; iceoryx2 reports its own error if the segment fails.
        return Ok(());
    }
    shared_memory_fits(robots, st.f_bavail as u64 * st.f_frsize as u64)
}

/// [`check_shared_memory`] against `free` bytes.
fn shared_memory_fits(robots: usize, free: u64) -> Result<()> {
    let need = ipc_transport::snapshot_segment_bytes(robots);
    if need > free {
        anyhow::bail!(
            "robots.count = {robots}: the snapshot service of a run with {robots} robot processes \
             needs {:.1} GiB of shared memory and /dev/shm has {:.1} GiB free (it grows with the \
             square of the robot count); run fewer robots, or play the scenario in one process \
             with `dcmrta sim`",
            need as f64 / (1u64 << 30) as f64,
            free as f64 / (1u64 << 30) as f64,
        );
    }
    Ok(())
}

/// Runs `scenario` (loaded from `scenario_path` with `overrides`, which every child gets again
/// and checks by its digest) with world and agents as separate processes; the robots in
/// `external` get no agent process (their brains are started by the user, with the run id and
/// secret printed on stderr).
pub fn run(
    scenario: &Scenario,
    scenario_path: &Path,
    overrides: &Overrides,
    out: &Path,
    quiet: bool,
    external: &[u32],
) -> Result<RunReport> {
    // What the world would refuse (no room for the robots) is refused before any process
    // starts, naming the scenario.
    world::referee::World::new(scenario)
        .with_context(|| format!("scenario {}", scenario_path.display()))?;
    let n = scenario.file.robots.count;
    if let Some(&id) = external.iter().find(|&&id| id as usize >= n) {
        bail!("--external {id}: the scenario has robots 0..{n} (robots.count = {n})");
    }
    check_shared_memory(n)?;
    let run_id = RunSpace::fresh_id();
    let space = RunSpace::new(&run_id).map_err(|e| anyhow::anyhow!("{e}"))?;
    let exe = std::env::current_exe().context("cannot find the dcmrta executable")?;
    let logs = out.join("logs");
    // Before any process starts: an episode is not run to its end only to find that its
    // results cannot be kept.
    world::results::check_writable(&logs).context("--out")?;
    let args = override_args(overrides);

    // Only this run's processes know it: a hello without it is refused (see `AgentState::run_token`).
    let secret = format!("{:016x}", ipc_transport::fresh_secret());
    let mut world = Command::new(&exe);
    stop_with_parent(&mut world);
    world.env(ipc_transport::RUN_SECRET_ENV, &secret);
    world
        .arg("world")
        .arg(scenario_path)
        .args(["--run-id", &run_id])
        .arg("--out")
        .arg(out)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if quiet {
        world.arg("--quiet");
    } else {
        world.arg("--progress-lines");
    }
    let world_log = logs.join("world.log");
    let world_log = File::create(&world_log)
        .with_context(|| format!("cannot create {}", world_log.display()))?;
    let mut world = world.spawn().context("cannot start the world process")?;
    let relay = world.stderr.take().map(|stderr| {
        let progress = Reporter::new(Display::choose(quiet), "run", "tasks", 0, 0);
        std::thread::spawn(move || relay_world_stderr(stderr, world_log, progress))
    });
    let mut world = Proc {
        role: "world",
        id: None,
        child: world,
        usage: None,
    };

    for &id in external {
        // Needed even with --quiet: without it the external robot cannot join.
        crate::progress::above_bars(|| {
            eprintln!(
                "dcmrta: robot {id} is external: start its brain with {}={secret} for run \
                 {run_id}, e.g. `{}={secret} python clients/python/examples/brain.py {run_id} \
                 {id}`",
                ipc_transport::RUN_SECRET_ENV,
                ipc_transport::RUN_SECRET_ENV,
            )
        });
    }
    let mut agents: Vec<Proc> = Vec::with_capacity(n);
    for id in (0..n).filter(|&id| !external.contains(&(id as u32))) {
        let log = File::create(logs.join(format!("agent-{id}.log")))?;
        let mut agent = Command::new(&exe);
        stop_with_parent(&mut agent);
        agent.env(ipc_transport::RUN_SECRET_ENV, &secret);
        let child = agent
            .arg("agent")
            .arg(scenario_path)
            .args(["--run-id", &run_id, "--id", &id.to_string()])
            .args(&args)
            .env("RAYON_NUM_THREADS", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn();
        match child {
            Ok(c) => agents.push(Proc {
                role: "agent",
                id: Some(id),
                child: c,
                usage: None,
            }),
            Err(e) => {
                world.kill();
                agents.iter_mut().for_each(Proc::kill);
                bail!("cannot start agent {id}: {e}");
            }
        }
    }
    let mut pids = String::from("role,id,pid\n");
    for p in std::iter::once(&world).chain(&agents) {
        pids += &format!(
            "{},{},{}\n",
            p.role,
            p.id.map_or(String::new(), |i| i.to_string()),
            p.pid()
        );
    }
    std::fs::write(out.join("pids.csv"), pids)?;

    let world_exit = wait_forwarding_signals(&mut world, &mut agents);
    // The world's stderr ends with the world: the relay has seen every line and cleared the bar.
    if let Some(relay) = relay {
        let _ = relay.join();
    }
    let grace = Instant::now() + AGENT_GRACE;
    let mut agents_killed = 0;
    for a in &mut agents {
        while !a.reap(false) {
            if Instant::now() >= grace {
                a.kill();
                agents_killed += 1;
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let mut table = String::from("role,id,pid,user_s,sys_s,max_rss_kb,exit\n");
    for p in std::iter::once(&world).chain(&agents) {
        if let Some(u) = p.usage {
            table += &format!(
                "{},{},{},{:.3},{:.3},{},{}\n",
                p.role,
                p.id.map_or(String::new(), |i| i.to_string()),
                p.pid(),
                u.user_s,
                u.sys_s,
                u.max_rss_kb,
                u.exit
            );
        }
    }
    std::fs::write(out.join("processes.csv"), table)?;
    let leftovers = space.leftovers();
    if !leftovers.is_empty() {
        let _ = space.remove_all();
    }
    match world_exit {
        0 | 1 => {}
        code => bail!(
            "the world process failed (exit {code}); see the lines above and {}",
            logs.join("world.log").display()
        ),
    }
    let text = std::fs::read_to_string(out.join("summary.json"))
        .with_context(|| format!("the world wrote no {}/summary.json", out.display()))?;
    let summary: Summary = serde_json::from_str(&text)?;
    Ok(RunReport {
        summary,
        run_id,
        agents_killed,
        leftovers,
    })
}

/// Reads the world's stderr to its end: progress lines update `progress`; every other line is
/// appended to `log`, and shown on our stderr too unless it is a routine log event.
fn relay_world_stderr(stderr: ChildStderr, mut log: File, mut progress: Reporter) {
    let mut input = BufReader::new(stderr);
    let mut buf = Vec::new();
    loop {
        buf.clear();
        match input.read_until(b'\n', &mut buf) {
            Ok(0) | Err(_) => break,
            Ok(_) => {}
        }
        let line = String::from_utf8_lossy(&buf);
        let line = line.trim_end_matches(['\n', '\r']);
        if let Some(p) = EpisodeProgress::parse(line) {
            progress.update(false, || episode_status("run", &p));
            continue;
        }
        let _ = writeln!(log, "{line}");
        if !crate::logging::is_routine(line) {
            crate::progress::above_bars(|| eprintln!("{line}"));
        }
    }
    progress.finish();
}

/// Waits for the world; on SIGINT/SIGTERM passes SIGTERM on to every child. Returns the
/// world's exit code (128 + signal when killed).
fn wait_forwarding_signals(world: &mut Proc, agents: &mut [Proc]) -> i32 {
    ipc_transport::install_stop_handler();
    let mut forwarded = false;
    loop {
        if world.reap(false) {
            return world.usage.map_or(2, |u| u.exit);
        }
        if ipc_transport::stop_requested() && !forwarded {
            // Ctrl-C from a terminal reaches the whole group already; a SIGTERM to us alone
            // must be passed on so children clean up.
            for p in std::iter::once(&*world).chain(agents.iter()) {
                if p.usage.is_none() {
                    // SAFETY: kill(2) on a child that is not reaped yet.
                    unsafe { libc::kill(p.pid() as libc::pid_t, libc::SIGTERM) };
                }
            }
            forwarded = true;
        }
        // Reap agents that ended early so no zombies pile up during long runs.
        for a in agents.iter_mut() {
            a.reap(false);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_too_large_for_the_shared_memory_is_refused_naming_the_count() {
        const GIB: u64 = 1 << 30;
        assert!(
            shared_memory_fits(1000, GIB).is_ok(),
            "1000 robots need about 0.18 GiB"
        );
        let e = shared_memory_fits(4000, GIB).unwrap_err().to_string();
        assert!(e.starts_with("robots.count = 4000:"), "{e}");
        assert!(e.contains("2.3 GiB") && e.contains("1.0 GiB free"), "{e}");
        assert!(e.contains("dcmrta sim"), "{e}");
    }
}
