//! The bring-up's own files (scripts, manifests), TOML read with errors naming the file and
//! the key.

use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Why a file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum TomlFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The TOML does not describe what it should (unknown kind or key, a missing one, a wrong
    /// type).
    #[error("{path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Cause, naming the key.
        source: toml::de::Error,
    },
}

/// Reads and parses the file at `path`.
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<T, TomlFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| TomlFileError::Read {
        path: path.into(),
        source,
    })?;
    toml::from_str(&text).map_err(|source| TomlFileError::Parse {
        path: path.into(),
        source,
    })
}
