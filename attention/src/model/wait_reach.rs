//! The wait gate's reach law as numbers: `D(n) = exp(ρ₀ + ρ₁ · ln(1 + n))` in units of the
//! model's distance scale, with `n` the other robots the decider knows ([`super::decoder`]). A
//! fleet of `robots` robots that all see each other has `1 + n = robots`.
//!
//! [`WaitReach::read`] and [`WaitReach::write`] take the two variables out of a weights file
//! and put new ones into a copy of it (every other tensor and the config unchanged), so that a
//! reach can be calibrated after training (`dcmrta calibrate-wait`).

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};

use super::{AttentionConfig, config_path, read_config};
use crate::Error;

/// Names of the two variables in a weights file.
const REACH: &str = "decoder.wait_reach";
const REACH_SLOPE: &str = "decoder.wait_reach_slope";

/// The reach law's two variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaitReach {
    /// `ρ₀`: log reach (in distance-scale units) of a lone robot.
    pub rho0: f64,
    /// `ρ₁`: how the log reach changes with the log fleet size.
    pub rho1: f64,
}

impl WaitReach {
    /// The reach for a fleet of `robots` (>= 1) at the model's distance scale `scale_m`; metres.
    pub fn metres(&self, robots: usize, scale_m: f64) -> f64 {
        scale_m * (self.rho0 + self.rho1 * (robots.max(1) as f64).ln()).exp()
    }

    /// The law through two points `(robots, reach in metres)`; the robot counts must differ
    /// and the reaches be positive.
    pub fn through(a: (usize, f64), b: (usize, f64), scale_m: f64) -> Result<Self, Error> {
        let (xa, xb) = ((a.0.max(1) as f64).ln(), (b.0.max(1) as f64).ln());
        if a.0 == b.0 {
            return Err(Error::SameFleetSize { robots: a.0 });
        }
        for (robots, reach_m) in [a, b] {
            if !(reach_m.is_finite() && reach_m > 0.0) {
                return Err(Error::BadReach { robots, reach_m });
            }
        }
        let (ya, yb) = ((a.1 / scale_m).ln(), (b.1 / scale_m).ln());
        let rho1 = (yb - ya) / (xb - xa);
        Ok(Self {
            rho0: ya - rho1 * xa,
            rho1,
        })
    }

