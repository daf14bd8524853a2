//! Interoperable inputs and outputs, end to end with the release binary: MovingAI `.scen`
//! starts (`robots.scen`), League of Robot Runners problems (`dcmrta import lorr`), explicit
//! task lists (`tasks.file`) and the Kei18/mapf-visualizer plan (`dcmrta export
//! mapf-visualizer`).

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;
use scenario::map::{Cell, GridMap};
use scenario::{Overrides, Scenario};
use world::trajectory::{Frame, TrajectoryReader};

const WATCHDOG: Duration = Duration::from_secs(120);

/// An 8x6 map: a wall in column 3 with a gap in row 5, a blocked cell at (6, 1).
const MAP: &str = "type octile\nheight 6\nwidth 8\nmap\n...@....\n...@..@.\n...@....\n...@....\n...@....\n........\n";

fn map() -> GridMap {
    GridMap::parse(MAP, Path::new("m.map"), 0.5).unwrap()
}

fn sim(scenario: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut c = dcmrta();
    c.arg("sim")
        .arg(scenario)
        .arg("--quiet")
        .args(extra)
        .arg("--out")
        .arg(out);
    let o = run_watched(c, WATCHDOG);
    assert_ok(&o, "sim");
    o
}

fn first_frame(dir: &Path) -> Frame {
    let mut r = TrajectoryReader::open(&dir.join("trajectory.bin")).unwrap();
    let mut f = Frame::default();
    assert!(r.next_frame(&mut f).unwrap());
    f
}

/// One row of `tasks.csv`: points in metres, times in seconds.
#[derive(Debug)]
struct TaskRow {
    origin: [f32; 2],
    destination: [f32; 2],
    release_s: f64,
    delivery_s: Option<f64>,
}

fn task_rows(dir: &Path) -> Vec<TaskRow> {
    let text = std::fs::read_to_string(dir.join("tasks.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            let f = |i: usize| v[i].parse::<f32>().unwrap();
            TaskRow {
                origin: [f(1), f(2)],
                destination: [f(3), f(4)],
                release_s: v[5].parse().unwrap(),
                delivery_s: v[8].parse().ok(),
            }
        })
        .collect()
}

fn centre(map: &GridMap, c: Cell) -> [f32; 2] {
    map.cell_center(c).into()
}

#[test]
fn scen_starts_are_where_the_simulator_places_the_robots() {
    let dir = scratch("scen");
    std::fs::write(dir.join("m.map"), MAP).unwrap();
    let starts: [Cell; 5] = [(7, 0), (0, 5), (4, 2), (1, 1), (7, 5)];
    let mut scen = String::from("version 1\n");
    for (x, y) in starts {
        scen.push_str(&format!("0\tm.map\t8\t6\t{x}\t{y}\t0\t0\t1.0\n"));
    }
    std::fs::write(dir.join("s.scen"), &scen).unwrap();
    let toml = "name = \"scen\"\n[map]\npath = \"m.map\"\n[robots]\ncount = 5\nscen = \"s.scen\"\n\
                [tasks]\ncount = 6\nwindow = 3\ngenerator = \"uniform\"\n[sim]\nmax_time_s = 300.0\n";
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    let out = dir.join("out");
    sim(&dir.join("s.toml"), &out, &[]);
    let f = first_frame(&out);
    let map = map();
    assert_eq!(f.robots.len(), 5);
    for (r, &cell) in f.robots.iter().zip(&starts) {
        assert_eq!(r.position, centre(&map, cell), "robot at {cell:?}");
    }
    // --agents takes the first N starts of the file.
    let out3 = dir.join("out3");
    sim(
        &dir.join("s.toml"),
        &out3,
        &["--agents", "3", "--seed", "9"],
    );
    let f = first_frame(&out3);
    let placed: Vec<[f32; 2]> = f.robots.iter().map(|r| r.position).collect();
    let want: Vec<[f32; 2]> = starts[..3].iter().map(|&c| centre(&map, c)).collect();
    assert_eq!(placed, want);
}

