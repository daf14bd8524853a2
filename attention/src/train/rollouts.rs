//! Rollouts in parallel: one thread per environment, instances dealt round-robin, results in
//! instance order (so a training step does not depend on the thread count's timing).

use super::{Actor, Env, EpisodeResult};
use crate::Error;

/// Plays `instances[i]` with `actor(i, instance)` on the environments, one thread each,
/// returning the outcomes and the actors (with their recorded steps) in instance order.
pub fn run_parallel(
    envs: &mut [Box<dyn Env>],
    instances: &[u64],
    actor: impl Fn(usize, u64) -> Actor + Sync,
) -> Result<Vec<(EpisodeResult, Actor)>, Error> {
    if envs.is_empty() {
        return Err(Error::NoEnvironment);
    }
    let n_env = envs.len();
    type Played = Vec<(usize, EpisodeResult, Actor)>;
    let results: Vec<Result<Played, Error>> = std::thread::scope(|s| {
        let handles: Vec<_> = envs
            .iter_mut()
            .enumerate()
            .map(|(e, env)| {
                let actor = &actor;
                s.spawn(move || {
                    let mut out = Vec::new();
                    for (i, &inst) in instances.iter().enumerate() {
                        if i % n_env != e {
                            continue;
                        }
                        let mut a = actor(i, inst);
                        let o = env.play(inst, &mut a)?;
                        out.push((i, o, a));
                    }
                    Ok(out)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(Error::RolloutPanicked)))
            .collect()
    });
    let mut all: Vec<(usize, EpisodeResult, Actor)> = Vec::with_capacity(instances.len());
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|x| x.0);
    Ok(all.into_iter().map(|(_, o, a)| (o, a)).collect())
}
