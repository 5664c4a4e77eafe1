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
}

/// Crate result type.
pub type Result<T> = std::result::Result<T, Error>;
