//! A fusion strategy added from outside `shopfloor_learn`: a two-layer MLP on the non-visual
//! vector (it ignores the camera), registered under the name `mlp`, trained with Double DQN on
//! the one-gate corridor, loaded back from its checkpoint through the same registry, and
//! evaluated as an experiment arm (`checkpoint:PATH`) by a policy resolver whose fusion
//! networks include `mlp`: the value `shopfloor_cli::Setup::policies` hands every command.
//!
//! Run: `cargo run --release --example custom_fusion`

#[path = "support/mlp.rs"]
mod mlp;

use mlp::{WithMlp, registry_with_mlp};
use shopfloor_eval::{BuiltinPolicies, PolicyResolver};
use shopfloor_learn::config::{
    EvalConfig, Exploration, OptimizerConfig, TargetUpdate, TrainConfig,
};
use shopfloor_learn::net::NetworkConfig;
use shopfloor_learn::{CheckpointPolicy, TrainOptions, train};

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
    let run_dir = tempfile::Builder::new()
        .prefix("shopfloor-custom-fusion-")
        .tempdir()?;
    let out = run_dir.path().to_path_buf();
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
    Ok(())
}
