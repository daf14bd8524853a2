//! From an [`Observation`] to the model's input: plain per-decision features ([`Encoded`]) and
//! padded batches of them as tensors ([`Batch`]).
//!
//! Everything is relative to the decider and divided by `distance_scale_m`, so the same weights
//! serve any map position, window size and robot count. Non-finite distances (unreachable
//! origins) are clamped to [`FAR`] and flagged.
//!
//! | per task (`TASK_FEATURES`) | per robot (`ROBOT_FEATURES`) | decider (`ME_FEATURES`) |
//! |---|---|---|
//! | `k`, `l`, origin − me (x, y), destination − me (x, y), claimed, unreachable, available | position − me (x, y), busy distance `busy_s · v`, idle | position (x, y), ln(1 + robots), idle share of the others |
//!
//! Two pairwise terms enter the attention as geometric biases: task→robot, the distance a robot
//! still has to cover before it could reach the task's origin (`|s_r − o_t| + busy_r · v`), and
//! task→task, the distance from task i's destination to task j's origin (how well j chains
//! after i). The drive's start `s_r` is the robot's position (the regret baseline's estimate,
//! [`Observation::reach_m`]).
//!
//! Two more numbers serve the decoder's wait slot ([`super::AttentionConfig::wait_action`]):
//! whether the decider may wait at all (every available task has another robot that would reach
//! it sooner, [`Observation::someone_sooner`]), and how long it would wait (the longest, over
//! the available tasks, of the least busy distance among the robots sooner than it).

use candle_core::{Device, Result, Tensor};

use allocator::observation::{Observation, distance};

/// Features per task.
pub const TASK_FEATURES: usize = 9;
/// Features per other robot.
pub const ROBOT_FEATURES: usize = 4;
/// Features of the decider itself.
pub const ME_FEATURES: usize = 4;
/// Largest scaled distance; farther (or unreachable) counts as this far.
pub const FAR: f32 = 4.0;
/// Additive logit of a masked entry: `exp(MASKED)` is exactly 0 in f32, yet finite (no NaN).
pub const MASKED: f32 = -1.0e4;
/// Most other robots the tasks attend to. With more, only the robots soonest at some task (the
/// least task→robot distance over the tasks) enter the attention; the decider's own features,
/// the yielding prior and the wait test still count every robot. The network was trained
/// with at most 99 others, so every fleet of up to 129 robots is encoded whole.
pub const ATTENDED_ROBOTS: usize = 128;

/// One observation as plain numbers, ready to be batched.
#[derive(Clone, Debug, PartialEq)]
pub struct Encoded {
    /// Task ids, in observation order.
    pub ids: Vec<u32>,
    /// `ids.len() × TASK_FEATURES`, row-major.
    pub tasks: Vec<f32>,
    /// Which tasks the policy may choose.
    pub available: Vec<bool>,
    /// Number of other robots.
    pub n_robots: usize,
    /// `n_robots × ROBOT_FEATURES`, row-major.
    pub robots: Vec<f32>,
    /// The decider's features.
    pub me: [f32; ME_FEATURES],
    /// `ids.len() × n_robots`: scaled distance robot r still covers before reaching task t.
    pub task_robot: Vec<f32>,
    /// Per task: the least task→robot distance over *every* other robot, also those left out
    /// of the attention ([`ATTENDED_ROBOTS`]); +inf with no other robot.
    pub soonest: Vec<f32>,
    /// `ids.len() × ids.len()`: scaled distance from task i's destination to task j's origin.
    pub task_task: Vec<f32>,
    /// True when the decider may wait: every available task has another robot that would
    /// reach it sooner ([`Observation::someone_sooner`]).
    pub may_wait: bool,
    /// Scaled busy distance the decider would wait for: over the available tasks, the largest
    /// of the least `busy_s · v` among the robots sooner than it; 0 when it may not wait.
    pub wait_for: f32,
}

impl Encoded {
    /// Number of tasks.
    pub fn n_tasks(&self) -> usize {
        self.ids.len()
    }

    /// Number of available tasks.
    pub fn n_available(&self) -> usize {
        self.available.iter().filter(|&&a| a).count()
    }
}

/// `d / scale` clamped to ±[`FAR`]; [`FAR`] where `d` is not finite.
pub(crate) fn scaled(d: f32, scale: f32) -> f32 {
    if d.is_finite() {
        (d / scale).clamp(-FAR, FAR)
    } else {
        FAR
    }
}

