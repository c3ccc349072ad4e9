//! A fusion strategy added from outside `shopfloor_learn`: a two-layer MLP on the non-visual
//! vector (it ignores the camera), registered under the name `mlp`, trained with Double DQN on
//! the one-gate corridor, loaded back from its checkpoint through the same registry, and
//! evaluated as an experiment arm (`checkpoint:PATH`) by a policy resolver whose fusion
//! networks include `mlp`: the value `shopfloor_cli::Setup::policies` hands every command.
//!
//! Run: `cargo run --release --example custom_fusion`

use std::sync::Arc;

use candle_core::Tensor;
use shopfloor_eval::{BuiltinPolicies, PolicyFactory, PolicyRequest, PolicyResolver};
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

/// The built-in strategies plus `mlp`.
fn registry_with_mlp() -> FusionRegistry {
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
struct WithMlp;

impl PolicyResolver for WithMlp {
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, String> {
        BuiltinPolicies.resolve(request)
    }
    fn fusions(&self) -> FusionRegistry {
        registry_with_mlp()
    }
}

fn main() -> anyhow::Result<()> {
    // SAFETY: first thing in main, before any thread exists.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    let registry = registry_with_mlp();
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

    // Evaluated like any checkpoint, by an experiment arm, once the resolver knows `mlp`.
    let experiment = shopfloor_eval::experiment::parse_experiment(
        &format!(
            r#"(seeds: Range(start: 0, end: 5), plots: (trajectories: 0),
                arms: [(name: "mlp", scenario: "corridor", policy: "checkpoint:{}")])"#,
            out.display()
        ),
        "<mlp experiment>",
    )?;
    let prepare = |policies: &dyn PolicyResolver| {
        shopfloor_eval::experiment::prepare(
            &experiment,
            "mlp".into(),
            "<mlp experiment>",
            ".".as_ref(),
            &plugins,
            policies,
        )
    };
    assert!(
        prepare(&BuiltinPolicies).is_err(),
        "the built-in fusions lack mlp"
    );
    let report = shopfloor_eval::run(
        &prepare(&WithMlp)?,
        &plugins,
        &shopfloor_eval::RunOptions {
            jobs: 1,
            out: out.join("eval"),
            resume: false,
            shard: None,
            plots: false,
            progress: false,
        },
    )?;
    println!(
        "evaluated as an experiment arm: success {}",
        report.summary.arms[0].success_rate.fmt_percent()
    );
    std::fs::remove_dir_all(&out)?;
    Ok(())
}
