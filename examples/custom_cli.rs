//! Your own `shopfloor` binary: the whole command line (`run`, `eval`, `merge`, `replay`,
//! `train`, `scenario check`, ...) with the standard plugins plus one of yours, here the
//! proximity sensor of `custom_sensor`, set up by the scenario file's
//! `plugins: {"proximity": (noise_std: ..)}` section, and with the `beeline` policy of
//! `custom_policy_eval` known by name to `run`, `eval`, `merge` and `replay`. The stock
//! `shopfloor` binary refuses such a file (no plugin it loads reads the section) and such an
//! arm; this one runs them.
//!
//! Use it as the CLI: `cargo run --example custom_cli -- scenario check my_floor.ron`,
//! `cargo run --example custom_cli -- eval my_experiment.ron --out runs/mine`. With no
//! arguments it shows itself: it writes the bundled factory with a proximity section and an
//! experiment with a `beeline` arm to a temporary folder, then checks the scenario, runs it,
//! evaluates the experiment and replays one of its episodes through this binary's entry point,
//! and shows that the stock setup refuses the same scenario.

#[path = "support/beeline.rs"]
mod beeline;
#[path = "support/proximity.rs"]
mod proximity;

use std::process::ExitCode;

use beeline::WithBeeline;
use proximity::ProximityPlugin;
use shopfloor::core::prelude::*;

/// The plugins every command of this binary builds its worlds from.
fn plugins() -> PluginSet {
    shopfloor::standard_plugins().with(ProximityPlugin)
}

fn setup() -> shopfloor_cli::Setup {
    shopfloor_cli::Setup {
        plugins,
        policies: &WithBeeline,
        ..shopfloor::cli_setup()
    }
}

fn main() -> ExitCode {
    if std::env::args_os().len() > 1 {
        return shopfloor_cli::main_entry(setup());
    }
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("factory_proximity.ron");
    let mut scenario = Scenario::bundled("factory").expect("bundled");
    scenario.plugins.insert(
        "proximity".into(),
        PluginSection::from_ron("(noise_std: 0.05)").expect("RON"),
    );
    std::fs::write(&path, scenario.to_ron()).expect("the scenario is written");
    let file = path.display().to_string();
    let experiment = dir.path().join("beeline.ron");
    std::fs::write(
        &experiment,
        r#"(
    seeds: Range(start: 0, end: 3),
    arms: [
        (name: "scripted", scenario: "factory_proximity.ron", policy: "scripted"),
        (name: "beeline", scenario: "factory_proximity.ron", policy: "beeline"),
    ],
    plots: (trajectories: 0),
)"#,
    )
    .expect("the experiment is written");
    let out = dir.path().join("runs");
    let (experiment, out_dir) = (experiment.display().to_string(), out.display().to_string());
    for args in [
        vec!["scenario", "check", &file],
        vec!["run", &file, "--policy", "beeline", "--episodes", "1"],
        vec!["eval", &experiment, "--out", &out_dir],
    ] {
        println!("$ custom_cli {}", args.join(" "));
        let code =
            shopfloor_cli::main_with_args(setup(), std::iter::once("custom_cli").chain(args));
        assert_eq!(
            code,
            ExitCode::SUCCESS,
            "this binary reads the section and the arm"
        );
    }
    // Replay the beeline arm's first episode from the results, by its key.
    let rows = std::fs::read_to_string(out.join("episodes.csv")).expect("episodes.csv");
    let key = rows
        .lines()
        .find(|l| l.contains(",beeline,"))
        .and_then(|l| l.split(',').next())
        .expect("a beeline row")
        .to_string();
    println!("$ custom_cli replay {key} --from {out_dir}");
    let code =
        shopfloor_cli::main_with_args(setup(), ["custom_cli", "replay", &key, "--from", &out_dir]);
    assert_eq!(code, ExitCode::SUCCESS, "the episode replays as recorded");
    println!("$ shopfloor scenario check {file}   (the stock plugins)");
    let stock = shopfloor_cli::main_with_args(
        shopfloor::cli_setup(),
        ["shopfloor", "scenario", "check", &file],
    );
    assert_eq!(
        stock,
        ExitCode::from(2),
        "no stock plugin reads `proximity`"
    );
    ExitCode::SUCCESS
}