/// The features of `obs`, distances divided by `scale_m` (> 0).
pub fn encode(obs: &Observation, scale_m: f32) -> Encoded {
    let me = obs.me.position;
    let v = if obs.max_speed.is_finite() && obs.max_speed > 0.0 {
        obs.max_speed
    } else {
        1.0
    };
    let nt = obs.tasks.len();
    let nr = obs.others.len();
    let mut tasks = Vec::with_capacity(nt * TASK_FEATURES);
    let mut available = Vec::with_capacity(nt);
    for t in obs.tasks {
        let unreachable = !(t.pickup_distance_m.is_finite() && t.length_m.is_finite());
        tasks.extend_from_slice(&[
            scaled(t.pickup_distance_m, scale_m),
            scaled(t.length_m, scale_m),
            scaled(t.origin[0] - me[0], scale_m),
            scaled(t.origin[1] - me[1], scale_m),
            scaled(t.destination[0] - me[0], scale_m),
            scaled(t.destination[1] - me[1], scale_m),
            t.claimed as u8 as f32,
            unreachable as u8 as f32,
            t.is_available() as u8 as f32,
        ]);
        available.push(t.is_available());
    }
    let mut robots = Vec::with_capacity(nr * ROBOT_FEATURES);
    let mut idle = 0usize;
    for r in obs.others {
        let busy = if r.busy_s.is_finite() {
            r.busy_s.max(0.0)
        } else {
            0.0
        };
        idle += (busy == 0.0) as usize;
        robots.extend_from_slice(&[
            scaled(r.position[0] - me[0], scale_m),
            scaled(r.position[1] - me[1], scale_m),
            scaled(busy * v, scale_m),
            (busy == 0.0) as u8 as f32,
        ]);
    }
    // Every other robot's straight line to every origin, once: the task→robot features and
    // the wait test both read it. Plain loops over the robots' coordinates as columns, which
    // the compiler vectorises; each value is `distance` to the bit.
    let xs: Vec<f32> = obs.others.iter().map(|r| r.position[0]).collect();
    let ys: Vec<f32> = obs.others.iter().map(|r| r.position[1]).collect();
    let busy_v: Vec<f32> = obs
        .others
        .iter()
        .map(|r| {
            let busy = if r.busy_s.is_finite() {
                r.busy_s.max(0.0)
            } else {
                0.0
            };
            busy * v
        })
        .collect();
    let mut lines = vec![0f32; nt * nr];
    let mut task_robot = vec![0f32; nt * nr];
    for (t, task) in obs.tasks.iter().enumerate() {
        let [ox, oy] = task.origin;
        let row = &mut lines[t * nr..(t + 1) * nr];
        for ((d, &x), &y) in row.iter_mut().zip(&xs).zip(&ys) {
            *d = ((x - ox) * (x - ox) + (y - oy) * (y - oy)).sqrt();
        }
        let out = &mut task_robot[t * nr..(t + 1) * nr];
        for ((o, &d), &b) in out.iter_mut().zip(&*row).zip(&busy_v) {
            *o = scaled(d + b, scale_m);
        }
    }
    let mut task_task = Vec::with_capacity(nt * nt);
    for a in obs.tasks {
        for b in obs.tasks {
            task_task.push(scaled(distance(a.destination, b.origin), scale_m));
        }
    }
    let (may_wait, wait_for) = wait_features(obs, &lines, &busy_v);
    let soonest: Vec<f32> = (0..nt)
        .map(|t| {
            task_robot[t * nr..(t + 1) * nr]
                .iter()
                .copied()
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    let (attended, robots, task_robot) = attend(nt, nr, robots, task_robot);
    Encoded {
        ids: obs.tasks.iter().map(|t| t.id).collect(),
        tasks,
        available,
        n_robots: attended,
        robots,
        me: [
            scaled(me[0], scale_m),
            scaled(me[1], scale_m),
            (1.0 + nr as f32).ln(),
            if nr > 0 { idle as f32 / nr as f32 } else { 0.0 },
        ],
        task_robot,
        soonest,
        task_task,
        may_wait,
        wait_for: scaled(wait_for, scale_m),
    }
}

/// The robot rows and task→robot columns of the [`ATTENDED_ROBOTS`] robots soonest at some
/// task (ties: the lower index), in their original order; everything as it is with no more
/// robots than that. Returns the number of robots kept.
fn attend(
    nt: usize,
    nr: usize,
    robots: Vec<f32>,
    task_robot: Vec<f32>,
) -> (usize, Vec<f32>, Vec<f32>) {
    if nr <= ATTENDED_ROBOTS {
        return (nr, robots, task_robot);
    }
    // Each robot's least distance over the tasks, row by row (the minimum is exact in any
    // order).
    let mut least = vec![f32::INFINITY; nr];
    for row in task_robot.chunks_exact(nr) {
        for (l, &d) in least.iter_mut().zip(row) {
            *l = l.min(d);
        }
    }
    let mut key: Vec<(f32, usize)> = least.into_iter().zip(0..).collect();
    let by_key = |a: &(f32, usize), b: &(f32, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    key.select_nth_unstable_by(ATTENDED_ROBOTS - 1, by_key);
    let mut keep: Vec<usize> = key[..ATTENDED_ROBOTS].iter().map(|&(_, j)| j).collect();
    keep.sort_unstable();
    let kept_robots = keep
        .iter()
        .flat_map(|&j| {
            robots[j * ROBOT_FEATURES..(j + 1) * ROBOT_FEATURES]
                .iter()
                .copied()
        })
        .collect();
    let kept_pairs = (0..nt)
        .flat_map(|t| keep.iter().map(move |&j| t * nr + j))
        .map(|i| task_robot[i])
        .collect();
    (ATTENDED_ROBOTS, kept_robots, kept_pairs)
}

/// `(may_wait, wait_for)` of the module doc, unscaled (metres at speed `v`), from `lines`
/// (task-major: every other robot's straight line to each task's origin) and `busy_v` (each
/// other robot's busy distance, as in the features).
fn wait_features(obs: &Observation, lines: &[f32], busy_v: &[f32]) -> (bool, f32) {
    let nr = obs.others.len();
    let mut any = false;
    let mut wait_for = 0.0f32;
    for (i, t) in obs.tasks.iter().enumerate() {
        if !t.is_available() {
            continue;
        }
        any = true;
        let row = &lines[i * nr..(i + 1) * nr];
        // [`Observation::someone_sooner`], from the lines at hand.
        let soonest = row
            .iter()
            .zip(obs.others)
            .map(|(d, r)| d + obs.busy_m(r))
            .fold(f32::INFINITY, f32::min);
        let mine = distance(obs.me.position, t.origin);
        // Not sooner, or not comparable (NaN): no wait, as `someone_sooner` says.
        if (mine - soonest).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return (false, 0.0);
        }
        let least = row
            .iter()
            .zip(busy_v)
            .filter(|&(d, b)| d + b < mine)
            .map(|(_, &b)| b)
            .fold(f32::INFINITY, f32::min);
        if least.is_finite() {
            wait_for = wait_for.max(least);
        }
    }
    (any, wait_for)
}

/// A padded batch of observations as tensors; `N` observations, `T` = most tasks of any,
/// `R` = most other robots of any, plus one always-present "nobody" robot slot at index 0 so
/// that cross-attention never sees an all-masked row.
#[derive(Clone, Debug)]
pub struct Batch {
    /// `[N, T, TASK_FEATURES]`.
    pub tasks: Tensor,
    /// `[N, R, ROBOT_FEATURES]` (R may be 0).
    pub robots: Tensor,
    /// `[N, ME_FEATURES]`.
    pub me: Tensor,
    /// `[N, T]`: 1 for a real task, 0 for padding.
    pub task_valid: Tensor,
    /// `[N, T]`: 0 for a real task, [`MASKED`] for padding (additive key mask).
    pub task_key_mask: Tensor,
    /// `[N, T]`: 0 for an available task, [`MASKED`] otherwise (additive pointer mask).
    pub choice_mask: Tensor,
    /// `[N, R + 1]`: additive key mask of the robot slots (slot 0 always 0).
    pub robot_key_mask: Tensor,
    /// `[N, T, R + 1]`: task→robot distance (slot 0: 0).
    pub task_robot: Tensor,
    /// `[N, T, T]`: task→task chaining distance.
    pub task_task: Tensor,
    /// `[N, T]`: the scaled pickup distance `k` (for the decoder's distance prior).
    pub pickup: Tensor,
    /// `[N, T]`: the scaled chaining distance, from the task's destination to the nearest
    /// origin of another task of the observation (0 when it is the only task).
    pub chain: Tensor,
    /// `[N, T]`: how much farther the decider is from the task than the soonest other robot
    /// (`k` − the least task→robot distance, at least 0; 0 without other robots); scaled.
    pub late: Tensor,
    /// `[N]`: 0 where the decider may wait, [`MASKED`] otherwise (additive mask of the wait slot).
    pub wait_mask: Tensor,
    /// `[N]`: [`Encoded::wait_for`].
    pub wait_for: Tensor,
    /// Number of tasks of each observation (the rest of its row is padding).
    pub n_tasks: Vec<usize>,
}

/// Pads `items` into one [`Batch`] on `device`. Every item needs at least one task.
pub fn batch(items: &[&Encoded], device: &Device) -> Result<Batch> {
    let n = items.len();
    if n == 0 || items.iter().any(|e| e.n_tasks() == 0) {
        candle_core::bail!("a batch needs at least one observation, each with a task");
    }
    let t = items.iter().map(|e| e.n_tasks()).max().unwrap_or(1);
    let r = items.iter().map(|e| e.n_robots).max().unwrap_or(0);
    let r1 = r + 1;
    let mut tasks = vec![0f32; n * t * TASK_FEATURES];
    let mut robots = vec![0f32; n * r * ROBOT_FEATURES];
    let mut me = vec![0f32; n * ME_FEATURES];
    let mut valid = vec![0f32; n * t];
    let mut key_mask = vec![MASKED; n * t];
    let mut choice = vec![MASKED; n * t];
    let mut robot_mask = vec![MASKED; n * r1];
    let mut tr = vec![0f32; n * t * r1];
    let mut tt = vec![0f32; n * t * t];
    let mut pickup = vec![0f32; n * t];
    let mut chain = vec![0f32; n * t];
    let mut late = vec![0f32; n * t];
    for (b, e) in items.iter().enumerate() {
        let nt = e.n_tasks();
        let nr = e.n_robots;
        let dst = b * t * TASK_FEATURES;
        tasks[dst..dst + nt * TASK_FEATURES].copy_from_slice(&e.tasks);
        let dst = b * r * ROBOT_FEATURES;
        robots[dst..dst + nr * ROBOT_FEATURES].copy_from_slice(&e.robots);
        me[b * ME_FEATURES..(b + 1) * ME_FEATURES].copy_from_slice(&e.me);
        for i in 0..nt {
            valid[b * t + i] = 1.0;
            key_mask[b * t + i] = 0.0;
            if e.available[i] {
                choice[b * t + i] = 0.0;
            }
            let k = e.tasks[i * TASK_FEATURES];
            pickup[b * t + i] = k;
            let next = (0..nt)
                .filter(|&j| j != i)
                .map(|j| e.task_task[i * nt + j])
                .fold(f32::INFINITY, f32::min);
            chain[b * t + i] = if next.is_finite() { next } else { 0.0 };
            let soonest = e.soonest[i];
            late[b * t + i] = if soonest.is_finite() {
                (k - soonest).max(0.0)
            } else {
                0.0
            };
            let row = (b * t + i) * r1;
            tr[row + 1..row + 1 + nr].copy_from_slice(&e.task_robot[i * nr..(i + 1) * nr]);
            let row = (b * t + i) * t;
            tt[row..row + nt].copy_from_slice(&e.task_task[i * nt..(i + 1) * nt]);
        }
        robot_mask[b * r1] = 0.0;
        for j in 0..nr {
            robot_mask[b * r1 + 1 + j] = 0.0;
        }
    }
    Ok(Batch {
        tasks: Tensor::from_vec(tasks, (n, t, TASK_FEATURES), device)?,
        robots: Tensor::from_vec(robots, (n, r, ROBOT_FEATURES), device)?,
        me: Tensor::from_vec(me, (n, ME_FEATURES), device)?,
        task_valid: Tensor::from_vec(valid, (n, t), device)?,
        task_key_mask: Tensor::from_vec(key_mask, (n, t), device)?,
        choice_mask: Tensor::from_vec(choice, (n, t), device)?,
        robot_key_mask: Tensor::from_vec(robot_mask, (n, r1), device)?,
        task_robot: Tensor::from_vec(tr, (n, t, r1), device)?,
        task_task: Tensor::from_vec(tt, (n, t, t), device)?,
        pickup: Tensor::from_vec(pickup, (n, t), device)?,
        chain: Tensor::from_vec(chain, (n, t), device)?,
        late: Tensor::from_vec(late, (n, t), device)?,
        wait_mask: Tensor::from_vec(
            items
                .iter()
                .map(|e| if e.may_wait { 0.0 } else { MASKED })
                .collect::<Vec<f32>>(),
            n,
            device,
        )?,
        wait_for: Tensor::from_vec(
            items.iter().map(|e| e.wait_for).collect::<Vec<f32>>(),
            n,
            device,
        )?,
        n_tasks: items.iter().map(|e| e.n_tasks()).collect(),
    })
}
