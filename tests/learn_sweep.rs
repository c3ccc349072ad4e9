//! A learning experiment run cell by cell (as the tasks of a cluster job array do) and then
//! collected gives the same Table 2, learning-curve plot and checkpoints, byte for byte, as
//! the whole experiment run in one process; collecting before every cell has finished names the
//! missing cells and writes nothing; the CLI lists the cells and refuses a cell past the end.

use std::path::Path;

use shopfloor_core::PluginSet;
use shopfloor_core::scenario::Scenario;
use shopfloor_learn::FusionRegistry;
use shopfloor_learn::experiment::{
    Experiment, ExperimentError, collect_experiment, run_cell, run_experiment,
};

const SWEEP: &str = r#"(
    name: "sweep",
    scenario: "corridor",
    seeds: [0, 1],
    arms: [(label: "Late DDQN", fusion: "late"), (label: "Late DQN", fusion: "late", algo: Dqn)],
    train: (
        total_steps: 240,
        network: (hidden: 16, vector_hidden: 8),
        learning_starts: 60,
        train_freq: 2,
        replay_capacity: 1000,
        target_update: Hard(period: 30),
        exploration: (start: 1.0, end: 0.1, decay_steps: 200, shape: Linear),
        eval: (every_steps: 120, episodes: 2, seed: 77, final_episodes: 3),
        checkpoint_every: 120,
    ),
)"#;

fn setup() -> (Experiment, Scenario, PluginSet, FusionRegistry) {
    (
        Experiment::from_ron_str(SWEEP, "sweep.ron").unwrap(),
        Scenario::bundled("corridor").unwrap(),
        PluginSet::new().with(shopfloor_core::TruthObservationPlugin),
        FusionRegistry::builtin(),
    )
}

fn same_bytes(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(x == y, "{} and {} differ", a.display(), b.display());
}

#[test]
fn cells_run_apart_and_collected_equal_one_run() {
    let (exp, scenario, plugins, registry) = setup();
    let cells = exp.cells();
    assert_eq!(cells.len(), 4);
    let whole = tempfile::tempdir().unwrap();
    let report = run_experiment(&exp, &scenario, &plugins, &registry, whole.path(), false).unwrap();

    let split = tempfile::tempdir().unwrap();
    // Out of order, as array tasks finish; the last cell is still missing.
    for i in [2, 0, 1] {
        let run = run_cell(&exp, i, &scenario, &plugins, &registry, split.path(), false).unwrap();
        assert_eq!(
            (run.label.as_str(), run.seed),
            (cells[i].label.as_str(), cells[i].seed)
        );
        assert_eq!(run.dir, split.path().join(&cells[i].dir_name));
    }
    match collect_experiment(&exp, &scenario, split.path()) {
        Err(e @ ExperimentError::Missing { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("cell 3 (Late DQN seed 1"), "{msg}");
            assert!(!msg.contains("cell 0"), "{msg}");
        }
        other => panic!("expected the missing cell 3, got {other:?}"),
    }
    assert!(!split.path().join("sweep.md").exists());
    run_cell(&exp, 3, &scenario, &plugins, &registry, split.path(), false).unwrap();
    let collected = collect_experiment(&exp, &scenario, split.path()).unwrap();

    assert_eq!(collected.to_markdown(), report.to_markdown());
    for f in ["sweep.md", "sweep_learning_curves.png"] {
        same_bytes(&whole.path().join(f), &split.path().join(f));
    }
    for c in &cells {
        for f in ["checkpoint.safetensors", "episodes.csv", "eval.csv"] {
            same_bytes(
                &whole.path().join(&c.dir_name).join(f),
                &split.path().join(&c.dir_name).join(f),
            );
        }
    }
    // Two seeds: Table 2 shows the across-seed interval.
    let arm = &collected.arms[0];
    assert!(
        arm.training_success_ci.0 <= arm.training_success_rate
            && arm.training_success_rate <= arm.training_success_ci.1
    );
    assert!(
        arm.global_reward_ci.0 <= arm.global_reward_average
            && arm.global_reward_average <= arm.global_reward_ci.1
    );
    assert!(collected.to_markdown().contains(&format!(
        "{:.2} [{:.2}, {:.2}]",
        arm.global_reward_average, arm.global_reward_ci.0, arm.global_reward_ci.1
    )));
}

#[test]
fn a_cell_past_the_end_is_an_error() {
    let (exp, scenario, plugins, registry) = setup();
    let dir = tempfile::tempdir().unwrap();
    let err = run_cell(&exp, 4, &scenario, &plugins, &registry, dir.path(), false).unwrap_err();
    assert!(
        matches!(err, ExperimentError::NoCell { index: 4, count: 4 }),
        "{err}"
    );
    assert!(err.to_string().contains("4 cells"), "{err}");
}

#[test]
fn the_cli_lists_cells_and_refuses_bad_cells_and_early_collects() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sweep.ron");
    std::fs::write(&file, SWEEP).unwrap();
    let shopfloor = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_shopfloor"))
            .arg("experiment")
            .arg(&file)
            .args(args)
            .arg("--out")
            .arg(dir.path().join("out"))
            .env("SHOPFLOOR_NO_PROGRESS", "1")
            .output()
            .unwrap()
    };
    let o = shopfloor(&["--list"]);
    assert!(o.status.success());
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "0\tlate-ddqn-s0\tLate DDQN\t0\n1\tlate-ddqn-s1\tLate DDQN\t1\n\
         2\tlate-dqn-s0\tLate DQN\t0\n3\tlate-dqn-s1\tLate DQN\t1\n"
    );
    let o = shopfloor(&["--cell", "4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("cell 4 does not exist: the experiment has 4 cells")
    );
    let o = shopfloor(&["--collect"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("4 of the experiment's runs have not finished: cell 0 (Late DDQN seed 0"),
        "{err}"
    );
}
