//! [`Crowd::run`]: steps with phase 1 split over threads by agent index, the snapshot shared
//! behind a lock, phase 2 on the calling thread.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Barrier, Mutex, RwLock};

use glam::Vec2;

use super::plan::Worker;
use super::{Crowd, CrowdStats, Ctx, Planned};

impl Crowd {
    /// Steps until every agent is at its goal or `max_steps` steps were taken in all, with
    /// phase 1 split over `threads` threads (>= 1); `progress` is called on this thread after
    /// every step with the crowd's figures and returns false to stop early. Returns true when
    /// every agent reached its goal. The last positions are measured too.
    pub fn run(
        &mut self,
        threads: usize,
        max_steps: u64,
        mut progress: impl FnMut(&CrowdStats, &[Vec2]) -> bool,
    ) -> bool {
        let threads = threads.clamp(1, self.len().max(1));
        let n = self.len();
        let chunk = n.div_ceil(threads).max(1);
        let ranges: Vec<std::ops::Range<usize>> = (0..threads)
            .map(|t| (t * chunk).min(n)..((t + 1) * chunk).min(n))
            .collect();
        let ctx = Ctx {
            cfg: &self.cfg,
            inflated: &self.inflated,
            obstacles: &self.obstacles,
            solids: &self.solids,
        };
        let shared = RwLock::new(std::mem::take(&mut self.snap));
        let outs: Vec<Mutex<Vec<Planned>>> = ranges
            .iter()
            .map(|r| Mutex::new(vec![Planned::default(); r.len()]))
            .collect();
        let start = Barrier::new(threads);
        let finished = Barrier::new(threads);
        let stop = AtomicBool::new(false);
        let stats = &mut self.stats;
        let worker = &mut self.worker;
        let mut reached = false;
        std::thread::scope(|s| {
            for t in 1..threads {
                let (ctx, shared, outs, start, finished, stop, range) = (
                    &ctx,
                    &shared,
                    &outs,
                    &start,
                    &finished,
                    &stop,
                    ranges[t].clone(),
                );
                s.spawn(move || {
                    let mut worker = Worker::default();
                    loop {
                        start.wait();
                        if stop.load(Ordering::Acquire) {
                            break;
                        }
                        {
                            let snap = shared.read().expect("crowd snapshot lock");
                            let mut out = outs[t].lock().expect("crowd output lock");
                            ctx.plan(&snap, range.clone(), &mut worker, &mut out);
                        }
                        finished.wait();
                    }
                });
            }
            loop {
                let over = {
                    let snap = shared.read().expect("crowd snapshot lock");
                    reached = ctx.all_at_goal(&snap);
                    reached || snap.step >= max_steps
                };
                if over {
                    stop.store(true, Ordering::Release);
                    start.wait();
                    break;
                }
                start.wait();
                {
                    let snap = shared.read().expect("crowd snapshot lock");
                    let mut out = outs[0].lock().expect("crowd output lock");
                    ctx.plan(&snap, ranges[0].clone(), worker, &mut out);
                }
                finished.wait();
                let mut snap = shared.write().expect("crowd snapshot lock");
                let guards: Vec<_> = outs
                    .iter()
                    .map(|o| o.lock().expect("crowd output lock"))
                    .collect();
                let parts: Vec<&[Planned]> = guards.iter().map(|g| g.as_slice()).collect();
                ctx.commit(&mut snap, &parts, stats);
                drop(guards);
                if !progress(stats, &snap.pos) {
                    stop.store(true, Ordering::Release);
                    start.wait();
                    break;
                }
            }
        });
        self.snap = shared.into_inner().expect("crowd snapshot lock");
        self.measure_separation();
        reached
    }
}
