//! One module per subcommand.

mod run;
mod snapshot;

use clap::Subcommand;

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a seeded batch of episodes of a policy and print a table and a summary.
    Run(run::RunArgs),
    /// Write what the robot sees along the scripted route: camera PNGs and sensor readings.
    Snapshot(snapshot::SnapshotArgs),
}

/// Runs a subcommand.
pub fn dispatch(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Run(a) => run::run(a),
        Command::Snapshot(a) => snapshot::run(a),
    }
}

/// Loads a scenario named on the command line, or the bundled factory.
pub fn load_scenario(arg: Option<&str>) -> anyhow::Result<shopfloor_core::scenario::Scenario> {
    let name = arg.unwrap_or("factory");
    Ok(shopfloor_core::scenario::Scenario::resolve(name)?)
}