#[test]
fn bad_scen_is_named_with_file_line_and_field() {
    let dir = scratch("badscen");
    std::fs::write(dir.join("m.map"), MAP).unwrap();
    let toml = "[map]\npath = \"m.map\"\n[robots]\ncount = 2\nscen = \"s.scen\"\n[tasks]\ngenerator = \"uniform\"\n";
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    let cases = [
        // (6, 1) is blocked.
        (
            "version 1\n0\tm.map\t8\t6\t0\t0\t0\t0\t0\n0\tm.map\t8\t6\t6\t1\t0\t0\t0\n",
            "s.scen:3: field `start_x`",
            "blocked",
        ),
        (
            "version 1\n0\tm.map\t8\t7\t0\t0\t0\t0\t0\n0\tm.map\t8\t7\t1\t0\t0\t0\t0\n",
            "s.scen:2: field `map_height`",
            "the map has 6 rows",
        ),
        (
            "version 1\n0\tm.map\t8\t6\t0\tten\t0\t0\t0\n",
            "s.scen:2: field `start_y`",
            "not a whole number",
        ),
        (
            "version 1\n0\tm.map\t8\t6\t0\t0\t0\t0\t0\n",
            "s.scen: has 1 agents",
            "robots.count asks for 2",
        ),
    ];
    for (body, at, what) in cases {
        std::fs::write(dir.join("s.scen"), body).unwrap();
        let mut c = dcmrta();
        c.arg("sim").arg(dir.join("s.toml")).arg("--quiet");
        let o = run_watched(c, WATCHDOG);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(
            err.contains(at) && err.contains(what),
            "{at}, {what}: {err}"
        );
    }
}

/// Writes a LoRR problem on `MAP` (width 8: location = row*8+col) with the given task file.
fn lorr_problem(dir: &Path, tasks: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    std::fs::write(dir.join("maps/m.map"), MAP).unwrap();
    // Agents at (0,0), (7,5), (5,3); a fourth line beyond teamSize is ignored.
    std::fs::write(dir.join("p.agents"), "4\n0\n47\n29\n1\n").unwrap();
    std::fs::write(dir.join("p.tasks"), tasks).unwrap();
    let p = dir.join("p.json");
    std::fs::write(
        &p,
        "{\n  \"mapFile\": \"maps/m.map\",\n  \"agentFile\": \"p.agents\",\n  \"taskFile\": \"p.tasks\",\n  \"teamSize\": 3,\n  \"numTasksReveal\": 1.5,\n  \"taskAssignmentStrategy\": \"roundrobin\"\n}\n",
    )
    .unwrap();
    p
}

/// `dcmrta import lorr PROBLEM --out OUT`, whatever its outcome.
fn import_output(problem: &Path, out: &Path) -> std::process::Output {
    let mut c = dcmrta();
    c.args(["import", "lorr"])
        .arg(problem)
        .arg("--out")
        .arg(out);
    run_watched(c, WATCHDOG)
}

