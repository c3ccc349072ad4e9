//! The fusion-strategy registry: named constructors, so a user adds a strategy from outside the
//! crate (see `examples/custom_fusion.rs`) without touching the learner.
//!
//! ```
//! use shopfloor_learn::net::{FusionRegistry, NetSpec, NetworkConfig};
//! let registry = FusionRegistry::builtin();
//! assert_eq!(registry.names(), ["interactive", "late", "pure"]);
//! let spec = NetSpec {
//!     fusion: "late".into(),
//!     image: None,
//!     vector_len: 5,
//!     actions: 3,
//!     layers: NetworkConfig { hidden: 32, vector_hidden: 16 },
//! };
//! let net = registry.build(&spec, 7).unwrap();
//! let q = net.q_values(&[], &[&[0.0, 1.0, 0.5, 0.0, 1.0]]).unwrap();
//! assert_eq!(q[0].len(), 3);
//! ```

use std::collections::BTreeMap;
use std::sync::Arc;

use shopfloor_core::rng::derive_rng;

use super::{Interactive, Late, NetError, NetSpec, Pure, QNet, QNetwork};
use crate::params::{ParamBuilder, ParamStore};

/// A strategy's constructor: builds the network for a spec, creating its parameters with the
/// builder (whose names end up in checkpoints).
pub type FusionBuilder =
    Arc<dyn Fn(&NetSpec, &mut ParamBuilder) -> Result<Box<dyn QNetwork>, NetError> + Send + Sync>;

#[derive(Clone)]
struct Entry {
    description: String,
    builder: FusionBuilder,
}

/// Fusion strategies by name.
#[derive(Clone, Default)]
pub struct FusionRegistry {
    entries: BTreeMap<String, Entry>,
}

impl std::fmt::Debug for FusionRegistry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.entries.keys()).finish()
    }
}

impl FusionRegistry {
    /// A registry with no strategies.
    pub fn empty() -> Self {
        Self::default()
    }

    /// The paper's strategies: `pure`, `late` and `interactive`.
    pub fn builtin() -> Self {
        let mut r = Self::empty();
        r.register(
            "pure",
            "camera only: CNN -> FC 512 ReLU -> Q",
            Arc::new(|s: &NetSpec, b: &mut ParamBuilder| {
                Ok(Box::new(Pure::new(s, b)?) as Box<dyn QNetwork>)
            }),
        )
        .expect("fresh registry");
        r.register(
            "late",
            "CNN features ++ FC1(vector) -> FC 512 ReLU -> Q",
            Arc::new(|s: &NetSpec, b: &mut ParamBuilder| {
                Ok(Box::new(Late::new(s, b)?) as Box<dyn QNetwork>)
            }),
        )
        .expect("fresh registry");
        r.register(
            "interactive",
            "FC(vector) -> channel multipliers of every conv layer; CNN -> FC 512 ReLU -> Q",
            Arc::new(|s: &NetSpec, b: &mut ParamBuilder| {
                Ok(Box::new(Interactive::new(s, b)?) as Box<dyn QNetwork>)
            }),
        )
        .expect("fresh registry");
        r
    }

    /// Adds a strategy; a name can be registered once.
    pub fn register(
        &mut self,
        name: &str,
        description: &str,
        builder: FusionBuilder,
    ) -> Result<&mut Self, NetError> {
        if self.entries.contains_key(name) {
            return Err(NetError::Build(format!(
                "fusion strategy `{name}` is already registered"
            )));
        }
        self.entries.insert(
            name.to_string(),
            Entry {
                description: description.to_string(),
                builder,
            },
        );
        Ok(self)
    }

    /// The registered names, sorted.
    pub fn names(&self) -> Vec<String> {
        self.entries.keys().cloned().collect()
    }

    /// A strategy's one-line description.
    pub fn description(&self, name: &str) -> Option<&str> {
        self.entries.get(name).map(|e| e.description.as_str())
    }

    /// Whether a name is registered.
    pub fn contains(&self, name: &str) -> bool {
        self.entries.contains_key(name)
    }

    /// Checks that a strategy exists and accepts the spec, without keeping the network.
    pub fn check(&self, spec: &NetSpec) -> Result<(), NetError> {
        self.build(spec, 0).map(|_| ())
    }

    /// Builds the network for `spec`, with weights drawn from the stream
    /// `derive_rng(seed, 0, "learn.init")`.
    pub fn build(&self, spec: &NetSpec, seed: u64) -> Result<QNet, NetError> {
        self.build_bounded(spec, seed, usize::MAX)
    }

    /// [`build`](Self::build), refusing (before allocating) a network of more than
    /// `max_scalars` parameters: what loading a checkpoint uses, with the scalars the file holds.
    pub fn build_bounded(
        &self,
        spec: &NetSpec,
        seed: u64,
        max_scalars: usize,
    ) -> Result<QNet, NetError> {
        let entry = self
            .entries
            .get(&spec.fusion)
            .ok_or_else(|| NetError::UnknownFusion {
                name: spec.fusion.clone(),
                known: self.names().join(", "),
            })?;
        if spec.actions == 0 {
            return Err(NetError::Build("the action space is empty".into()));
        }
        let mut store = ParamStore::with_limit(max_scalars);
        let mut rng = derive_rng(seed, 0, "learn.init");
        let net = {
            let mut b = ParamBuilder::new(&mut store, &mut rng);
            (entry.builder)(spec, &mut b)?
        };
        QNet::from_parts(spec.clone(), store, net)
    }
}
