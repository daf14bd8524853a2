//! The wait test by auction: may the decider claim nothing this time because the robots it
//! knows would take every available task sooner, *all at once*?
//!
//! The `defer` rule's test ([`super::defer::someone_sooner_at`]) looks at each task alone, so
//! one robot about to be free beside several tasks makes every other robot near them wait,
//! although it can take only one. This test runs a sequential single-item auction (Koenig et
//! al. 2006) among the decider and the other robots it knows: the (robot, task) pair with the
//! lowest reach (empty drive plus busy distance, by the caller's [`Reach`]) is sold first, then
//! the lowest among the robots and tasks left, and so on. The decider is *outbid* when every
//! available task is sold to another robot before the decider wins one. A tie goes to the
//! decider, and a robot takes a task from it only by more than [`DEFER_MARGIN_M`], so being
//! outbid implies the `defer` rule's test: the fleet still cannot stall.
//!
//! Only pairs sooner than the decider's own pair for the same task can be sold before the
//! decider's, so the auction runs over those alone: at most `tasks × robots` pairs, usually far
//! fewer, sorted once.

use super::defer::DEFER_MARGIN_M;
use crate::observation::{Observation, Reach};

/// A pair of the auction: reach in metres, task index, bidder (`None`: the decider).
type Bid = (f32, usize, Option<usize>);

