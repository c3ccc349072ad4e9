//! The crate's binary end to end, through its entry point: the scenario with a proximity
//! section checks, the `mlp` network trains on it, `run --policy beeline` drives it, the
//! experiment evaluates the scripted follower, `beeline` and the trained checkpoint side by
//! side, and an `mlp` episode replays as recorded; the stock binary refuses the same files.

use std::path::Path;
use std::process::ExitCode;

fn my_floor(args: &[&str]) -> ExitCode {
    shopfloor_cli::main_with_args(
        my_floor::setup(),
        std::iter::once("my_floor").chain(args.iter().copied()),
    )
}

fn stock(args: &[&str]) -> ExitCode {
    shopfloor_cli::main_with_args(
        shopfloor::cli_setup(),
        std::iter::once("shopfloor").chain(args.iter().copied()),
    )
}

/// The crate's files, copied into `dir` so the runs land there.
fn copy_files(dir: &Path) {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in ["floor.ron", "train.ron", "compare.ron"] {
        std::fs::copy(here.join(name), dir.join(name)).unwrap();
    }
}

#[test]
fn the_binary_checks_trains_runs_evaluates_and_replays_its_own_extensions() {
    let dir = tempfile::tempdir().unwrap();
    copy_files(dir.path());
    let path = |name: &str| dir.path().join(name).display().to_string();
    let (floor, train, compare) = (path("floor.ron"), path("train.ron"), path("compare.ron"));
    let (run, results) = (path("runs/mlp"), path("runs/compare"));

    assert_eq!(my_floor(&["scenario", "check", &floor]), ExitCode::SUCCESS);
    assert_eq!(
        my_floor(&[
            "train", &floor, "--config", &train, "--seed", "0", "--out", &run
        ]),
        ExitCode::SUCCESS
    );
    assert!(Path::new(&run).join("best.safetensors").is_file());
    assert_eq!(
        my_floor(&["run", &floor, "--policy", "beeline", "--episodes", "2"]),
        ExitCode::SUCCESS
    );
    assert_eq!(
        my_floor(&["eval", &compare, "--out", &results]),
        ExitCode::SUCCESS
    );

    let rows = std::fs::read_to_string(Path::new(&results).join("episodes.csv")).unwrap();
    for arm in ["scripted", "beeline", "mlp"] {
        let n = rows
            .lines()
            .filter(|l| l.contains(&format!(",{arm},")))
            .count();
        assert_eq!(n, 10, "arm {arm}: {rows}");
    }
    let key = rows
        .lines()
        .find(|l| l.contains(",mlp,"))
        .and_then(|l| l.split(',').next())
        .unwrap()
        .to_string();
    assert_eq!(
        my_floor(&["replay", &key, "--from", &results]),
        ExitCode::SUCCESS
    );

    // The stock binary knows neither the section, nor the policy, nor the network.
    assert_eq!(stock(&["scenario", "check", &floor]), ExitCode::from(2));
    assert_eq!(
        stock(&["run", "corridor", "--policy", "beeline", "--episodes", "1"]),
        ExitCode::from(2)
    );
    assert_eq!(
        stock(&[
            "run",
            "corridor",
            "--policy",
            &format!("checkpoint:{run}"),
            "--episodes",
            "1"
        ]),
        ExitCode::from(2)
    );
}

#[test]
fn a_bad_proximity_setting_names_the_field_and_its_range() {
    let dir = tempfile::tempdir().unwrap();
    copy_files(dir.path());
    let floor = dir.path().join("floor.ron");
    let text = std::fs::read_to_string(&floor)
        .unwrap()
        .replace("noise_std: 0.05", "noise_std: 3.0");
    std::fs::write(&floor, text).unwrap();
    let scenario = shopfloor::core::scenario::Scenario::resolve(floor.to_str().unwrap()).unwrap();
    let err = my_floor::plugins()
        .build(scenario)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("plugins.proximity.noise_std"), "{err}");
    assert!(err.contains("[0, 1]"), "{err}");
}
