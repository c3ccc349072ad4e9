//! The evaluator's error type: every variant says where the problem is (file, line and
//! column for syntax, a field path for meaning, the replay key for an episode).

use std::path::Path;

/// Why an evaluation, replay or merge could not be done.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A file could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// What was being done (`cannot read experiment`, `writing episodes.csv`, ...).
        action: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// RON syntax or schema error in an experiment file (typo, wrong type, missing field).
    #[error(transparent)]
    Parse(#[from] shopfloor_core::ron_file::RonParseError),
    /// The experiment parsed but cannot run: names the field, e.g. `arms[1].policy`.
    #[error("{origin}: {field}: {message}")]
    Invalid {
        /// The experiment file (or results folder).
        origin: String,
        /// Field path inside it.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A results folder that does not fit the request (another experiment, a corrupt CSV,
    /// shards that do not add up).
    #[error("{path}: {message}")]
    Results {
        /// The folder or file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A malformed replay key.
    #[error("bad replay key `{key}`: {message}")]
    Key {
        /// The key as given.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// An episode failed to run (a policy or environment error, or a panic).
    #[error("episode {key}: {message}")]
    Episode {
        /// The episode's replay key.
        key: String,
        /// What went wrong.
        message: String,
    },
    /// Writing a report (plot, table) failed.
    #[error("{path}: {message}")]
    Report {
        /// The output file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

impl EvalError {
    /// Whether the error is the user's input being wrong (exit code 2 at the CLI), as opposed
    /// to a run that failed.
    pub fn is_bad_input(&self) -> bool {
        match self {
            EvalError::Parse(_)
            | EvalError::Invalid { .. }
            | EvalError::Results { .. }
            | EvalError::Key { .. } => true,
            EvalError::Io { action, .. } => action.starts_with("cannot read"),
            EvalError::Episode { .. } | EvalError::Report { .. } => false,
        }
    }

    pub(crate) fn io(path: &Path, action: &'static str, source: std::io::Error) -> Self {
        EvalError::Io {
            path: path.display().to_string(),
            action,
            source,
        }
    }

    pub(crate) fn results(path: &Path, message: impl Into<String>) -> Self {
        EvalError::Results {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}
