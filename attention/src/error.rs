//! [`Error`]: the one error type of the crate: the model's files (config, weights), the wait
//! gate's reach law, and training.
//!
//! Each variant says what failed and on what, naming the file where there is one; where an
//! error is underneath (the system's, serde's, candle's, a training environment's), it is
//! returned by [`std::error::Error::source`] and the message does not repeat it, so a printer of
//! the whole chain (`anyhow`'s `{:#}`, or [`Error::chain`]) shows every cause once.

use std::fmt;
use std::io;
use std::path::PathBuf;

/// What failed in the attention crate.
#[derive(Debug)]
pub enum Error {
    /// A config value out of range ([`crate::model::AttentionConfig::check`]); `path` is the
    /// config file it was read from, if any.
    ConfigValue {
        /// The config file.
        path: Option<PathBuf>,
        /// The key.
        field: &'static str,
        /// What is wrong with its value.
        message: String,
    },
    /// The config file at `path` cannot be read.
    ReadConfig {
        /// The config file.
        path: PathBuf,
        /// The system's reason.
        source: io::Error,
    },
    /// The config file at `path` is not an attention config (JSON with the known keys).
    ParseConfig {
        /// The config file.
        path: PathBuf,
        /// serde's reason (names the line and the key).
        source: serde_json::Error,
    },
    /// The model of config file `path` has no wait slot.
    NoWaitSlot {
        /// The config file.
        path: PathBuf,
    },
    /// The weights file at `path` (safetensors) cannot be read or written, or does not fit the
    /// network of its config.
    Weights {
        /// The weights file.
        path: PathBuf,
        /// candle's reason.
        source: candle_core::Error,
    },
    /// The weights file at `path` has no variable `name`.
    MissingVariable {
        /// The weights file.
        path: PathBuf,
        /// The variable.
        name: &'static str,
    },
    /// The variable `name` of the weights file at `path` cannot be read.
    Variable {
        /// The weights file.
        path: PathBuf,
        /// The variable.
        name: &'static str,
        /// candle's reason.
        source: candle_core::Error,
    },
    /// The tensor `tensor` of the weights file at `path` holds NaN or infinite values.
    NonFinite {
        /// The weights file.
        path: PathBuf,
        /// The tensor's name in the file.
        tensor: String,
        /// How many of its values are not finite.
        values: usize,
    },
    /// The variable `name` of the weights file at `path` is not one number.
    NotAScalar {
        /// The weights file.
        path: PathBuf,
        /// The variable.
        name: &'static str,
        /// How many values it has.
        values: usize,
    },
    /// The folder at `path` cannot be created.
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// The system's reason.
        source: io::Error,
    },
    /// The file at `path` cannot be written.
    Write {
        /// The file.
        path: PathBuf,
        /// The system's reason.
        source: io::Error,
    },
    /// A reach law through two reaches for the same fleet size.
    SameFleetSize {
        /// The fleet size.
        robots: usize,
    },
    /// A reach that is not a positive distance.
    BadReach {
        /// The fleet size it is for.
        robots: usize,
        /// The reach; metres.
        reach_m: f64,
    },
    /// The model built into the binary does not load (a build error: it is tested).
    Shipped {
        /// Why.
        source: Box<Error>,
    },
    /// A network operation outside any file failed: `what` names it ("gradient step").
    Network {
        /// The operation.
        what: &'static str,
        /// candle's reason.
        source: candle_core::Error,
    },
    /// A training environment could not play instance `instance`.
    Env {
        /// The instance (its seed).
        instance: u64,
        /// The environment's reason.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Training was given no environment to play in.
    NoEnvironment,
    /// A rollout thread panicked.
    RolloutPanicked,
}

impl Error {
    /// A training environment's failure on `instance`, from whatever error it has (an
    /// `anyhow::Error`, a message).
    pub fn env(instance: u64, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Self::Env {
            instance,
            source: source.into(),
        }
    }

