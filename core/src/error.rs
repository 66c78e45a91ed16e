//! The core's error type. Each variant carries the offending value and names
//! the joint, file or field it belongs to.

use std::path::PathBuf;

/// Errors of the ROS-free core.
#[derive(Debug, thiserror::Error)]
pub enum CoreError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A URDF file could not be parsed or lacks something the core needs.
    #[error("URDF {path}: {message}")]
    Urdf {
        /// The file (or `<string>`).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A YAML file (task config, scenario) is malformed.
    #[error("{path}:{line}:{column}: {message}")]
    Yaml {
        /// The file.
        path: PathBuf,
        /// 1-based line of the problem (0 when unknown).
        line: usize,
        /// 1-based column of the problem (0 when unknown).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A joint name is not one of the robot's joints.
    #[error("unknown joint {name:?} (known: {known})")]
    UnknownJoint {
        /// The name given.
        name: String,
        /// The joints that exist, comma-separated.
        known: String,
    },
    /// A value is outside what the field allows.
    #[error("invalid {field}: {value} ({reason})")]
    InvalidValue {
        /// The field, e.g. `faults[0].model.weak.scale`.
        field: String,
        /// The value given.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A buffer or vector had the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    LengthMismatch {
        /// What the buffer is.
        what: String,
        /// Length required.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A value that must be finite was NaN or infinite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// What the buffer is.
        what: String,
        /// Index of the first non-finite value.
        index: usize,
        /// The value.
        value: f64,
    },
}

impl CoreError {
    /// Turns a `serde_yaml` error into [`CoreError::Yaml`] naming `path`.
    pub fn yaml(path: impl Into<PathBuf>, err: &serde_yaml::Error) -> Self {
        let (line, column) = err
            .location()
            .map(|l| (l.line(), l.column()))
            .unwrap_or((0, 0));
        CoreError::Yaml {
            path: path.into(),
            line,
            column,
            message: err.to_string(),
        }
    }
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, CoreError>;
