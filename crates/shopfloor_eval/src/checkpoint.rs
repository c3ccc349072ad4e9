//! `checkpoint:PATH` policies: a trained network from `shopfloor_learn`, loaded once per arm,
//! shared by every lane and acting for a whole unit with one batched forward pass.

use std::path::PathBuf;
use std::sync::Arc;

use shopfloor_core::Env;
use shopfloor_core::observation::Observation;
use shopfloor_core::policy::{Policy, PolicyContext};
use shopfloor_learn::CheckpointPolicy;

use crate::policies::{BatchPolicy, PolicyFactory};
use crate::policy_error::PolicyError;

/// The factory sharing a loaded checkpoint; the manifest records the file it was read from.
pub(crate) fn factory(policy: CheckpointPolicy) -> Arc<dyn PolicyFactory> {
    Arc::new(CheckpointFactory {
        path: policy.path().to_path_buf(),
        policy: Arc::new(policy),
    })
}

struct CheckpointFactory {
    policy: Arc<CheckpointPolicy>,
    path: PathBuf,
}

impl PolicyFactory for CheckpointFactory {
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        Ok(Box::new(Shared(self.policy.clone())))
    }

    fn batched(&self) -> bool {
        true
    }

    fn make_batch(&self, _lanes: usize) -> Result<Box<dyn BatchPolicy>, PolicyError> {
        Ok(Box::new(Shared(self.policy.clone())))
    }

    fn check(&self, env: &Env) -> Result<(), PolicyError> {
        Ok(self.policy.check_compatible(env)?)
    }

    fn files(&self) -> Vec<PathBuf> {
        vec![self.path.clone()]
    }
}

/// One loaded network acting for one environment or for a unit's lanes (greedy, stateless).
struct Shared(Arc<CheckpointPolicy>);

impl Policy for Shared {
    fn name(&self) -> String {
        self.0.name()
    }

    fn act(&mut self, observation: &Observation, _ctx: &PolicyContext) -> usize {
        // `check` rules errors out before any episode runs; the batched path reports them.
        self.0.act_batch(&[observation]).map_or(0, |a| a[0])
    }
}

impl BatchPolicy for Shared {
    fn reset(&mut self, _lane: usize, _ctx: &PolicyContext) {}

    fn act_batch(
        &mut self,
        _lanes: &[usize],
        observations: &[&Observation],
        _contexts: &[PolicyContext],
        actions: &mut Vec<usize>,
    ) -> Result<(), PolicyError> {
        let chosen = self
            .0
            .act_batch(observations)
            .map_err(|e| PolicyError::Act(format!("{}: {e}", self.0.path().display())))?;
        actions.extend(chosen);
        Ok(())
    }
}
