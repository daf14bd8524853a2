//! The learned task-allocation policy of DC-MRTA, and the registry that builds every policy.
//!
//! - [`model`] is the attention network in candle (Kool et al. 2019 style encoder and pointer
//!   decoder, with a wait slot) and its features; the shipped weights are built into the
//!   binary ([`model::AttentionModel::shipped`]).
//! - [`policy`] is the `attention` policy around it (greedy decoding, a guard for one task).
//! - [`train`] trains the network by REINFORCE with a greedy-rollout baseline in any
//!   environment that can play an episode (the fast travel-time model [`train::fastsim`], or
//!   the full simulator, which lives above this crate).
//! - [`build`] builds any policy by name: `attention` here, the hand-written ones from
//!   `allocator`.
//! - [`Error`] is what the model's files, the reach law and training fail with.
//!
//! This is the one crate that links candle: the world, the claim rule and the hand-written
//! policies never do.

pub mod error;
pub mod model;
pub mod policy;
pub mod train;

use std::path::Path;

pub use allocator::policy::POLICY_NAMES;
use allocator::{Policy, PolicyError};
pub use error::Error;
pub use policy::{Attention, CANDIDATES, Decoding};

/// Builds the policy called `name` (any of [`POLICY_NAMES`]). `attention` gets the model at
/// `weights` (a `.safetensors` file with its `.json` config beside it), or the shipped model
/// built into the binary when `weights` is `None`; the other policies ignore `weights`.
pub fn build(name: &str, weights: Option<&Path>) -> Result<Box<dyn Policy>, PolicyError> {
    match name {
        "attention" => Ok(Box::new(match weights {
            Some(path) => Attention::load(path)?,
            None => Attention::shipped(),
        })),
        _ => allocator::by_name(name),
    }
}

/// [`build`] with the shipped weights.
pub fn by_name(name: &str) -> Result<Box<dyn Policy>, PolicyError> {
    build(name, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_attention_policy_conforms_with_the_shipped_and_the_nowait_weights() {
        allocator::conformance::check("attention", &|n: &str| by_name(n).unwrap());
        let nowait =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/attention-nowait.safetensors");
        allocator::conformance::check("attention", &|n: &str| build(n, Some(&nowait)).unwrap());
    }

    #[test]
    fn every_name_is_built_and_unknown_names_list_the_known_ones() {
        for name in POLICY_NAMES {
            assert_eq!(by_name(name).unwrap().name(), *name);
        }
        let e = by_name("greedy").err().unwrap().to_string();
        assert!(e.contains("greedy") && e.contains("attention"), "{e}");
    }

    #[test]
    fn attention_weights_path_errors_name_the_file() {
        let e = build("attention", Some(Path::new("/no/such/w.safetensors")))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("/no/such/w.json"), "{e}");
        // Other policies ignore the weights path.
        assert!(build("nearest", Some(Path::new("/no/such"))).is_ok());
    }

    #[test]
    fn the_built_in_model_is_the_one_in_models() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/attention.safetensors");
        assert_eq!(
            model::SHIPPED_WEIGHTS,
            std::fs::read(&file).unwrap().as_slice()
        );
        let cfg = std::fs::read_to_string(model::config_path(&file)).unwrap();
        assert_eq!(model::SHIPPED_CONFIG, cfg);
    }
}