fn import(problem: &Path, out: &Path, extra: &[&str]) -> String {
    let mut c = dcmrta();
    c.args(["import", "lorr"])
        .arg(problem)
        .arg("--out")
        .arg(out)
        .args(extra);
    let o = run_watched(c, WATCHDOG);
    assert_ok(&o, "import lorr");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn lorr_random_starts_replace_a_missing_agent_file_reproducibly() {
    let dir = scratch("lorrrandom");
    let p = lorr_problem(&dir, "3\n23,42\n33,36,6\n24\n");
    std::fs::remove_file(dir.join("p.agents")).unwrap();
    // Without the agent file the import names it.
    let o = import_output(&p, &dir.join("x.toml"));
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("p.agents: cannot read"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // With --random-starts: distinct free cells of the largest region, the same for a seed.
    let starts = |name: &str, seed: &str| {
        let out = dir.join(name);
        let stdout = import(&p, &out, &["--random-starts", seed]);
        assert!(
            stdout.contains(&format!("starts drawn at random (--random-starts {seed})")),
            "{stdout}"
        );
        Scenario::load(&out, &Overrides::default())
            .unwrap()
            .starts
            .unwrap()
    };
    let (a, b, other) = (
        starts("a.toml", "7"),
        starts("b.toml", "7"),
        starts("c.toml", "8"),
    );
    assert_eq!(a, b, "one seed, one draw");
    assert_ne!(a, other, "another seed, another draw");
    let map = map();
    let region = map.largest_component();
    let mut seen = a.clone();
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen.len(), 3, "distinct cells: {a:?}");
    assert!(a.iter().all(|c| region.contains(c)), "{a:?}");
}

#[test]
fn lorr_import_notes_count_what_was_kept_and_map_delays_or_refuse_them_by_name() {
    // The multi-errand task is the second: keeping one task drops no errand.
    let dir = scratch("lorrnotes");
    let p = lorr_problem(&dir, "3\n23,42\n33,36,6\n24\n");
    let stdout = import(&p, &dir.join("a.toml"), &["--tasks", "1"]);
    assert!(stdout.contains("kept the first 1 of 3 tasks"), "{stdout}");
    assert!(!stdout.contains("errands dropped"), "{stdout}");
    let stdout = import(&p, &dir.join("b.toml"), &["--tasks", "2"]);
    assert!(
        stdout.contains("1 intermediate errands dropped"),
        "{stdout}"
    );
    // The 2026 format: agentSize is named as not used; delayConfig becomes [delays].
    let json = std::fs::read_to_string(&p).unwrap().replace(
        "\"numTasksReveal\": 1.5,",
        "\"numTasksReveal\": 1.5, \"agentSize\": 1.0, \"delayConfig\": {\"seed\": 0, \"minDelay\": 10, \"maxDelay\": 30, \"pDelay\": 0.01},",
    );
    std::fs::write(&p, json).unwrap();
    let stdout = import(&p, &dir.join("c.toml"), &[]);
    assert!(
        stdout.contains("agentSize = 1 cells is not used"),
        "{stdout}"
    );
    assert!(
        stdout.contains(
            "delayConfig mapped to [delays]: a robot pauses with probability 0.01 a kit step"
        ),
        "{stdout}"
    );
    assert!(
        stdout.contains("for 10-30 steps (5-15 s, uniform)"),
        "{stdout}"
    );
    // The scenario it wrote pauses robots at that rate and length, and runs.
    let delays = Scenario::load(&dir.join("c.toml"), &Overrides::default())
        .unwrap()
        .file
        .delays;
    assert!(
        (delays.rate_per_s - -(0.99f64.ln()) / 0.5).abs() < 1e-12,
        "{delays:?}"
    );
    assert_eq!((delays.min_s, delays.max_s), (5.0, 15.0));
    // What cannot be mapped is refused by name.
    let bad = std::fs::read_to_string(&p)
        .unwrap()
        .replace("\"pDelay\": 0.01", "\"pDelay\": 1.5");
    std::fs::write(&p, bad).unwrap();
    let mut c = dcmrta();
    c.args(["import", "lorr"])
        .arg(&p)
        .arg("--out")
        .arg(dir.join("d.toml"));
    let o = run_watched(c, Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("delayConfig.pDelay = 1.5"), "{err}");
}

#[test]
fn lorr_problems_import_in_both_task_formats() {
    let map = map();
    let starts = [(0, 0), (7, 5), (5, 3)];
    // 2024: errand lists; (1,4)->(6,0) via (4,4); (7,2)->(2,5); (0,3)->(0,3) is a one-errand task.
    let dir = scratch("lorr2024");
    let p = lorr_problem(&dir, "# 2024 format\n3\n33,36,6\n23,42\n24\n");
    let out = dir.join("scenarios/l24.toml");
    let stdout = import(&p, &out, &[]);
    assert!(
        stdout.contains("3 robots, 3 of 3 tasks, window 5"),
        "{stdout}"
    );
    assert!(
        stdout.contains("1 intermediate errands dropped"),
        "{stdout}"
    );
    let s = Scenario::load(&out, &Overrides::default()).unwrap();
    assert_eq!(s.file.robots.count, 3);
    assert_eq!(s.file.tasks.window, 5, "ceil(1.5 x 3)");
    assert_eq!(s.starts.as_deref(), Some(&starts[..]));
    assert_eq!(
        s.file.map.path.canonicalize().unwrap(),
        dir.join("maps/m.map").canonicalize().unwrap()
    );
    let want = [((1, 4), (6, 0)), ((7, 2), (2, 5)), ((0, 3), (0, 3))];
    let tasks = s.task_list.as_ref().unwrap();
    assert_eq!(tasks.len(), 3);
    for (t, &(o, d)) in tasks.iter().zip(&want) {
        assert_eq!(
            (t.origin, t.destination, t.release_s),
            (map.cell_center(o), map.cell_center(d), 0.0)
        );
    }
    // The imported scenario runs to completion, robots starting on the agent file's cells.
    let res = dir.join("res");
    sim(&out, &res, &[]);
    let f = first_frame(&res);
    for (r, &c) in f.robots.iter().zip(&starts) {
        assert_eq!(r.position, centre(&map, c));
    }
    let rows = task_rows(&res);
    assert_eq!(rows.len(), 3);
    for (row, &(o, d)) in rows.iter().zip(&want) {
        assert_eq!(
            (row.origin, row.destination),
            (centre(&map, o), centre(&map, d))
        );
        assert!(row.delivery_s.is_some(), "delivered: {row:?}");
    }

    // 2023: one location per task; visits by default, pairs on request.
    let dir = scratch("lorr2023");
    let p = lorr_problem(&dir, "5\n33\n6\n23\n42\n24\n");
    let out = dir.join("l23.toml");
    let stdout = import(&p, &out, &["--copy-map"]);
    assert!(stdout.contains("each is a visit"), "{stdout}");
    assert!(dir.join("l23.map").exists());
    let s = Scenario::load(&out, &Overrides::default()).unwrap();
    let visits: Vec<_> = s
        .task_list
        .unwrap()
        .iter()
        .map(|t| (t.origin, t.destination))
        .collect();
    let cells = [(1, 4), (6, 0), (7, 2), (2, 5), (0, 3)];
    assert_eq!(
        visits,
        cells
            .iter()
            .map(|&c| (map.cell_center(c), map.cell_center(c)))
            .collect::<Vec<_>>()
    );
    let res = dir.join("res");
    sim(&out, &res, &[]);
    assert!(
        task_rows(&res).iter().all(|r| r.delivery_s.is_some()),
        "every visit delivered"
    );
    let out = dir.join("pairs.toml");
    let stdout = import(&p, &out, &["--single", "pair", "--tasks", "1"]);
    assert!(stdout.contains("kept the first 1 of 2 tasks"), "{stdout}");
    let s = Scenario::load(&out, &Overrides::default()).unwrap();
    let pairs: Vec<_> = s
        .task_list
        .unwrap()
        .iter()
        .map(|t| (t.origin, t.destination))
        .collect();
    assert_eq!(
        pairs,
        vec![(map.cell_center((1, 4)), map.cell_center((6, 0)))]
    );
}

#[test]
fn bad_lorr_problem_is_named_with_file_line_and_field() {
    let dir = scratch("lorrbad");
    // Location 11 = (3, 1) is in the wall.
    let p = lorr_problem(&dir, "2\n33\n11\n");
    let o = import_output(&p, &dir.join("x.toml"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("p.tasks:3: field `location`: 11 = cell (col 3, row 1) is a blocked cell"),
        "{err}"
    );
    assert!(!dir.join("x.toml").exists());
}

#[test]
fn task_file_release_times_hold_tasks_back() {
    let dir = scratch("tasklist");
    std::fs::write(dir.join("m.map"), MAP).unwrap();
    std::fs::write(
        dir.join("t.csv"),
        "# three tasks\norigin_col,origin_row,destination_col,destination_row,release_s\n0,5,7,5,0\n7,0,0,0,3.2\n4,4,1,1,20\n",
    )
    .unwrap();
    let toml = "[map]\npath = \"m.map\"\n[robots]\ncount = 2\n[tasks]\ncount = 3\nfile = \"t.csv\"\n[sim]\nmax_time_s = 300.0\n";
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    let out = dir.join("out");
    sim(&dir.join("s.toml"), &out, &[]);
    let map = map();
    let rows = task_rows(&out);
    let want = [
        ((0, 5), (7, 5), 0.0),
        ((7, 0), (0, 0), 3.2),
        ((4, 4), (1, 1), 20.0),
    ];
    assert_eq!(rows.len(), 3);
    for (row, &(o, d, release)) in rows.iter().zip(&want) {
        assert_eq!(
            (row.origin, row.destination),
            (centre(&map, o), centre(&map, d))
        );
        // Released at the first tick (dt 0.25 s) at or after its release time.
        assert!(
            row.release_s >= release && row.release_s < release + 0.25 + 1e-6,
            "{row:?} vs {release}"
        );
        assert!(row.delivery_s.is_some(), "delivered: {row:?}");
    }
    // A bad line is named with the file, line and column.
    std::fs::write(
        dir.join("t.csv"),
        "origin_col,origin_row,destination_col,destination_row,release_s\n0,5,7,5,0\n3,2,0,0,1\n0,0,0,0,2\n",
    )
    .unwrap();
    let mut c = dcmrta();
    c.arg("sim").arg(dir.join("s.toml")).arg("--quiet");
    let o = run_watched(c, WATCHDOG);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("t.csv:3: field `origin_col`: cell (3, 2) is a blocked cell"),
        "{err}"
    );
}

#[test]
fn mapf_visualizer_plan_is_the_trajectory_in_cells() {
    let dir = scratch("mapfvis");
    let out = dir.join("out");
    sim(&repo("scenarios/quick.toml"), &out, &["--agents", "6"]);
    let mut c = dcmrta();
    c.args(["export", "mapf-visualizer"]).arg(&out);
    let o = run_watched(c, WATCHDOG);
    assert_ok(&o, "export");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let plan_path = out.join("mapf-visualizer.txt");
    let map_path = out.join("mapf-visualizer.map");
    assert!(
        stdout.contains(&format!(
            "mapf-visualizer {} {}",
            map_path.display(),
            plan_path.display()
        )),
        "{stdout}"
    );
    // The map is the scenario's, cell for cell.
    let exported = GridMap::load(&map_path, 0.5).unwrap();
    let scenario = GridMap::load(&repo("maps/open_64.map"), 0.5).unwrap();
    assert_eq!(exported, scenario);
    // One line per logged frame (every tick at 6 robots), six cells each, equal to the log's
    // positions mapped to the cells that hold them.
    let plan = std::fs::read_to_string(&plan_path).unwrap();
    let mut reader = TrajectoryReader::open(&out.join("trajectory.bin")).unwrap();
    assert_eq!(reader.header().stride, 1);
    let ticks = summary(&out)["ticks"].as_u64().unwrap() as usize;
    let mut frame = Frame::default();
    let mut lines = plan.lines();
    let mut n = 0;
    while reader.next_frame(&mut frame).unwrap() {
        let line = lines.next().expect("a line per frame");
        let (t, rest) = line.split_once(':').unwrap();
        assert_eq!(t.parse::<u32>().unwrap(), frame.tick);
        assert_eq!(frame.tick as usize, n, "one line per step");
        assert!(rest.ends_with("),"), "{line}");
        let cells: Vec<Cell> = rest
            .trim_end_matches(',')
            .split("),")
            .map(|p| {
                let (x, y) = p
                    .trim_start_matches('(')
                    .trim_end_matches(')')
                    .split_once(',')
                    .unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        assert_eq!(cells.len(), 6, "{line}");
        for (r, cell) in frame.robots.iter().zip(&cells) {
            assert_eq!(
                scenario.cell_of(r.position.into()),
                Some(*cell),
                "tick {}",
                frame.tick
            );
        }
        n += 1;
    }
    assert!(lines.next().is_none(), "no extra lines");
    assert_eq!(n, ticks + 1, "ticks 0..=last");
}

#[test]
fn run_and_sim_agree_on_a_scenario_of_scen_starts_and_a_task_list() {
    // Every process of a run loads the scenario with its .scen and task list: the world's
    // referee and the agents must see the same starts and tasks, so a lockstep run gives the
    // very same results as sim.
    let dir = scratch("mpinterop");
    std::fs::write(dir.join("m.map"), MAP).unwrap();
    std::fs::write(
        dir.join("s.scen"),
        "version 1\n0\tm.map\t8\t6\t0\t0\t0\t0\t0\n0\tm.map\t8\t6\t7\t5\t0\t0\t0\n0\tm.map\t8\t6\t5\t0\t0\t0\t0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("t.csv"),
        "origin_col,origin_row,destination_col,destination_row,release_s\n1,1,7,4,0\n6,3,0,5,0.5\n4,0,2,2,2\n0,4,5,5,4\n",
    )
    .unwrap();
    let toml = "name = \"mp\"\n[map]\npath = \"m.map\"\n[robots]\ncount = 3\nscen = \"s.scen\"\n\
                [tasks]\ncount = 4\nwindow = 2\nfile = \"t.csv\"\n[sim]\nmax_time_s = 300.0\n";
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    let (sim_out, run_out) = (dir.join("sim"), dir.join("run"));
    sim(&dir.join("s.toml"), &sim_out, &[]);
    let mut c = dcmrta();
    c.arg("run")
        .arg(dir.join("s.toml"))
        .args(["--quiet", "--mode", "lockstep", "--out"])
        .arg(&run_out);
    assert_ok(&run_watched(c, WATCHDOG), "run");
    for file in ["tasks.csv", "positions.csv"] {
        let a = std::fs::read_to_string(sim_out.join(file)).unwrap();
        let b = std::fs::read_to_string(run_out.join(file)).unwrap();
        assert_eq!(a, b, "{file} differs between sim and run");
    }
    assert_eq!(summary(&run_out)["tasks_delivered"], 4);
}
