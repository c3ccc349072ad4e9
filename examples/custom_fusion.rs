//! A fusion strategy added from outside `shopfloor_learn`: a two-layer MLP on the non-visual
//! vector (it ignores the camera), registered under the name `mlp`, trained with Double DQN on
//! the one-gate corridor, then loaded back from its checkpoint through the same registry.
//!
//! Run: `cargo run --release --example custom_fusion`

use std::sync::Arc;

use candle_core::Tensor;
use shopfloor_learn::config::{
    EvalConfig, Exploration, OptimizerConfig, TargetUpdate, TrainConfig,
};
use shopfloor_learn::net::{
    Dense, FusionRegistry, Mode, NetError, NetInput, NetSpec, NetworkConfig, QNetwork,
};
use shopfloor_learn::ops::Activation;
use shopfloor_learn::params::ParamBuilder;
use shopfloor_learn::{CheckpointPolicy, TrainOptions, train};

/// vector -> hidden ReLU -> hidden ReLU -> Q.
struct Mlp {
    l1: Dense,
    l2: Dense,
    out: Dense,
}

impl Mlp {
    fn new(spec: &NetSpec, b: &mut ParamBuilder) -> Result<Self, NetError> {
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

fn main() -> anyhow::Result<()> {
    // SAFETY: first thing in main, before any thread exists.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    let mut registry = FusionRegistry::builtin();
    registry.register(
        "mlp",
        "two ReLU layers on the vector; ignores the camera",
        Arc::new(|spec: &NetSpec, b: &mut ParamBuilder| {
            Ok(Box::new(Mlp::new(spec, b)?) as Box<dyn QNetwork>)
        }),
    )?;
    println!("registered strategies: {}", registry.names().join(", "));

    let scenario = shopfloor_core::scenario::Scenario::bundled("corridor")?;
    let plugins = shopfloor_core::PluginSet::new().with(shopfloor_core::TruthObservationPlugin);
    let cfg = TrainConfig {
        fusion: "mlp".into(),
        total_steps: 4_000,
        network: NetworkConfig {
            hidden: 64,
            vector_hidden: 32,
        },
        gamma: 0.95,
        optimizer: OptimizerConfig {
            lr: 1e-3,
            ..Default::default()
        },
        learning_starts: 300,
        train_freq: 1,
        target_update: TargetUpdate::Hard { period: 200 },
        exploration: Exploration {
            decay_steps: 2_000,
            ..Default::default()
        },
        eval: EvalConfig {
            every_steps: 1_000,
            episodes: 10,
            seed: 77,
            final_episodes: 50,
            ..EvalConfig::default()
        },
        checkpoint_every: 0,
        ..TrainConfig::default()
    };
    let out = std::env::temp_dir().join(format!("shopfloor-custom-fusion-{}", std::process::id()));
    let summary = train(
        &scenario,
        &plugins,
        &cfg,
        &registry,
        &TrainOptions::new(&out),
    )?;
    let eval = summary.final_eval.expect("final evaluation configured");
    println!(
        "mlp on corridor: {} steps, {} updates, greedy success {:.0}% over {} episodes",
        summary.env_steps,
        summary.updates,
        eval.success_rate * 100.0,
        eval.episodes
    );

    // The checkpoint names the strategy; loading it needs a registry that knows it.
    assert!(CheckpointPolicy::load(&out).is_err());
    let policy = CheckpointPolicy::load_with(&out, &registry)?;
    println!(
        "reloaded {} from {}",
        shopfloor_core::policy::Policy::name(&policy),
        policy.path().display()
    );
    std::fs::remove_dir_all(&out)?;
    Ok(())
}