    /// The message and every cause below it, once each, joined by `": "` (what `anyhow`'s
    /// `{:#}` prints), for whoever keeps the error as text.
    pub fn chain(&self) -> String {
        let mut text = self.to_string();
        let mut next = std::error::Error::source(self);
        while let Some(s) = next {
            text += ": ";
            text += &s.to_string();
            next = s.source();
        }
        text
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ConfigValue {
                path: Some(path),
                field,
                message,
            } => write!(f, "{}: {field}: {message}", path.display()),
            Self::ConfigValue {
                path: None,
                field,
                message,
            } => write!(f, "{field}: {message}"),
            Self::ReadConfig { path, .. } => write!(f, "{}: cannot read", path.display()),
            Self::ParseConfig { path, .. } | Self::Weights { path, .. } => {
                write!(f, "{}", path.display())
            }
            Self::NoWaitSlot { path } => write!(
                f,
                "{}: the model has no wait slot (wait_action is false)",
                path.display()
            ),
            Self::MissingVariable { path, name } => {
                write!(f, "{}: no variable {name}", path.display())
            }
            Self::Variable { path, name, .. } => write!(f, "{}: {name}", path.display()),
            Self::NonFinite {
                path,
                tensor,
                values,
            } => write!(
                f,
                "{}: tensor {tensor} has {values} NaN or infinite values",
                path.display()
            ),
            Self::NotAScalar { path, name, values } => write!(
                f,
                "{}: {name} has {values} values, expected 1",
                path.display()
            ),
            Self::CreateDir { path, .. } => write!(f, "cannot create {}", path.display()),
            Self::Write { path, .. } => write!(f, "cannot write {}", path.display()),
            Self::SameFleetSize { robots } => {
                write!(f, "two reaches for the same fleet size {robots}")
            }
            Self::BadReach { robots, reach_m } => {
                write!(f, "reach {reach_m} m for {robots} robots: must be > 0")
            }
            Self::Shipped { .. } => write!(f, "the built-in model"),
            Self::Network { what, .. } => write!(f, "{what}"),
            Self::Env { instance, .. } => {
                write!(f, "the training environment on instance {instance:#x}")
            }
            Self::NoEnvironment => write!(f, "no environment"),
            Self::RolloutPanicked => write!(f, "a rollout thread panicked"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::ReadConfig { source, .. }
            | Self::CreateDir { source, .. }
            | Self::Write { source, .. } => Some(source),
            Self::ParseConfig { source, .. } => Some(source),
            Self::Weights { source, .. }
            | Self::Variable { source, .. }
            | Self::Network { source, .. } => Some(source),
            Self::Shipped { source } => Some(source.as_ref()),
            Self::Env { source, .. } => Some(source.as_ref()),
            Self::ConfigValue { .. }
            | Self::NoWaitSlot { .. }
            | Self::MissingVariable { .. }
            | Self::NonFinite { .. }
            | Self::NotAScalar { .. }
            | Self::SameFleetSize { .. }
            | Self::BadReach { .. }
            | Self::NoEnvironment
            | Self::RolloutPanicked => None,
        }
    }
}

// Callers wrap it in `anyhow::Error` or box it: both need these bounds.
const _: () = {
    const fn bounds<T: std::error::Error + Send + Sync + 'static>() {}
    bounds::<Error>()
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_file_and_each_cause_is_printed_once() {
        let io_text = io::Error::from(io::ErrorKind::NotFound).to_string();
        let e = Error::ReadConfig {
            path: PathBuf::from("/m/w.json"),
            source: io::Error::from(io::ErrorKind::NotFound),
        };
        assert_eq!(e.to_string(), "/m/w.json: cannot read");
        assert_eq!(e.chain(), format!("/m/w.json: cannot read: {io_text}"));

        let e = Error::ConfigValue {
            path: Some(PathBuf::from("/m/w.json")),
            field: "d_model",
            message: "must be > 0".into(),
        };
        assert_eq!(e.chain(), "/m/w.json: d_model: must be > 0");

        // A training environment's error keeps its own chain, below the instance.
        let inner = Error::ReadConfig {
            path: PathBuf::from("/m/w.json"),
            source: io::Error::from(io::ErrorKind::NotFound),
        };
        let e = Error::env(0x8000_0000_0000_0005, inner);
        assert_eq!(
            e.chain(),
            format!(
                "the training environment on instance 0x8000000000000005: /m/w.json: cannot \
                 read: {io_text}"
            )
        );
        assert_eq!(
            Error::env(1, "actor still shared").chain(),
            "the training environment on instance 0x1: actor still shared"
        );

        let e = Error::Shipped {
            source: Box::new(Error::MissingVariable {
                path: PathBuf::from("models/attention.safetensors"),
                name: "nobody",
            }),
        };
        assert_eq!(
            e.chain(),
            "the built-in model: models/attention.safetensors: no variable nobody"
        );
    }
}