    /// Reads the config and the reach of the model `weights` (which must have a wait slot).
    pub fn read(weights: &Path) -> Result<(AttentionConfig, Self), Error> {
        let cfg = read_config(weights)?;
        if !cfg.wait_action {
            return Err(Error::NoWaitSlot {
                path: config_path(weights),
            });
        }
        let tensors = load(weights)?;
        let scalar = |name: &'static str| -> Result<f64, Error> {
            let t = tensors.get(name).ok_or_else(|| Error::MissingVariable {
                path: weights.to_path_buf(),
                name,
            })?;
            let v: Vec<f32> = t
                .flatten_all()
                .and_then(|t| t.to_vec1())
                .map_err(|source| Error::Variable {
                    path: weights.to_path_buf(),
                    name,
                    source,
                })?;
            match v.as_slice() {
                [x] => Ok(*x as f64),
                _ => Err(Error::NotAScalar {
                    path: weights.to_path_buf(),
                    name,
                    values: v.len(),
                }),
            }
        };
        Ok((
            cfg,
            Self {
                rho0: scalar(REACH)?,
                rho1: scalar(REACH_SLOPE)?,
            },
        ))
    }

    /// Writes a copy of the model `from` (weights and config) to `to` with this reach.
    pub fn write(&self, from: &Path, to: &Path) -> Result<(), Error> {
        let cfg = read_config(from)?;
        let mut tensors = load(from)?;
        let in_to = |source| Error::Weights {
            path: to.to_path_buf(),
            source,
        };
        for (name, value) in [(REACH, self.rho0), (REACH_SLOPE, self.rho1)] {
            if !tensors.contains_key(name) {
                return Err(Error::MissingVariable {
                    path: from.to_path_buf(),
                    name,
                });
            }
            let t = Tensor::new(&[value as f32], &Device::Cpu).map_err(in_to)?;
            tensors.insert(name.to_string(), t);
        }
        if let Some(dir) = to.parent() {
            std::fs::create_dir_all(dir).map_err(|source| Error::CreateDir {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        candle_core::safetensors::save(&tensors, to).map_err(in_to)?;
        let cfg_to = config_path(to);
        let write_error = |source| Error::Write {
            path: cfg_to.clone(),
            source,
        };
        let json = serde_json::to_string_pretty(&cfg)
            .map_err(|e| write_error(std::io::Error::other(e)))?
            + "\n";
        std::fs::write(&cfg_to, json).map_err(write_error)
    }
}

fn load(weights: &Path) -> Result<HashMap<String, Tensor>, Error> {
    candle_core::safetensors::load(weights, &Device::Cpu).map_err(|source| Error::Weights {
        path: weights.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::AttentionModel;

    #[test]
    fn the_law_passes_through_its_two_points() {
        let r = WaitReach::through((10, 10.0), (100, 1.0), 32.0).unwrap();
        assert!((r.metres(10, 32.0) - 10.0).abs() < 1e-9, "{r:?}");
        assert!((r.metres(100, 32.0) - 1.0).abs() < 1e-9, "{r:?}");
        // 10 m at 10 robots and 1 m at 100 is D = 100 m / robots: ρ₁ = −1.
        assert!((r.rho1 + 1.0).abs() < 1e-12, "{r:?}");
        assert!((r.metres(40, 32.0) - 2.5).abs() < 1e-9, "{r:?}");
        assert!(WaitReach::through((10, 10.0), (10, 1.0), 32.0).is_err());
        assert!(WaitReach::through((10, 10.0), (100, 0.0), 32.0).is_err());
    }

    #[test]
    fn write_changes_the_reach_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("dcmrta-wait-reach-{}", std::process::id()));
        let from = dir.join("from.safetensors");
        let to = dir.join("to.safetensors");
        let cfg = AttentionConfig {
            wait_action: true,
            ..AttentionConfig::default()
        };
        let (varmap, _) = AttentionModel::init(&cfg, 3).unwrap();
        AttentionModel::save(&varmap, &cfg, &from).unwrap();
        let (_, before) = WaitReach::read(&from).unwrap();
        let want = WaitReach {
            rho0: 1.25,
            rho1: -0.5,
        };
        want.write(&from, &to).unwrap();
        let (cfg_to, after) = WaitReach::read(&to).unwrap();
        assert_eq!(cfg_to, cfg);
        assert!((after.rho0 - 1.25).abs() < 1e-6 && (after.rho1 + 0.5).abs() < 1e-6);
        assert_ne!(before, after);
        let (a, b) = (load(&from).unwrap(), load(&to).unwrap());
        assert_eq!(a.len(), b.len());
        for (name, t) in &a {
            if name == REACH || name == REACH_SLOPE {
                continue;
            }
            let x: Vec<f32> = t.flatten_all().unwrap().to_vec1().unwrap();
            let y: Vec<f32> = b[name].flatten_all().unwrap().to_vec1().unwrap();
            assert_eq!(x, y, "{name} changed");
        }
        assert!(AttentionModel::load(&to).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_model_without_a_wait_slot_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("dcmrta-no-wait-{}", std::process::id()));
        let path = dir.join("m.safetensors");
        let cfg = AttentionConfig::default();
        let (varmap, _) = AttentionModel::init(&cfg, 3).unwrap();
        AttentionModel::save(&varmap, &cfg, &path).unwrap();
        let err = WaitReach::read(&path).unwrap_err().to_string();
        assert!(err.contains("wait_action"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
