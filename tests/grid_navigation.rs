//! Grid navigation (`navigation.mode = "grid"`) on small narrow maps written for these tests
//! (`tests/data/grid/`): a door crossed both ways, a dead end whose end is the delivery point
//! with idle robots parked in it, a forked pocket full of idle robots where every task
//! delivers, a swap through a 1-cell corridor, the door again with robots that pause on their own
//! (`[delays]`). Every episode must deliver every task with zero robot-robot contacts and no long
//! stall.

mod common;

use std::time::Duration;

use common::{assert_ok, dcmrta, repo, run_watched, scratch, summary};

/// `dcmrta sim` of `tests/data/grid/{name}.toml`; its summary.
fn sim(name: &str) -> serde_json::Value {
    let out = scratch(&format!("grid-{name}"));
    let mut cmd = dcmrta();
    cmd.arg("sim")
        .arg(repo(&format!("tests/data/grid/{name}.toml")))
        .arg("--out")
        .arg(&out)
        .arg("--quiet");
    assert_ok(&run_watched(cmd, Duration::from_secs(120)), name);
    summary(&out)
}

/// Every task delivered, no contact, bodies never closer than two radii, no stall over 30 s.
fn assert_flows(s: &serde_json::Value, tasks: u64) {
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["tasks_delivered"], tasks, "{s}");
    assert_eq!(s["collisions_agent_agent"], 0, "{s}");
    assert_eq!(s["collisions_agent_obstacle"], 0, "{s}");
    assert!(s["min_separation_m"].as_f64().unwrap() >= 0.25, "{s}");
    assert!(s["max_stall_s"].as_f64().unwrap() <= 30.0, "{s}");
}

#[test]
fn robots_cross_a_door_between_two_rooms_both_ways() {
    assert_flows(&sim("door"), 30);
}

#[test]
fn a_carrier_delivers_to_the_end_of_a_dead_end_where_idle_robots_are_parked() {
    assert_flows(&sim("deadend"), 4);
}

#[test]
fn carriers_deliver_into_a_branched_pocket_full_of_idle_robots() {
    // The pocket forks, so it is no single corridor; five idle robots fill it. They must come
    // out toward the carriers (an idle robot that a carrier wants to push deeper steps out
    // instead, `grid::make_way_out`), or every carrier waits at its mouth forever.
    assert_flows(&sim("branch"), 4);
}

#[test]
fn robots_that_pause_on_their_own_are_neither_run_into_nor_jam_the_door() {
    // door.toml with [delays]: a robot starts a pause of 0.5-3 s about every 10 s. A paused
    // robot does not carry out the move the protocol gave it, so the others must see it as an
    // obstacle over every cell it touches and their safety layer must stop them short of it.
    let s = sim("door-delays");
    assert!(s["pauses"].as_u64().unwrap() > 10, "{s}");
    assert_flows(&s, 30);
}

#[test]
fn two_robots_swap_sides_through_a_one_cell_corridor() {
    let s = sim("corridor");
    assert_flows(&s, 2);
    // Neither can pass the other inside the corridor: one of them waits for the other.
    assert!(s["makespan_s"].as_f64().unwrap() > 6.0, "{s}");
}
