//! The binary's policy registry ([`attention::build`]: every policy by name), and scenarios
//! loaded with their `[policy]` section checked against it.

use std::path::Path;

use allocator::PolicyError;
use scenario::{Overrides, PolicyProblem, Scenario, ScenarioError};

/// Makes candle run single-threaded (`RAYON_NUM_THREADS=1`) unless the user set the variable:
/// a decision is one robot's, and the runtime runs robots side by side itself (agent
/// processes, `sim --threads`, rollout threads), never one decision over several cores. Unset,
/// candle 0.11 also asks for the physical core count at every matrix product
/// (`candle_core::utils::get_num_threads`), which reads `/proc/cpuinfo` each time: 29 % of a
/// `sim` of 1000 robots with `attention`. Called by `main` before any thread exists, and by
/// the library's `eval` and `train` for callers that did not.
pub fn single_threaded_candle() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: called at the start of a command, before this process starts any thread.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    }
}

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
