//! The claim rule is evaluated identically by every agent and by the world: after each tick,
//! the robot each agent computes as the winner of a freshly booked task (from the relayed claims
//! in the snapshot) is the robot the world booked it to.

use std::path::Path;

use agent::brain::Brain;
use dcmrta::host::InProcess;
use ipc_schema::{EpisodeState, NO_TASK, SnapshotBuffer};
use scenario::{Overrides, Scenario};
use world::referee::Outcome;

/// `scenarios/quick.toml` with `agents` robots running `policy`, every robot joined, in the
/// in-process host.
fn quick_episode(agents: usize, policy: &str) -> (Scenario, InProcess) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/quick.toml");
    let overrides = Overrides {
        agents: Some(agents),
        policy: Some(policy.into()),
        ..Overrides::default()
    };
    let scenario = Scenario::load(&path, &overrides).unwrap();
    let episode = InProcess::new(&scenario, None, |_| attention::by_name(policy)).unwrap();
    (scenario, episode)
}

#[test]
fn agents_and_world_agree_on_every_booking() {
    for policy in allocator::policy::POLICY_NAMES.iter().copied() {
        let (scenario, mut episode) = quick_episode(16, policy);
        let f = &scenario.file;
        let mut buf = SnapshotBuffer::new(f.robots.count);
        let mut contested = 0;
        let mut booked = 0;
        while episode.running() {
            let open_before: Vec<u32> = episode.tick().tasks().iter().map(|t| t.id).collect();
            let world = &episode.world;
            world.write_snapshot(EpisodeState::Running, &mut buf.header, &mut buf.bodies);
            let snap = buf.view();
            for &task in &open_before {
                let holder = snap
                    .bodies()
                    .iter()
                    .find(|b| b.task_id == task)
                    .map(|b| b.id);
                let still_open = snap.tasks().iter().any(|t| t.id == task);
                if let Some(robot) = holder {
                    booked += 1;
                    let claimants = snap
                        .bodies()
                        .iter()
                        .filter(|b| b.claim_task == task)
                        .count();
                    if claimants > 1 {
                        contested += 1;
                    }
                    // Every agent evaluates the rule on the same relayed claims.
                    assert_eq!(
                        Brain::claim_winner(&snap, task),
                        Some(robot),
                        "{policy}: task {task} booked to {robot} at tick {}",
                        snap.tick
                    );
                } else if !still_open {
                    // Left the window without a holder: delivered within one tick of booking
                    // never happens (pickup needs driving), so this must not occur.
                    let rec = world.book().get(task).unwrap();
                    assert!(rec.delivery_s.is_some(), "{policy}: task {task} vanished");
                }
            }
            assert!(snap.bodies().iter().all(|b| b.task_id == NO_TASK
                || world.book().get(b.task_id).unwrap().robot == Some(b.id)));
        }
        assert_eq!(episode.world.outcome(), Outcome::Completed, "{policy}");
        assert!(booked >= f.tasks.count, "{policy}: {booked} bookings");
        assert!(
            contested > 0,
            "{policy}: the test never saw two robots claim one task"
        );
        let lost: u64 = episode.brains.iter().map(|b| b.claims_lost()).sum();
        assert!(lost > 0, "{policy}: no robot ever lost a claim");
    }
}

/// Every snapshot carries the digest of the world's scenario, the one each agent's hello must
/// carry: the same scenario loaded again gives the same digest, another seed another one.
#[test]
fn snapshots_carry_the_scenario_digest() {
    let (scenario, mut episode) = quick_episode(8, "nearest");
    assert_eq!(episode.tick().scenario_digest, scenario.digest());
    assert_eq!(episode.world.scenario_digest(), scenario.digest());
    assert_eq!(episode.tick().scenario_digest, scenario.digest());
    let mut other = scenario.clone();
    other.file.seed += 1;
    assert_ne!(other.digest(), scenario.digest());
}
