//! `dcmrta ls`: the runs of this user on this machine, from their folders in the run space:
//! each run's card (world pid, mode, robots, scenario: `ipc_transport::RunCard`) and its tick
//! bell (the ticks published so far), and whether the world still lives.

use ipc_transport::{RunSpace, TickBell};

/// One run as `dcmrta ls` shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Listed {
    /// The run id.
    pub id: String,
    /// The world's pid, from the run's card or its bell.
    pub world_pid: Option<u32>,
    /// True while the world process lives.
    pub live: bool,
    /// `lockstep` or `realtime`, from the card.
    pub mode: Option<String>,
    /// Robots of the scenario, from the card.
    pub robots: Option<usize>,
    /// The scenario's name, from the card.
    pub scenario: Option<String>,
    /// Snapshots published so far (the bell's rings).
    pub ticks: Option<u32>,
}

/// Every run with a folder in this user's run space, by id.
pub fn list() -> Vec<Listed> {
    RunSpace::list_runs()
        .into_iter()
        .filter_map(|id| {
            let space = RunSpace::new(&id).ok()?;
            let card = space.card();
            let bell = TickBell::open(&space).ok();
            let world_pid = card
                .as_ref()
                .map(|c| c.pid)
                .or(bell.as_ref().map(TickBell::world_pid))
                .filter(|&p| p != 0);
            // SAFETY: kill with signal 0 only asks whether the process exists.
            let live = world_pid.is_some_and(|p| unsafe { libc::kill(p as i32, 0) } == 0);
            Some(Listed {
                id,
                world_pid,
                live,
                mode: card.as_ref().map(|c| c.mode.clone()),
                robots: card.as_ref().map(|c| c.robots),
                scenario: card.map(|c| c.scenario),
                ticks: bell.map(|b| b.rings()),
            })
        })
        .collect()
}

/// The listing as the terminal shows it: a header and one line per run.
pub fn table(runs: &[Listed]) -> String {
    let opt = |v: Option<String>| v.unwrap_or_else(|| "?".into());
    let mut out = format!(
        "{:<20} {:>8} {:<24} {:<9} {:>6} {:>8}  {}\n",
        "RUN ID", "PID", "STATE", "MODE", "ROBOTS", "TICKS", "SCENARIO"
    );
    for r in runs {
        let state = if r.live {
            "live"
        } else {
            "stale (`dcmrta clean`)"
        };
        out.push_str(&format!(
            "{:<20} {:>8} {:<24} {:<9} {:>6} {:>8}  {}\n",
            r.id,
            opt(r.world_pid.map(|p| p.to_string())),
            state,
            opt(r.mode.clone()),
            opt(r.robots.map(|n| n.to_string())),
            opt(r.ticks.map(|n| n.to_string())),
            opt(r.scenario.clone()),
        ));
    }
    if runs.is_empty() {
        out.push_str("(no runs)\n");
    }
    out
}
