//! Your own `shopfloor` binary: the whole command line (`run`, `eval`, `train`, `replay`,
//! `scenario check`, ...) with the standard plugins plus one of yours, here the proximity sensor
//! of `custom_sensor`, set up by the scenario file's `plugins: {"proximity": (noise_std: ..)}`
//! section. The stock `shopfloor` binary refuses such a file (no plugin it loads reads the
//! section); this one runs it.
//!
//! Use it as the CLI: `cargo run --example custom_cli -- scenario check my_floor.ron`, or
//! `cargo run --example custom_cli -- run my_floor.ron --policy scripted`. With no arguments it
//! shows itself: it writes the bundled factory with a proximity section to a temporary folder,
//! then checks and runs it through this binary's entry point, and shows that the stock setup
//! refuses the same file.

#[path = "support/proximity.rs"]
mod proximity;

use std::process::ExitCode;

use proximity::ProximityPlugin;
use shopfloor::core::prelude::*;

/// The plugins every command of this binary builds its worlds from.
fn plugins() -> PluginSet {
    shopfloor::standard_plugins().with(ProximityPlugin)
}

fn setup() -> shopfloor_cli::Setup {
    shopfloor_cli::Setup {
        plugins,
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
    for args in [
        vec!["scenario", "check", &file],
        vec!["run", &file, "--policy", "scripted", "--episodes", "1"],
    ] {
        println!("$ custom_cli {}", args.join(" "));
        let code =
            shopfloor_cli::main_with_args(setup(), std::iter::once("custom_cli").chain(args));
        assert_eq!(code, ExitCode::SUCCESS, "this binary reads the section");
    }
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
