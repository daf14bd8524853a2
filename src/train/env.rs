//! The two environments that play training episodes: the fast travel-time model and the full
//! simulator (the same referee and brains as `dcmrta sim`, through the in-process host).

use std::sync::{Arc, Mutex};

use agent::brain::NavContext;
use agent::nav::{DistanceField, PlanningGrid};
use anyhow::Result;
use attention::train::fastsim::{self, Instance, PathLengths};
use attention::train::{Actor, Env, EpisodeResult, RecordingPolicy};
use scenario::Scenario;
use serde::{Deserialize, Serialize};

use crate::host::InProcess;
use world::referee::World;

/// Which environment plays the training episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvKind {
    /// Travel time = path length / speed (event-driven).
    Fast,
    /// The full simulator with ORCA navigation.
    Sim,
}

pub(super) fn with_seed(s: &Scenario, seed: u64) -> Scenario {
    let mut s = s.clone();
    s.file.seed = seed;
    s
}

/// Path lengths of one instance from distance fields of its task origins.
struct Fields<'a> {
    grid: &'a PlanningGrid,
    tasks: &'a [([f32; 2], [f32; 2])],
    fields: std::collections::HashMap<usize, Option<DistanceField>>,
    lengths: std::collections::HashMap<usize, f32>,
}

impl PathLengths for Fields<'_> {
    fn to_origin(&mut self, task: usize, from: [f32; 2]) -> f32 {
        let origin = self.tasks[task].0;
        let grid = self.grid;
        match self
            .fields
            .entry(task)
            .or_insert_with(|| DistanceField::new(grid, origin))
        {
            Some(f) => f.distance_from(grid, from),
            None => f32::INFINITY,
        }
    }

    fn length(&mut self, task: usize) -> f32 {
        if let Some(&l) = self.lengths.get(&task) {
            return l;
        }
        let l = self.to_origin(task, self.tasks[task].1);
        self.lengths.insert(task, l);
        l
    }

    fn forget(&mut self, task: usize) {
        self.fields.remove(&task);
    }
}

/// The fast travel-time model over the layouts of `scenarios`.
pub struct FastEnv {
    scenarios: Vec<(Scenario, Arc<NavContext>)>,
}

/// Each scenario with its navigation context (planning grid and obstacles), built once.
fn with_nav(scenarios: &[Scenario]) -> Vec<(Scenario, Arc<NavContext>)> {
    scenarios
        .iter()
        .map(|s| {
            let nav = Arc::new(NavContext::new(&s.map, s.file.robots.radius_m));
            (s.clone(), nav)
        })
        .collect()
}

impl FastEnv {
    /// An environment playing instances of `scenarios`.
    pub fn new(scenarios: &[Scenario]) -> Self {
        Self {
            scenarios: with_nav(scenarios),
        }
    }

    /// The instance `instance` as the fast model sees it.
    pub fn instance(&self, instance: u64) -> Result<(Instance, Arc<NavContext>)> {
        let (s, nav) = &self.scenarios[(instance % self.scenarios.len() as u64) as usize];
        let world = World::new(&with_seed(s, instance))?;
        Ok((
            Instance {
                spawns: world.robots().iter().map(|r| r.spawn.into()).collect(),
                tasks: world
                    .book()
                    .records()
                    .iter()
                    .map(|r| (r.spec.origin.into(), r.spec.destination.into()))
                    .collect(),
                window: s.file.tasks.window,
                max_speed: s.file.robots.max_speed_mps,
            },
            Arc::clone(nav),
        ))
    }
}

impl Env for FastEnv {
    fn play(
        &mut self,
        instance: u64,
        actor: &mut Actor,
    ) -> Result<EpisodeResult, attention::Error> {
        let (inst, nav) = self
            .instance(instance)
            .map_err(|e| attention::Error::env(instance, e))?;
        let mut fields = Fields {
            grid: &nav.grid,
            tasks: &inst.tasks,
            fields: Default::default(),
            lengths: Default::default(),
        };
        Ok(fastsim::play(&inst, &mut fields, actor))
    }

    fn describe(&self) -> String {
        format!(
            "fast travel-time model over {} scenarios",
            self.scenarios.len()
        )
    }
}

/// The full simulator (ORCA navigation) over the layouts of `scenarios`.
pub struct SimEnv {
    scenarios: Vec<(Scenario, Arc<NavContext>)>,
}

impl SimEnv {
    /// An environment playing instances of `scenarios` in the full simulator.
    pub fn new(scenarios: &[Scenario]) -> Self {
        Self {
            scenarios: with_nav(scenarios),
        }
    }
}

impl Env for SimEnv {
    fn play(
        &mut self,
        instance: u64,
        actor: &mut Actor,
    ) -> Result<EpisodeResult, attention::Error> {
        let (s, nav) = &self.scenarios[(instance % self.scenarios.len() as u64) as usize];
        let scenario = with_seed(s, instance);
        let shared = Arc::new(Mutex::new(std::mem::replace(
            actor,
            Actor::nearest(actor.scale_m()),
        )));
        let mut episode = InProcess::new(&scenario, Some(Arc::clone(nav)), |_| {
            Ok::<_, anyhow::Error>(Box::new(RecordingPolicy::new(Arc::clone(&shared))) as _)
        })
        .map_err(|e| attention::Error::env(instance, e))?;
        while episode.running() {
            episode.tick();
        }
        let InProcess { world, brains, .. } = episode;
        drop(brains);
        *actor = Arc::try_unwrap(shared)
            .map_err(|_| attention::Error::env(instance, "actor still shared"))?
            .into_inner()
            .unwrap_or_else(|p| p.into_inner());
        let t = world.task_figures();
        Ok(EpisodeResult {
            ttd_s: t.ttd_s,
            makespan_s: t.makespan_s.unwrap_or(world.time_s()),
            deliveries_s: world
                .book()
                .records()
                .iter()
                .filter_map(|r| r.delivery_s)
                .collect(),
            completed: t.makespan_s.is_some(),
            wait_s: std::mem::take(&mut actor.wait_s),
        })
    }

    fn describe(&self) -> String {
        format!("full simulator over {} scenarios", self.scenarios.len())
    }
}

/// Builds `threads` environments of `kind` over `scenarios`.
pub fn make_envs(kind: EnvKind, scenarios: &[Scenario], threads: usize) -> Vec<Box<dyn Env>> {
    (0..threads.max(1))
        .map(|_| -> Box<dyn Env> {
            match kind {
                EnvKind::Fast => Box::new(FastEnv::new(scenarios)),
                EnvKind::Sim => Box::new(SimEnv::new(scenarios)),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    use super::super::load_scenario;

    #[test]
    fn both_environments_play_a_nearest_episode_to_its_end() {
        let s = load_scenario(Path::new("scenarios/quick.toml"), 12).unwrap();
        for mut env in [
            Box::new(FastEnv::new(std::slice::from_ref(&s))) as Box<dyn Env>,
            Box::new(SimEnv::new(std::slice::from_ref(&s))),
        ] {
            let out = env.play(7, &mut Actor::nearest(32.0)).unwrap();
            assert!(out.completed, "{}: {out:?}", env.describe());
            assert_eq!(out.deliveries_s.len(), 12, "{}: {out:?}", env.describe());
            assert!(out.ttd_s > 0.0, "{}: {out:?}", env.describe());
            assert!(
                out.deliveries_s
                    .iter()
                    .all(|&d| d > 0.0 && d <= out.makespan_s),
                "{}: {out:?}",
                env.describe()
            );
            assert_eq!(out.wait_s, 0.0, "nearest never waits");
        }
    }
}
