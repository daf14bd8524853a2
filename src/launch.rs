//! `dcmrta run`: starts one `world` process and N `agent` processes (this same executable with
//! a role subcommand), waits for the episode, stops every child, and reports.
//!
//! Each agent's stderr goes to `OUT/logs/agent-K.log`; the world's progress goes to our stderr.
//! When the world exits, agents get [`AGENT_GRACE`] to leave on their own, then SIGKILL. Whatever
//! shared memory a crash left is removed here and reported, so a failed run never poisons the
//! next one.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ipc_transport::RunSpace;
use world::results::Summary;
use world::scenario::{Overrides, Scenario};

/// How long agents may take to leave after the world exited.
pub const AGENT_GRACE: Duration = Duration::from_secs(10);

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
    a
}

/// Runs `scenario_path` with world and agents as separate processes.
pub fn run(
    scenario_path: &Path,
    overrides: &Overrides,
    out: &Path,
    quiet: bool,
) -> Result<RunReport> {
    let scenario = Scenario::load(scenario_path, overrides)?;
    let n = scenario.file.robots.count;
    let run_id = RunSpace::fresh_id();
    let space = RunSpace::new(&run_id).map_err(|e| anyhow::anyhow!("{e}"))?;
    let exe = std::env::current_exe().context("cannot find the dcmrta executable")?;
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let args = override_args(overrides);

    let mut world = Command::new(&exe);
    world
        .arg("world")
        .arg(scenario_path)
        .args(["--run-id", &run_id])
        .arg("--out")
        .arg(out)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    if quiet {
        world.arg("--quiet");
    }
    let mut world = world.spawn().context("cannot start the world process")?;

    let mut agents: Vec<Child> = Vec::with_capacity(n);
    for id in 0..n {
        let log = File::create(logs.join(format!("agent-{id}.log")))?;
        let child = Command::new(&exe)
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
            Ok(c) => agents.push(c),
            Err(e) => {
                let _ = world.kill();
                kill_all(&mut agents);
                bail!("cannot start agent {id}: {e}");
            }
        }
    }

    let world_status = wait_forwarding_signals(&mut world, &mut agents)?;
    let grace = Instant::now() + AGENT_GRACE;
    let mut agents_killed = 0;
    for a in &mut agents {
        loop {
            if a.try_wait()?.is_some() {
                break;
            }
            if Instant::now() >= grace {
                let _ = a.kill();
                let _ = a.wait();
                agents_killed += 1;
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let leftovers = space.leftovers();
    if !leftovers.is_empty() {
        let _ = space.remove_all();
    }
    if !world_status.success() {
        bail!(
            "the world process failed ({world_status}); see the lines above and {}",
            logs.display()
        );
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

fn wait_forwarding_signals(world: &mut Child, agents: &mut [Child]) -> Result<ExitStatus> {
    ipc_transport::install_stop_handler();
    let mut forwarded = false;
    loop {
        if let Some(s) = world.try_wait()? {
            return Ok(s);
        }
        if ipc_transport::stop_requested() && !forwarded {
            // Ctrl-C from a terminal reaches the whole group already; a SIGTERM to us alone
            // must be passed on so children clean up.
            for c in std::iter::once(&*world).chain(agents.iter()) {
                // SAFETY: kill(2) with a child's pid and SIGTERM.
                unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGTERM) };
            }
            forwarded = true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn kill_all(agents: &mut [Child]) {
    for a in agents {
        let _ = a.kill();
        let _ = a.wait();
    }
}
