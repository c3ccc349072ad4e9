//! A trained network as a [`Policy`]: greedy argmax of its Q-values, loaded from a checkpoint,
//! with batched Q-values for evaluators that step many environments at once. An ensemble
//! checkpoint ([`crate::ensemble`]) loads the same way and acts on the mean of its members'
//! Q-values.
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

use crate::checkpoint::{self, CheckpointError, CheckpointKind, CheckpointMeta, ObservationMeta};
use crate::ensemble;
use crate::net::{FusionRegistry, NetError, QNet, argmax};

/// A greedy policy from a checkpoint: one network, or the members of an ensemble.
#[derive(Debug)]
pub struct CheckpointPolicy {
    /// The first network, and the other members of an ensemble.
    net: QNet,
    members: Vec<QNet>,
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
        let count = ensemble::member_count(&ck.meta);
        let prefixes: Vec<String> = match ck.meta.kind {
            CheckpointKind::Ensemble => (0..count).map(ensemble::member_prefix).collect(),
            _ => vec![ensemble::POLICY_PREFIX.to_string()],
        };
        if prefixes.is_empty() {
            return Err(CheckpointError::Corrupt {
                path: file,
                reason: "an ensemble without members".into(),
            });
        }
        let mut nets = Vec::with_capacity(prefixes.len());
        for prefix in &prefixes {
            let net = registry
                .build_bounded(&ck.meta.network, 0, stored)
                .map_err(|source| CheckpointError::Net {
                    path: file.clone(),
                    source,
                })?;
            net.params()
                .load_from(prefix, |name| ck.tensor(name))
                .map_err(|reason| CheckpointError::Corrupt {
                    path: file.clone(),
                    reason,
                })?;
            nets.push(net);
        }
        let net = nets.remove(0);
        Ok(Self {
            net,
            members: nets,
            meta: ck.meta,
            path: file,
        })
    }

    /// A policy around a network (e.g. straight after training).
    pub fn from_net(net: QNet, meta: CheckpointMeta, path: PathBuf) -> Self {
        Self {
            net,
            members: Vec::new(),
            meta,
            path,
        }
    }

    /// The checkpoint's JSON.
    pub fn meta(&self) -> &CheckpointMeta {
        &self.meta
    }

    /// The network (an ensemble's first member).
    pub fn net(&self) -> &QNet {
        &self.net
    }

    /// How many networks act together: an ensemble's members, else 1.
    pub fn networks(&self) -> usize {
        1 + self.members.len()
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

    /// Q-values for a batch of observations (`images[i]` empty or `[C, H, W]`); for an
    /// ensemble, the mean over its members.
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
        let mut q = self.net.q_values(images, vectors)?;
        if self.members.is_empty() {
            return Ok(q);
        }
        for member in &self.members {
            for (sum, row) in q.iter_mut().zip(member.q_values(images, vectors)?) {
                for (s, v) in sum.iter_mut().zip(row) {
                    *s += v;
                }
            }
        }
        let n = self.networks() as f32;
        for row in &mut q {
            for s in row {
                *s /= n;
            }
        }
        Ok(q)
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
        if self.members.is_empty() {
            format!("checkpoint:{}", self.meta.network.fusion)
        } else {
            format!(
                "checkpoint:{} ensemble of {}",
                self.meta.network.fusion,
                self.networks()
            )
        }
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
