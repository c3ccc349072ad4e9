//! [`PolicyError`]: why a policy could not be resolved, made, checked against its arm's
//! environment or asked for actions: the one error of the policy API ([`PolicyResolver`],
//! [`PolicyFactory`], [`BatchPolicy`] and [`PolicySpec`]'s loaders).
//!
//! A user's policy reports its own failures with [`PolicyError::Other`]; `?` on a `String` or
//! `&str` error gives that variant, so a resolver or factory written against the older
//! `Result<_, String>` API needs only its signatures changed.
//!
//! [`PolicyResolver`]: crate::policies::PolicyResolver
//! [`PolicyFactory`]: crate::policies::PolicyFactory
//! [`BatchPolicy`]: crate::policies::BatchPolicy
//! [`PolicySpec`]: crate::spec::PolicySpec

use std::path::PathBuf;

use shopfloor_learn::CheckpointError;

/// Why a policy could not be resolved, made, checked or stepped.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The spec names no policy the resolver knows (the message lists the known ones).
    #[error("{0}")]
    Unknown(String),
    /// A `checkpoint:PATH` spec names no file.
    #[error("checkpoint file {} does not exist", .0.display())]
    MissingCheckpoint(PathBuf),
    /// A checkpoint could not be read, is corrupt, or does not fit the environment.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// The policy needs something its arm's environment lacks (a sensor, the people tracker).
    #[error("{0}")]
    Unfit(String),
    /// The policy could not choose actions (a network's forward pass failed), with the file it
    /// reads when it has one.
    #[error("{0}")]
    Act(String),
    /// Anything else, in the policy author's words.
    #[error("{0}")]
    Other(String),
}

impl From<String> for PolicyError {
    fn from(message: String) -> Self {
        Self::Other(message)
    }
}

impl From<&str> for PolicyError {
    fn from(message: &str) -> Self {
        Self::Other(message.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_read_as_the_cause_and_strings_convert() {
        let e: PolicyError = "no lidar".into();
        assert!(matches!(e, PolicyError::Other(_)));
        assert_eq!(e.to_string(), "no lidar");
        let e = PolicyError::MissingCheckpoint(PathBuf::from("runs/x.safetensors"));
        assert_eq!(
            e.to_string(),
            "checkpoint file runs/x.safetensors does not exist"
        );
        let e: PolicyError = "beeline"
            .parse::<crate::spec::PolicySpec>()
            .unwrap_err()
            .into();
        assert!(matches!(e, PolicyError::Unknown(_)), "{e:?}");
        assert!(e.to_string().starts_with("unknown policy `beeline`"), "{e}");
    }
}
