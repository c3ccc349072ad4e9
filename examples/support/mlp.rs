//! The `mlp` fusion strategy of `examples/custom_fusion.rs`, shared with `examples/my_floor`: a
//! two-layer MLP on the non-visual vector (it ignores the camera), the fusion registry that
//! knows it, and a `PolicyResolver` whose checkpoints may use it. Not an example of its own.

use std::sync::Arc;

use candle_core::Tensor;
use shopfloor_eval::{BuiltinPolicies, PolicyError, PolicyFactory, PolicyRequest, PolicyResolver};
use shopfloor_learn::net::{Dense, FusionRegistry, Mode, NetError, NetInput, NetSpec, QNetwork};
use shopfloor_learn::ops::Activation;
use shopfloor_learn::params::ParamBuilder;

/// vector -> hidden ReLU -> hidden ReLU -> Q.
pub struct Mlp {
    l1: Dense,
    l2: Dense,
    out: Dense,
}

impl Mlp {
    pub fn new(spec: &NetSpec, b: &mut ParamBuilder) -> Result<Self, NetError> {
        if spec.vector_len == 0 {
            return Err(NetError::MissingVector {
                fusion: spec.fusion.clone(),
            });
        }
        let h = spec.layers.hidden;
        Ok(Self {
            l1: Dense::new(&mut b.pp("l1"), spec.vector_len, h)?,
            l2: Dense::new(&mut b.pp("l2"), h, h)?,
            out: Dense::new(&mut b.pp("out"), h, spec.actions)?,
        })
    }
}

impl QNetwork for Mlp {
    fn forward(&self, input: &NetInput, mode: Mode) -> candle_core::Result<Tensor> {
        let v = input
            .vector
            .as_ref()
            .ok_or_else(|| candle_core::Error::Msg("mlp needs the vector".into()))?;
        let h = self.l1.forward(v, Activation::Relu, mode)?;
        let h = self.l2.forward(&h, Activation::Relu, mode)?;
        self.out.forward(&h, Activation::Identity, mode)
    }
}

/// The built-in strategies plus `mlp`.
pub fn registry_with_mlp() -> FusionRegistry {
    let mut registry = FusionRegistry::builtin();
    registry
        .register(
            "mlp",
            "two ReLU layers on the vector; ignores the camera",
            Arc::new(|spec: &NetSpec, b: &mut ParamBuilder| {
                Ok(Box::new(Mlp::new(spec, b)?) as Box<dyn QNetwork>)
            }),
        )
        .expect("`mlp` is not a built-in name");
    registry
}

/// The built-in policy specs, with checkpoints that may use `mlp`: the value a binary hands
/// the evaluator (and `shopfloor_cli::Setup::policies`, so that `shopfloor train`, `eval`,
/// `run --policy checkpoint:PATH` and `replay` of its own command line know `mlp`).
pub struct WithMlp;

impl PolicyResolver for WithMlp {
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError> {
        BuiltinPolicies.resolve(request)
    }
    fn fusions(&self) -> FusionRegistry {
        registry_with_mlp()
    }
}
