//! Parsing `--policy` specs: `scripted`, `random`, `checkpoint:PATH`.

use shopfloor_core::Env;
use shopfloor_core::policy::{Policy, RandomPolicy, ScriptedPolicy};
use shopfloor_learn::CheckpointPolicy;

use crate::BadInput;

/// A policy named on the command line.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicySpec {
    /// The scripted gate follower.
    Scripted,
    /// Uniformly random actions.
    Random,
    /// A trained checkpoint.
    Checkpoint(String),
}

impl std::str::FromStr for PolicySpec {
    type Err = BadInput;
    fn from_str(s: &str) -> Result<Self, BadInput> {
        match s {
            "scripted" => Ok(PolicySpec::Scripted),
            "random" => Ok(PolicySpec::Random),
            _ => match s.strip_prefix("checkpoint:") {
                Some(p) if !p.is_empty() => Ok(PolicySpec::Checkpoint(p.to_string())),
                _ => Err(BadInput(format!(
                    "unknown policy `{s}`: expected scripted, random or checkpoint:PATH"
                ))),
            },
        }
    }
}

impl PolicySpec {
    /// A fresh policy instance.
    pub fn instantiate(&self) -> anyhow::Result<Box<dyn Policy>> {
        Ok(match self {
            PolicySpec::Scripted => Box::new(ScriptedPolicy::default()),
            PolicySpec::Random => Box::new(RandomPolicy::default()),
            PolicySpec::Checkpoint(p) => {
                Box::new(CheckpointPolicy::load(p).map_err(|e| BadInput(e.to_string()))?)
            }
        })
    }

    /// A fresh policy instance for `env`; a checkpoint must have been trained on `env`'s
    /// observation (image shape, vector fields, action count).
    pub fn instantiate_for(&self, env: &Env) -> anyhow::Result<Box<dyn Policy>> {
        if let PolicySpec::Checkpoint(p) = self {
            let policy = CheckpointPolicy::load(p).map_err(|e| BadInput(e.to_string()))?;
            policy
                .check_compatible(env)
                .map_err(|e| BadInput(e.to_string()))?;
            return Ok(Box::new(policy));
        }
        self.instantiate()
    }
}
