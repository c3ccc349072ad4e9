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
use shopfloor_learn::metrics::{EpisodeRow, EvalRow};
use shopfloor_learn::net::NetworkConfig;
use shopfloor_learn::train::SelectedParams;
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
            guide: 0.0,
        },
        eval: EvalConfig {
            every_steps: 500,
            episodes: 5,
            seed: 77,
            final_episodes: 20,
            validation_seed: 78,
            keep_best: true,
        },
        checkpoint_every: 400,
        ..TrainConfig::default()
    }
}

/// [`config`] without periodic or final evaluations (nothing is kept but the last parameters).
fn config_without_evaluations(total_steps: u64) -> TrainConfig {
    let mut cfg = config(total_steps);
    cfg.eval.every_steps = 0;
    cfg.eval.final_episodes = 0;
    cfg.eval.keep_best = false;
    cfg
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
        "best.safetensors",
        "best.json",
        "episodes.csv",
        "eval.csv",
        "learning_curve.png",
        "summary.json",
    ] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    // The kept parameters are those of the first validation with the highest success rate,
    // then mean reward, and the test evaluation is of them.
    let evals: Vec<EvalRow> = csv::Reader::from_path(dir.path().join("eval.csv"))
        .unwrap()
        .deserialize()
        .map(|r| r.unwrap())
        .collect();
    assert_eq!(evals.len(), 6, "validations at 500, 1000, ..., 3000 steps");
    let mut want = &evals[0];
    for e in &evals[1..] {
        if e.success_rate > want.success_rate
            || (e.success_rate == want.success_rate && e.mean_reward > want.mean_reward)
        {
            want = e;
        }
    }
    let best = s.best.expect("a best validation");
    assert_eq!(s.selected, SelectedParams::Best);
    assert_eq!(
        (best.env_steps, best.success_rate, best.mean_reward),
        (want.env_steps, want.success_rate, want.mean_reward)
    );
    assert_eq!(eval.seed, 77, "the test seed, not the validation seed");
    let kept =
        shopfloor_learn::CheckpointPolicy::load(dir.path().join("best.safetensors")).unwrap();
    assert_eq!(kept.meta().progress.env_steps, best.env_steps);
    // A run folder as a policy means its selected parameters.
    let folder = shopfloor_learn::CheckpointPolicy::load(dir.path()).unwrap();
    assert_eq!(folder.meta().progress.env_steps, best.env_steps);
    assert_eq!(
        s.final_eval_last.is_some(),
        best.env_steps != s.env_steps,
        "the last parameters are evaluated too when they are not the kept ones"
    );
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
    // Without keep_best the last parameters are the result and no best file is written.
    let mut last = cfg.clone();
    last.eval.keep_best = false;
    let d = tempfile::tempdir().unwrap();
    let s = train(
        &scenario,
        &plugins,
        &last,
        &FusionRegistry::builtin(),
        &TrainOptions::new(d.path()),
    )
    .unwrap();
    assert_eq!((s.selected, s.best), (SelectedParams::Last, None));
    assert!(!d.path().join("best.safetensors").exists());
    for f in ["episodes.csv", "eval.csv"] {
        assert_eq!(
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(d.path().join(f)).unwrap(),
            "keeping the best changes nothing about training ({f})"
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
    for f in [
        "checkpoint.safetensors",
        "eval.csv",
        "replay-1500.bin",
        "best.safetensors",
    ] {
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

#[test]
fn stepping_threads_do_not_change_the_run() {
    // Two environments stepped on one thread or on two: the same episodes, losses,
    // validations, kept parameters and test evaluation.
    let (scenario, plugins) = corridor();
    let run = |threads: usize| {
        let mut cfg = config(1_200);
        cfg.num_envs = 2;
        cfg.threads = threads;
        cfg.eval.final_episodes = 6;
        let dir = tempfile::tempdir().unwrap();
        let s = train(
            &scenario,
            &plugins,
            &cfg,
            &FusionRegistry::builtin(),
            &TrainOptions::new(dir.path()),
        )
        .unwrap();
        let read = |f: &str| std::fs::read(dir.path().join(f)).unwrap();
        (s, read("episodes.csv"), read("eval.csv"), dir)
    };
    let (a, a_episodes, a_evals, _da) = run(1);
    let (b, b_episodes, b_evals, _db) = run(2);
    assert_eq!(a_episodes, b_episodes, "episodes.csv");
    assert_eq!(a_evals, b_evals, "eval.csv");
    assert_eq!(
        (a.best, a.final_eval, a.updates),
        (b.best, b.final_eval, b.updates)
    );
}

#[test]
fn summary_json_reports_the_phase_split() {
    // Every phase runs in this short run (validation, periodic checkpoints, a test
    // evaluation), and summary.json says how long each took: non-negative figures that do not
    // overlap, so they sum to at most the invocation's wall time.
    let (scenario, plugins) = corridor();
    let mut cfg = config(600);
    cfg.eval.every_steps = 200;
    cfg.eval.episodes = 2;
    cfg.eval.final_episodes = 2;
    cfg.checkpoint_every = 200;
    let dir = tempfile::tempdir().unwrap();
    let s = train(
        &scenario,
        &plugins,
        &cfg,
        &FusionRegistry::builtin(),
        &TrainOptions::new(dir.path()),
    )
    .unwrap();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    let split = json["phase_seconds"]
        .as_object()
        .expect("summary.json has phase_seconds");
    let phases = [
        "setup",
        "collect",
        "update",
        "validate",
        "checkpoint",
        "finish",
    ];
    let seconds = |k: &str| {
        split[k]
            .as_f64()
            .unwrap_or_else(|| panic!("phase_seconds.{k} is a number"))
    };
    let total = seconds("total");
    assert_eq!(total, json["wall_seconds"].as_f64().unwrap());
    let mut sum = 0.0;
    for p in phases {
        let t = seconds(p);
        assert!(t >= 0.0, "{p}: {t}");
        assert!(t > 0.0, "{p} ran in this run but took no time");
        sum += t;
    }
    // Each figure is rounded to f64 on its own: allow for that, not for overlap.
    assert!(
        sum <= total + 1e-9,
        "phases sum to {sum} s > total {total} s"
    );
    assert_eq!(split.len(), phases.len() + 1, "{split:?}");
    assert_eq!(s.phase_seconds.total, total);
}

/// Guided exploration (`exploration.guide`): exploratory steps take the scripted follower's
/// action, so with epsilon 1 and guide 1 every training episode passes the gate; the run is
/// reproducible, and resumed from a checkpoint it logs the same episodes as uninterrupted.
#[test]
fn guided_exploration_fills_the_buffer_with_passes_and_resumes_exactly() {
    let (scenario, plugins) = corridor();
    let reg = FusionRegistry::builtin();
    let mut cfg = config_without_evaluations(1_000);
    cfg.exploration.end = 1.0;
    cfg.exploration.guide = 1.0;
    // A whole run of `cfg` in a fresh folder: its training episodes.
    let run = |cfg: &TrainConfig| {
        let dir = tempfile::tempdir().unwrap();
        train(
            &scenario,
            &plugins,
            cfg,
            &reg,
            &TrainOptions::new(dir.path()),
        )
        .unwrap();
        rows(dir.path())
    };
    let guided = run(&cfg);
    assert!(guided.len() >= 5);
    assert!(guided.iter().all(|r| r.success), "{guided:?}");
    // Without the guide the same budget passes the gate rarely.
    cfg.exploration.guide = 0.0;
    let random = run(&cfg);
    let rate = |r: &[EpisodeRow]| r.iter().filter(|e| e.success).count() as f64 / r.len() as f64;
    assert!(rate(&random) < 0.5, "{}", rate(&random));
    // Half guided, interrupted after a checkpoint and resumed: the same episodes.
    cfg.exploration.guide = 0.5;
    let half = run(&cfg);
    let cut = tempfile::tempdir().unwrap();
    let mut opts = TrainOptions::new(cut.path());
    opts.interrupt_at = Some(700);
    train(&scenario, &plugins, &cfg, &reg, &opts).unwrap();
    opts.interrupt_at = None;
    opts.resume = true;
    train(&scenario, &plugins, &cfg, &reg, &opts).unwrap();
    assert_eq!(half, rows(cut.path()));
}

/// Multi-step returns (`n_step`): a three-step run learns from other targets than the one-step
/// run of the same seed, and an interrupted and resumed three-step run ends exactly where the
/// uninterrupted one does (the successor index is rebuilt from the restored buffer).
#[test]
fn multi_step_returns_change_the_targets_and_resume_exactly() {
    let (scenario, plugins) = corridor();
    let reg = FusionRegistry::builtin();
    let mut cfg = config_without_evaluations(1_000);
    let params = |cfg: &TrainConfig, interrupt: Option<u64>| {
        let dir = tempfile::tempdir().unwrap();
        let mut opts = TrainOptions::new(dir.path());
        if interrupt.is_some() {
            opts.interrupt_at = interrupt;
            train(&scenario, &plugins, cfg, &reg, &opts).unwrap();
            opts.interrupt_at = None;
            opts.resume = true;
        }
        train(&scenario, &plugins, cfg, &reg, &opts).unwrap();
        (
            std::fs::read(dir.path().join("checkpoint.safetensors")).unwrap(),
            rows(dir.path()),
        )
    };
    let one = params(&cfg, None);
    cfg.n_step = 3;
    let three = params(&cfg, None);
    assert_ne!(one.0, three.0, "three-step targets train other parameters");
    let resumed = params(&cfg, Some(700));
    assert!(resumed.0 == three.0, "the resumed three-step run differs");
    assert_eq!(resumed.1, three.1);
}
