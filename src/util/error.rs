//! Errors: every one names the file (when there is one) and the reason.

use std::path::PathBuf;

/// Everything that can go wrong between reading a scene and writing an image.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene file could not be read or parsed.
    #[error("{path}: {reason}")]
    Scene {
        /// The scene file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// An output file could not be written.
    #[error("{path}: cannot write: {reason}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A scene entity breaks a rule of `crate::scene::validate` (whatever the scene's source).
    #[error("invalid scene: {entity}: {reason}")]
    InvalidScene {
        /// The entity, by label where it has one.
        entity: String,
        /// The rule it breaks.
        reason: String,
    },
    /// A file of pass sums (`--only`) is unreadable, or does not fit the parts merged with
    /// it.
    #[error("{path}: {reason}")]
    Part {
        /// The part file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A setting is out of range.
    #[error("invalid setting: {0}")]
    Settings(String),
    /// A request beyond what the machine has: the memory a photon count would need.
    #[error("{0}")]
    Resource(String),
    /// The render farm: a batch job could not be submitted, calibrated or read.
    #[error("farm: {0}")]
    Farm(String),
    /// Anything else (a thread pool that would not start, an overflow of the pass sums).
    #[error("{0}")]
    Other(String),
}

/// The process exit codes by class of failure (`photonmap` returns them; docs/settings.md).
pub mod exit_code {
    /// Anything else.
    pub const OTHER: u8 = 1;
    /// A usage error: an unknown flag, a setting out of range.
    pub const USAGE: u8 = 2;
    /// A scene or input file that cannot be read or is not valid.
    pub const INPUT: u8 = 3;
    /// An output path that cannot be written.
    pub const OUTPUT: u8 = 4;
    /// A resource limit: the memory a request would need.
    pub const RESOURCE: u8 = 5;
}

impl Error {
    /// A scene error for `path`.
    pub fn scene(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Error::Scene {
            path: path.into(),
            reason: reason.into(),
        }
    }

    /// An output error for `path`.
    pub fn output(path: impl Into<PathBuf>, reason: impl ToString) -> Self {
        Error::Output {
            path: path.into(),
            reason: reason.to_string(),
        }
    }

    /// The exit code of this class of failure ([`exit_code`]).
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Settings(_) => exit_code::USAGE,
            Error::Scene { .. } | Error::InvalidScene { .. } | Error::Part { .. } => exit_code::INPUT,
            Error::Output { .. } => exit_code::OUTPUT,
            Error::Resource(_) => exit_code::RESOURCE,
            Error::Farm(_) | Error::Other(_) => exit_code::OTHER,
        }
    }
}

/// Crate result type.
pub type Result<T> = std::result::Result<T, Error>;
