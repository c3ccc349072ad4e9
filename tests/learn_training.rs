//! Training runs on the one-gate corridor (vector observation, no camera): a tiny run learns
//! to pass the gate, the same seed gives the same run byte for byte, and a run interrupted
//! after a checkpoint and resumed ends exactly where the uninterrupted run ends, with complete
//! CSV files.

use std::path::Path;

use shopfloor_core::PluginSet;
use shopfloor_core::scenario::Scenario;
use shopfloor_learn::config::{
    DecayShape, EvalConfig, Exploration, OptimizerConfig, TargetUpdate, TrainConfig,
};
use shopfloor_learn::metrics::EpisodeRow;
use shopfloor_learn::net::NetworkConfig;
use shopfloor_learn::{FusionRegistry, TrainOptions, train};

fn corridor() -> (Scenario, PluginSet) {
    (
        Scenario::bundled("corridor").unwrap(),
        PluginSet::new().with(shopfloor_core::TruthObservationPlugin),
    )
}

/// A small config that learns the corridor in a few thousand steps.
fn config(total_steps: u64) -> TrainConfig {
    TrainConfig {
        fusion: "late".into(),
        seed: 3,
        total_steps,
        network: NetworkConfig {
            hidden: 64,
            vector_hidden: 32,
        },
        gamma: 0.95,
        optimizer: OptimizerConfig {
            lr: 1e-3,
            ..Default::default()
        },
        batch_size: 32,
        replay_capacity: 10_000,
        learning_starts: 300,
        train_freq: 1,
        target_update: TargetUpdate::Hard { period: 200 },
        exploration: Exploration {
            start: 1.0,
            end: 0.05,
            decay_steps: 1_500,
            shape: DecayShape::Linear,
        },
        eval: EvalConfig {
            every_steps: 500,
            episodes: 5,
            seed: 77,
            final_episodes: 20,
        },
        checkpoint_every: 400,
        ..TrainConfig::default()
    }
}

fn rows(dir: &Path) -> Vec<EpisodeRow> {
    csv::Reader::from_path(dir.join("episodes.csv"))
        .unwrap()
        .deserialize()
        .map(|r| r.unwrap())
        .collect()
}

#[test]
fn a_tiny_run_learns_to_pass_the_gate() {
    let (scenario, plugins) = corridor();
    let dir = tempfile::tempdir().unwrap();
    let s = train(
        &scenario,
        &plugins,
        &config(3_000),
        &FusionRegistry::builtin(),
        &TrainOptions::new(dir.path()),
    )
    .unwrap();
    let eval = s.final_eval.expect("final evaluation");
    assert!(
        eval.success_rate >= 0.9,
        "greedy success {:.0}% after {} steps",
        eval.success_rate * 100.0,
        s.env_steps
    );
    // The run folder has everything the docs promise.
    for f in [
        "checkpoint.safetensors",
        "checkpoint.json",
        "episodes.csv",
        "eval.csv",
        "learning_curve.png",
        "summary.json",
    ] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    let r = rows(dir.path());
    assert_eq!(r.len() as u64, s.episodes);
    assert!(r.windows(2).all(|w| w[1].episode == w[0].episode + 1));
    assert!(r.last().unwrap().mean_loss.is_some());
    // A second run into the same folder without --resume is refused.
    let err = train(
        &scenario,
        &plugins,
        &config(3_000),
        &FusionRegistry::builtin(),
        &TrainOptions::new(dir.path()),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("--resume"), "{err}");
}

#[test]
fn same_seed_same_run_byte_for_byte() {
    let (scenario, plugins) = corridor();
    let mut cfg = config(1_200);
    cfg.eval.final_episodes = 0;
    let run = |d: &Path| {
        train(
            &scenario,
            &plugins,
            &cfg,
            &FusionRegistry::builtin(),
            &TrainOptions::new(d),
        )
        .unwrap()
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run(a.path());
    run(b.path());
    for f in [
        "checkpoint.safetensors",
        "checkpoint.json",
        "episodes.csv",
        "eval.csv",
        "replay-1200.bin",
    ] {
        assert_eq!(
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
            "{f} differs between two runs with the same seed"
        );
    }
    let mut other = cfg.clone();
    other.seed += 1;
    let c = tempfile::tempdir().unwrap();
    train(
        &scenario,
        &plugins,
        &other,
        &FusionRegistry::builtin(),
        &TrainOptions::new(c.path()),
    )
    .unwrap();
    assert_ne!(
        std::fs::read(a.path().join("checkpoint.safetensors")).unwrap(),
        std::fs::read(c.path().join("checkpoint.safetensors")).unwrap()
    );
}

#[test]
fn resume_after_an_interruption_continues_exactly() {
    let (scenario, plugins) = corridor();
    let mut cfg = config(1_500);
    cfg.eval.final_episodes = 0;
    let reg = FusionRegistry::builtin();
    let whole = tempfile::tempdir().unwrap();
    train(
        &scenario,
        &plugins,
        &cfg,
        &reg,
        &TrainOptions::new(whole.path()),
    )
    .unwrap();

    // Killed at step 1000: the last checkpoint is at 800, the CSV has rows past it.
    let cut = tempfile::tempdir().unwrap();
    let mut opts = TrainOptions::new(cut.path());
    opts.interrupt_at = Some(1_000);
    let s = train(&scenario, &plugins, &cfg, &reg, &opts).unwrap();
    assert!(s.interrupted);
    let before = rows(cut.path()).len();

    opts.interrupt_at = None;
    opts.resume = true;
    let s = train(&scenario, &plugins, &cfg, &reg, &opts).unwrap();
    assert_eq!(s.resumed_from, Some(800));
    assert_eq!(s.env_steps, 1_500);

    let (a, b) = (rows(whole.path()), rows(cut.path()));
    assert!(b.len() > before, "the resumed run added episodes");
    let ids: Vec<u64> = b.iter().map(|r| r.episode).collect();
    assert_eq!(
        ids,
        (0..b.len() as u64).collect::<Vec<_>>(),
        "no duplicate or missing rows"
    );
    assert_eq!(
        a, b,
        "the resumed run logs the same episodes as the uninterrupted one"
    );
    for f in ["checkpoint.safetensors", "eval.csv", "replay-1500.bin"] {
        assert_eq!(
            std::fs::read(whole.path().join(f)).unwrap(),
            std::fs::read(cut.path().join(f)).unwrap(),
            "{f} differs from the uninterrupted run"
        );
    }
    assert!(
        !cut.path().join("replay-800.bin").exists(),
        "stale replay files are removed"
    );

    // Resuming with a changed config, or a scenario it was not trained on, is refused clearly.
    let mut changed = cfg.clone();
    changed.gamma = 0.5;
    let err = train(&scenario, &plugins, &changed, &reg, &opts)
        .unwrap_err()
        .to_string();
    assert!(err.contains("gamma"), "{err}");
    let factory = Scenario::bundled("factory").unwrap();
    let err = train(&factory, &plugins, &cfg, &reg, &opts)
        .unwrap_err()
        .to_string();
    assert!(err.contains("corridor"), "{err}");
}
