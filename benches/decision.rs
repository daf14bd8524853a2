//! Latency of one task-allocation decision, single thread: `Policy::choose` on an observation
//! of the paper's window (10 open tasks, 100 robots) and of the largest the runtime allows
//! (64 tasks, 1000 robots), for every policy; the attention policy with the shipped weights,
//! also where the decider is a candidate and the network runs (`attention_candidate`).
//!
//! `cargo bench --bench decision` (set `RAYON_NUM_THREADS=1`, as every agent process has). The
//! allocator is tuned as in every `dcmrta` process (`dcmrta::malloc`); `DCMRTA_MALLOC=system`
//! measures glibc's defaults.

use allocator::policy::POLICY_NAMES;
use allocator::rng::SplitMix64;
use allocator::{Observation, PathTable, RobotView, TaskView};
use attention::by_name;

fn main() {
    dcmrta::malloc::tune();
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: before any thread exists.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    }
    divan::main();
}

/// A warehouse-like observation: tasks and robots spread over a 32 m square, 30 % of the
/// others idle, a fifth of the tasks already claimed.
fn case(n_tasks: usize, n_robots: usize) -> (Vec<TaskView>, Vec<RobotView>) {
    let mut r = SplitMix64::new(7);
    let mut p = move || [r.uniform(0.0, 32.0) as f32, r.uniform(0.0, 32.0) as f32];
    let tasks = (0..n_tasks)
        .map(|i| {
            let (o, d) = (p(), p());
            TaskView {
                id: i as u32,
                origin: o,
                destination: d,
                pickup_distance_m: 1.3 * ((o[0] - 16.0).powi(2) + (o[1] - 16.0).powi(2)).sqrt(),
                length_m: 1.3 * ((o[0] - d[0]).powi(2) + (o[1] - d[1]).powi(2)).sqrt(),
                claimed: i % 5 == 4,
            }
        })
        .collect();
    let others = (1..n_robots)
        .map(|i| {
            let pos = p();
            RobotView {
                id: i as u32,
                position: pos,
                busy_s: if i % 10 < 3 {
                    0.0
                } else {
                    (i % 17) as f32 * 2.0
                },
            }
        })
        .collect();
    (tasks, others)
}

#[divan::bench(args = POLICY_NAMES, sample_count = 300)]
fn tasks10_robots100(bencher: divan::Bencher, name: &str) {
    decide(bencher, name, 10, 100);
}

#[divan::bench(args = POLICY_NAMES, sample_count = 100)]
fn tasks64_robots1000(bencher: divan::Bencher, name: &str) {
    decide(bencher, name, 64, 1000);
}

/// The learned policy where the decider is a candidate (it stands on an available task's
/// origin, so it may not wait): the network runs every time. In the cases above the decider
/// stands in the middle of the crowd and the attention policy may answer without it
/// (`attention::CANDIDATES`).
#[divan::bench(args = [(10, 100), (64, 1000)], sample_count = 100)]
fn attention_candidate(bencher: divan::Bencher, (n_tasks, n_robots): (usize, usize)) {
    let (tasks, _) = case(n_tasks, n_robots);
    let at = tasks[0].origin;
    decide_at(bencher, "attention", n_tasks, n_robots, at);
}

fn decide(bencher: divan::Bencher, name: &str, n_tasks: usize, n_robots: usize) {
    decide_at(bencher, name, n_tasks, n_robots, [16.0, 16.0]);
}

fn decide_at(bencher: divan::Bencher, name: &str, n_tasks: usize, n_robots: usize, at: [f32; 2]) {
    let (tasks, others) = case(n_tasks, n_robots);
    let mut policy = by_name(name).expect("policy");
    let me = RobotView::idle(0, at);
    // A policy that wants paths gets the host's table (here 1.3 × the straight lines;
    // the host's distance-field lookups are not part of the decision).
    let table: Vec<f32> = tasks
        .iter()
        .flat_map(|t| {
            std::iter::once(&me).chain(&others).map(|r| {
                1.3 * ((r.position[0] - t.origin[0]).powi(2)
                    + (r.position[1] - t.origin[1]).powi(2))
                .sqrt()
            })
        })
        .collect();
    let table = PathTable {
        others: others.len(),
        metres: &table,
    };
    let obs = Observation {
        me,
        max_speed: 1.0,
        time_s: 10.0,
        tasks: &tasks,
        others: &others,
        paths: policy
            .wants_paths()
            .then_some(&table as &dyn allocator::PathOracle),
    };
    bencher.bench_local(|| policy.choose(divan::black_box(&obs)));
}
