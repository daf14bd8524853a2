//! The binary's policy registry ([`attention::build`]: every policy by name), and scenarios
//! loaded with their `[policy]` section checked against it.

use std::path::Path;

use allocator::PolicyError;
use scenario::{Overrides, PolicyProblem, Scenario, ScenarioError};

/// Loads the scenario at `path` with `overrides` and checks that its policy can be built: an
/// unknown name is an error naming `policy.name`, weights that do not load one naming
/// `policy.weights`, both with the scenario file.
pub fn load_scenario(path: &Path, overrides: &Overrides) -> Result<Scenario, ScenarioError> {
    let s = Scenario::load(path, overrides)?;
    check_policy(&s)?;
    Ok(s)
}

/// [`Scenario::check_policy`] with the binary's registry.
pub fn check_policy(s: &Scenario) -> Result<(), ScenarioError> {
    s.check_policy(|name, weights| {
        attention::build(name, weights)
            .map(drop)
            .map_err(|e| match e {
                PolicyError::Weights { .. } => PolicyProblem::Weights(e.to_string()),
                PolicyError::Unknown { .. } => PolicyProblem::Name(e.to_string()),
            })
    })
}
