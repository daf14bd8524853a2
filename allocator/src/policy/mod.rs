//! The [`Policy`] trait and the registry of policies by name.
//!
//! A policy maps an [`Observation`] to the id of one available task, or `None`. It never sees
//! the transport and never books anything: the claim rule ([`crate::claims`]) settles conflicts.

mod nearest;
mod regret;

pub use nearest::Nearest;
pub use regret::Regret;

use crate::observation::Observation;
use std::fmt;

/// A task-allocation policy, evaluated by each robot for itself.
pub trait Policy: Send {
    /// The policy's name as used in scenario files and result files.
    fn name(&self) -> &'static str;

    /// Picks one task of `obs.available()`, or `None` to stay idle. Must be deterministic for the
    /// same observation and internal state.
    fn choose(&mut self, obs: &Observation) -> Option<u32>;
}

/// Names accepted by [`by_name`].
pub const POLICY_NAMES: &[&str] = &["nearest", "regret"];

/// A policy name that is not known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicyError {
    /// The name that was asked for.
    pub name: String,
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown policy {:?}; known: {}",
            self.name,
            POLICY_NAMES.join(", ")
        )
    }
}

impl std::error::Error for PolicyError {}

/// Builds the policy called `name`.
pub fn by_name(name: &str) -> Result<Box<dyn Policy>, PolicyError> {
    match name {
        "nearest" => Ok(Box::new(Nearest)),
        "regret" => Ok(Box::new(Regret)),
        _ => Err(PolicyError { name: name.into() }),
    }
}

/// Lowest `key`, ties broken by lowest task id (deterministic).
pub(crate) fn argmin_by_key(
    obs: &Observation,
    mut key: impl FnMut(&crate::observation::TaskView) -> f32,
) -> Option<u32> {
    obs.available()
        .map(|t| (key(t), t.id))
        .filter(|(k, _)| !k.is_nan())
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, id)| id)
}

#[cfg(test)]
mod conformance;