/// `Some(busy)` when the robots of `obs.others` would take every available task before the
/// decider wins one, with `busy` the largest remaining busy distance (`busy_s · v`, metres)
/// among the winners: how long the decider would wait at most. `None` when the decider wins a
/// task or nothing is available.
pub fn outbid(obs: &Observation, reach: Reach) -> Option<f32> {
    let mut bids: Vec<Bid> = Vec::new();
    let mut any = false;
    for (t, task) in obs.tasks.iter().enumerate() {
        if !task.is_available() {
            continue;
        }
        any = true;
        let mine = obs.drive_m(t, None, reach);
        bids.push((mine, t, None));
        for j in 0..obs.others.len() {
            let theirs = obs.reach_of(t, j, reach);
            if mine - theirs > DEFER_MARGIN_M {
                bids.push((theirs, t, Some(j)));
            }
        }
    }
    if !any {
        return None;
    }
    // Lowest reach first; at equal reach the decider first, then by task and robot index.
    bids.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then_with(|| a.2.is_some().cmp(&b.2.is_some()))
            .then_with(|| a.1.cmp(&b.1))
            .then_with(|| a.2.cmp(&b.2))
    });
    let mut sold = vec![false; obs.tasks.len()];
    let mut taken = vec![false; obs.others.len()];
    let mut wait_for = 0.0f32;
    for (_, t, who) in bids {
        if sold[t] {
            continue;
        }
        // The decider's own bid for an unsold task: it wins that task.
        let j = who?;
        if taken[j] {
            continue;
        }
        sold[t] = true;
        taken[j] = true;
        wait_for = wait_for.max(obs.busy_m(&obs.others[j]));
    }
    Some(wait_for)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::{RobotView, TaskView};
    use crate::policy::defer::someone_sooner_at;
    use crate::rng::SplitMix64;

    fn task(id: u32, origin: [f32; 2], k: f32) -> TaskView {
        TaskView {
            id,
            origin,
            destination: [origin[0] + 5.0, origin[1]],
            pickup_distance_m: k,
            length_m: 5.0,
            claimed: false,
        }
    }

    fn busy(id: u32, position: [f32; 2], busy_s: f32) -> RobotView {
        RobotView {
            id,
            position,
            busy_s,
            free_at: position,
        }
    }

    #[test]
    fn one_sooner_robot_beside_two_tasks_outbids_the_decider_for_one_only() {
        // The decider at the origin, two tasks 10 m away side by side, one robot between them
        // that is free in 1 s: it is sooner for both, but it can take only one.
        let tasks = [task(1, [10.0, 0.0], 10.0), task(2, [10.0, 1.0], 10.05)];
        let one = [busy(7, [10.0, 0.5], 1.0)];
        let o = Observation::for_test(0, [0.0, 0.0], 0.0, &tasks, &one);
        assert!((0..2).all(|t| someone_sooner_at(&o, t, Reach::FromPosition)));
        assert_eq!(outbid(&o, Reach::FromPosition), None);
        // A second sooner robot, busy for 3 s: now both tasks go before the decider's bids,
        // and it would wait for the longer of the two busy times.
        let two = [one[0], busy(8, [11.0, 1.0], 3.0)];
        let o = Observation::for_test(0, [0.0, 0.0], 0.0, &tasks, &two);
        assert_eq!(outbid(&o, Reach::FromPosition), Some(3.0));
    }

    #[test]
    fn a_tie_goes_to_the_decider_and_nothing_available_is_no_wait() {
        let tasks = [task(1, [3.0, 0.0], 3.0)];
        let tie = [busy(7, [6.0, 0.0], 0.0)];
        let o = Observation::for_test(0, [0.0, 0.0], 0.0, &tasks, &tie);
        assert_eq!(outbid(&o, Reach::FromPosition), None);
        let claimed = [TaskView {
            claimed: true,
            ..tasks[0]
        }];
        let o = Observation::for_test(0, [0.0, 0.0], 0.0, &claimed, &tie);
        assert_eq!(outbid(&o, Reach::FromPosition), None);
    }

    /// The auction over every pair, the decider's included, run until the decider wins a
    /// task (`None`) or every available task is sold (the largest winner's busy distance).
    fn reference(o: &Observation) -> Option<f32> {
        let avail: Vec<usize> = (0..o.tasks.len())
            .filter(|&t| o.tasks[t].is_available())
            .collect();
        if avail.is_empty() {
            return None;
        }
        let mut sold = vec![false; o.tasks.len()];
        let mut taken = vec![false; o.others.len()];
        let mut wait_for = 0.0f32;
        loop {
            // The lowest open pair, the decider's first at an equal reach; another robot must
            // beat the decider's bid for the same task by more than the margin.
            let mut best: Option<(f32, usize, Option<usize>)> = None;
            let beats = |c: f32, robot: bool, b: Option<(f32, usize, Option<usize>)>| {
                b.is_none_or(|b| c < b.0 || (c == b.0 && !robot && b.2.is_some()))
            };
            for &t in avail.iter().filter(|&&t| !sold[t]) {
                let mine = o.drive_m(t, None, Reach::FromPosition);
                if beats(mine, false, best) {
                    best = Some((mine, t, None));
                }
                for j in (0..o.others.len()).filter(|&j| !taken[j]) {
                    let c = o.reach_of(t, j, Reach::FromPosition);
                    if mine - c > DEFER_MARGIN_M && beats(c, true, best) {
                        best = Some((c, t, Some(j)));
                    }
                }
            }
            match best {
                None => return Some(wait_for),
                Some((_, _, None)) => return None,
                Some((_, t, Some(j))) => {
                    sold[t] = true;
                    taken[j] = true;
                    wait_for = wait_for.max(o.others[j].busy_s * o.max_speed);
                }
            }
        }
    }

    #[test]
    fn the_auction_over_the_sooner_pairs_decides_as_over_every_pair_and_implies_the_defer_test() {
        let mut rng = SplitMix64::new(11);
        let mut outbids = 0;
        for case in 0..500 {
            let nt = 1 + (rng.next_u64() % 6) as usize;
            let nr = (rng.next_u64() % 6) as usize;
            let mut pt = || {
                [
                    (rng.next_f64() * 12.0) as f32,
                    (rng.next_f64() * 12.0) as f32,
                ]
            };
            let me = pt();
            let tasks: Vec<TaskView> = (0..nt)
                .map(|i| {
                    let o = pt();
                    let mut t = task(i as u32, o, crate::observation::distance(me, o));
                    t.claimed = i % 5 == 4;
                    t
                })
                .collect();
            let others: Vec<RobotView> = (0..nr)
                .map(|j| {
                    let p = pt();
                    let b = [0.0, 0.0, 1.5, 4.0][j % 4];
                    busy(10 + j as u32, p, b)
                })
                .collect();
            let o = Observation::for_test(0, me, 0.0, &tasks, &others);
            let got = outbid(&o, Reach::FromPosition);
            assert_eq!(got, reference(&o), "case {case}");
            if got.is_some() {
                outbids += 1;
                for (t, task) in tasks.iter().enumerate() {
                    assert!(
                        !task.is_available() || someone_sooner_at(&o, t, Reach::FromPosition),
                        "case {case}: outbid without a sooner robot for task {t}"
                    );
                }
            }
        }
        // The random cases cover both outcomes.
        assert!(outbids > 20 && outbids < 480, "{outbids} of 500 outbid");
    }
}
