//! The in-process host, written once: the referee and one brain per robot in one loop, with
//! no transport between them. `dcmrta sim`, training in the full simulator and the claim-rule
//! test all play episodes through it; the world and agent processes host the very same two
//! pieces of code over shared memory, which is why a lockstep `run` gives the same episode.

use std::sync::Arc;

use agent::brain::{Brain, BrainConfig, NavContext};
use allocator::Policy;
use ipc_schema::{EpisodeState, SnapshotBuffer, WorldSnapshot};
use scenario::Scenario;
use world::referee::{Outcome, World};

/// One episode played in this process.
pub struct InProcess {
    /// The referee.
    pub world: World,
    /// One brain per robot, by id.
    pub brains: Vec<Brain>,
    snap: SnapshotBuffer,
}

impl InProcess {
    /// Every robot of `scenario` joined, each with the policy `policy(id)` and the shared
    /// navigation context `nav` (built from the scenario's map when `None`).
    pub fn new<E>(
        scenario: &Scenario,
        nav: Option<Arc<NavContext>>,
        mut policy: impl FnMut(u32) -> Result<Box<dyn Policy>, E>,
    ) -> anyhow::Result<Self>
    where
        E: Into<anyhow::Error>,
    {
        let f = &scenario.file;
        let mut world = World::new(scenario).map_err(|e| {
            anyhow::anyhow!(e).context(format!("scenario {}", scenario.source.display()))
        })?;
        let nav =
            nav.unwrap_or_else(|| Arc::new(NavContext::new(&scenario.map, f.robots.radius_m)));
        let mut brains = Vec::with_capacity(f.robots.count);
        for id in 0..f.robots.count as u32 {
            world
                .join(id, 0)
                .map_err(|e| anyhow::anyhow!("robot {id} cannot join: {e:?}"))?;
            brains.push(Brain::new(
                BrainConfig::from_scenario(f, id),
                Arc::clone(&nav),
                policy(id).map_err(Into::into)?,
            ));
        }
        Ok(Self {
            world,
            brains,
            snap: SnapshotBuffer::new(f.robots.count),
        })
    }

    /// True while the episode goes on.
    pub fn running(&self) -> bool {
        self.world.outcome() == Outcome::Running
    }

    /// One lockstep tick: the snapshot of the current tick, every brain's answer to it (each
    /// computed from the same immutable snapshot, so the order robots are processed in cannot
    /// matter), then the referee's step. Returns the snapshot the brains answered.
    pub fn tick(&mut self) -> WorldSnapshot<'_> {
        let snap = &mut self.snap;
        self.world
            .write_snapshot(EpisodeState::Running, &mut snap.header, &mut snap.bodies);
        let view = snap.view();
        for brain in &mut self.brains {
            let state = brain.step(&view);
            self.world.receive(&state);
        }
        self.world.step();
        self.snap.view()
    }
}
