//! What goes wrong before a run steps: one error type for the command's set-up, one line
//! naming what is wrong.

use std::path::Path;

/// A scene or set-up error, before any stepping: one line naming what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{path}: cannot read the scene: {source}")]
    ReadScene {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Scene {
        path: String,
        source: chain_core::scene::SceneError,
    },
    #[error("{path}: {source}")]
    MoorDyn {
        path: String,
        source: chain_core::moordyn::MoorDynError,
    },
    #[error("--duration: {0}")]
    Duration(String),
    #[error("{0}")]
    Batch(String),
    #[error("--engine generated: {0}")]
    NoGeneratedKernel(String),
    #[error("{path}: cannot write: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

/// The error of writing the file at `path`.
pub(crate) fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
    move |source| CliError::Write {
        path: path.display().to_string(),
        source,
    }
}
