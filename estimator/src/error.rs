//! Why an estimator or its configuration could not be made.

/// An estimator that cannot be built from this model or configuration.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    /// The configuration file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The configuration is not valid TOML for this schema (the cause names the key).
    #[error("parsing {path}: {source}")]
    Parse {
        /// File.
        path: String,
        /// Cause.
        source: toml::de::Error,
    },
    /// The model has a fixed base.
    #[error("the estimator needs the floating-base model")]
    FixedBase,
    /// A frame the estimator reads is missing.
    #[error("the model lacks frame {0}")]
    MissingFrame(&'static str),
    /// A frame that must be on the base link is not.
    #[error("{0} must be fixed to the base link")]
    NotOnBase(&'static str),
}
