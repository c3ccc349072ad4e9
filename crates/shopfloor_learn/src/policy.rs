//! A trained network as a [`Policy`]: greedy argmax of its Q-values, loaded from a checkpoint,
//! with batched Q-values for evaluators that step many environments at once.
//!
//! ```no_run
//! use shopfloor_core::policy::Policy;
//! use shopfloor_learn::CheckpointPolicy;
//! let policy = CheckpointPolicy::load("assets/policy_late.safetensors").unwrap();
//! let scenario = shopfloor_core::scenario::Scenario::bundled("factory").unwrap();
//! # let plugins = shopfloor_core::PluginSet::new();
//! let env = plugins.build(scenario).unwrap();
//! policy.check_compatible(&env).unwrap(); // a clear error if the observation differs
//! ```

use std::path::{Path, PathBuf};

use shopfloor_core::Env;
use shopfloor_core::observation::Observation;
use shopfloor_core::policy::{Policy, PolicyContext};

use crate::checkpoint::{self, CheckpointError, CheckpointMeta, ObservationMeta};
use crate::net::{FusionRegistry, NetError, QNet, argmax};

/// A greedy policy from a checkpoint.
#[derive(Debug)]
pub struct CheckpointPolicy {
    net: QNet,
    meta: CheckpointMeta,
    path: PathBuf,
}

impl CheckpointPolicy {
    /// Loads a checkpoint file, or a run folder's selected parameters (`best.safetensors` when
    /// the run kept a best validation, else `checkpoint.safetensors`), with the built-in fusion
    /// strategies.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CheckpointError> {
        Self::load_with(path, &FusionRegistry::builtin())
    }

    /// Loads with a registry that knows user-defined strategies.
    pub fn load_with(
        path: impl AsRef<Path>,
        registry: &FusionRegistry,
    ) -> Result<Self, CheckpointError> {
        let file = checkpoint::resolve_policy(path.as_ref());
        let ck = checkpoint::read(&file)?;
        let stored = ck.tensors.values().map(|(_, v)| v.len()).sum();
        let net = registry
            .build_bounded(&ck.meta.network, 0, stored)
            .map_err(|source| CheckpointError::Net {
                path: file.clone(),
                source,
            })?;
        net.params()
            .load_from("online.", |name| ck.tensor(name))
            .map_err(|reason| CheckpointError::Corrupt {
                path: file.clone(),
                reason,
            })?;
        Ok(Self {
            net,
            meta: ck.meta,
            path: file,
        })
    }

    /// A policy around a network (e.g. straight after training).
    pub fn from_net(net: QNet, meta: CheckpointMeta, path: PathBuf) -> Self {
        Self { net, meta, path }
    }

    /// The checkpoint's JSON.
    pub fn meta(&self) -> &CheckpointMeta {
        &self.meta
    }

    /// The network.
    pub fn net(&self) -> &QNet {
        &self.net
    }

    /// The file it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An error if `env`'s observation (image shape, vector fields) or action count differs from
    /// the one the network was trained on. Evaluators call this before running episodes.
    pub fn check_compatible(&self, env: &Env) -> Result<(), CheckpointError> {
        match self
            .meta
            .observation
            .incompatibility(&ObservationMeta::of_env(env))
        {
            None => Ok(()),
            Some(reason) => Err(CheckpointError::Mismatch {
                path: self.path.clone(),
                reason,
            }),
        }
    }

    /// Q-values for a batch of observations (`images[i]` empty or `[C, H, W]`).
    pub fn q_values_batch(
        &self,
        images: &[&[f32]],
        vectors: &[&[f32]],
    ) -> Result<Vec<Vec<f32>>, NetError> {
        let images: &[&[f32]] = if self.net.spec().image.is_some() {
            images
        } else {
            &[]
        };
        self.net.q_values(images, vectors)
    }

    /// Greedy actions for a batch of observations.
    pub fn act_batch(&self, observations: &[&Observation]) -> Result<Vec<usize>, NetError> {
        let images: Vec<&[f32]> = observations.iter().map(|o| o.image.as_slice()).collect();
        let vectors: Vec<&[f32]> = observations.iter().map(|o| o.vector.as_slice()).collect();
        Ok(self
            .q_values_batch(&images, &vectors)?
            .iter()
            .map(|q| argmax(q))
            .collect())
    }
}

impl Policy for CheckpointPolicy {
    fn name(&self) -> String {
        format!("checkpoint:{}", self.meta.network.fusion)
    }

    fn act(&mut self, observation: &Observation, _ctx: &PolicyContext) -> usize {
        match self.act_batch(&[observation]) {
            Ok(a) => a[0],
            Err(e) => {
                // `check_compatible` rules this out before an episode starts; without that call
                // the policy stays total and drives forward, but says why.
                tracing::error!("checkpoint policy {}: {e}", self.path.display());
                0
            }
        }
    }
}
