//! The [`Policy`] trait and the registry of policies by name.
//!
//! A policy maps an [`Observation`] to the id of one available task, or `None`. It never sees
//! the transport and never books anything: the claim rule ([`crate::claims`]) settles conflicts.
//!
//! | name | what it does |
//! |---|---|
//! | `nearest` | the task whose origin is nearest by path distance (MPDM) |
//! | `regret` | the task where the decider's lead over the closest other robot is largest (RBTS) |
//! | `auction` | a sequential single-item auction among the idle robots the decider knows, bids by path distance |
//! | `auction-line` | the same auction with straight-line bids (no distance fields: cheaper with 1000 agents) |
//! | `lookahead` | nearest plus two one-step look-aheads: chaining to waiting work, yielding to a sooner robot |
//! | `attention` | the learned attention network (the `attention` crate, which builds it), greedy decoding; with a wait slot it may also claim nothing while another robot is sooner for every task |

mod auction;
pub mod lookahead;
mod nearest;
mod regret;

pub use auction::Auction;
pub use lookahead::Lookahead;
pub use nearest::Nearest;
pub use regret::Regret;

use crate::observation::Observation;
use std::fmt;
use std::path::PathBuf;

/// A task-allocation policy, evaluated by each robot for itself.
pub trait Policy: Send {
    /// The policy's name as used in scenario files and result files.
    fn name(&self) -> &'static str;

    /// Picks one task of `obs.available()`, or `None` to stay idle. Must be deterministic for the
    /// same observation and internal state.
    fn choose(&mut self, obs: &Observation) -> Option<u32>;

    /// True when the policy ignores `length_m` and never prefers a task more because its
    /// `pickup_distance_m` grew (nearest, regret). The host may then pass straight-line lower
    /// bounds and compute the exact path distance only of the task chosen, choosing again until
    /// the choice has an exact distance: the result is the same as with every distance exact,
    /// at a fraction of the path queries. Default: false (every distance exact).
    fn lazy_distances(&self) -> bool {
        false
    }

    /// True when the policy may return `None` while tasks are available: it waits where
    /// another robot would reach every available task sooner
    /// ([`Observation::someone_sooner`]), and decides again later. Default: false (`None`
    /// only when nothing is available).
    fn may_wait(&self) -> bool {
        false
    }

    /// Runs the policy once on a made-up observation and forgets it, so that a process's first
    /// real decision does not pay for first use (the learned policy's lazy set-up and its
    /// buffers' first pages). A host calls it before its robot's first tick. Default: nothing.
    fn warm_up(&mut self) {}

    /// True when the policy wants the host's path distances from every robot it hears about
    /// to every open origin ([`Observation::paths`], asked for on demand). Default: false.
    fn wants_paths(&self) -> bool {
        false
    }
}

/// The hand-written policies, which [`by_name`] makes.
pub const HAND_WRITTEN: &[&str] = &["nearest", "regret", "auction", "auction-line", "lookahead"];

/// Every policy of the runtime: the hand-written ones and `attention`, which the `attention`
/// crate builds (its `build` accepts every name here).
pub const POLICY_NAMES: &[&str] = &[
    "nearest",
    "regret",
    "auction",
    "auction-line",
    "lookahead",
    "attention",
];

/// Why a policy could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PolicyError {
    /// No policy has this name.
    Unknown {
        /// The name that was asked for.
        name: String,
    },
    /// The attention policy's weights or their config could not be loaded.
    Weights {
        /// The weights file.
        path: PathBuf,
        /// What went wrong (names the file).
        message: String,
    },
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PolicyError::Unknown { name } => write!(
                f,
                "unknown policy {name:?}; known: {}",
                POLICY_NAMES.join(", ")
            ),
            PolicyError::Weights { message, .. } => {
                write!(f, "attention weights: {message}")
            }
        }
    }
}

impl std::error::Error for PolicyError {}

/// Builds the hand-written policy called `name` ([`HAND_WRITTEN`]); `attention` and unknown
/// names are [`PolicyError::Unknown`] here (the `attention` crate builds every policy).
pub fn by_name(name: &str) -> Result<Box<dyn Policy>, PolicyError> {
    match name {
        "nearest" => Ok(Box::new(Nearest)),
        "regret" => Ok(Box::new(Regret)),
        "auction" => Ok(Box::new(Auction::default())),
        "auction-line" => Ok(Box::new(Auction { path_bids: false })),
        "lookahead" => Ok(Box::new(Lookahead)),
        _ => Err(PolicyError::Unknown { name: name.into() }),
    }
}

/// The available task of lowest `key`, ties broken by lowest task id (deterministic); NaN keys
/// are skipped.
pub fn argmin_by_key(
    obs: &Observation,
    mut key: impl FnMut(&crate::observation::TaskView) -> f32,
) -> Option<u32> {
    obs.available()
        .map(|t| (key(t), t.id))
        .filter(|(k, _)| !k.is_nan())
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, id)| id)
}
