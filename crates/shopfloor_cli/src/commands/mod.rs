//! One module per subcommand.

mod experiment;
mod run;
mod train;

use clap::Subcommand;

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a seeded batch of episodes of a policy and print a table and a summary.
    Run(run::RunArgs),
    /// Train a fusion strategy with DQN or Double DQN; write a run folder with checkpoints.
    Train(train::TrainArgs),
    /// Train every arm of a learning experiment and print the paper's Table 2.
    Experiment(experiment::ExperimentArgs),
}

/// Runs a subcommand.
pub fn dispatch(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Run(a) => run::run(a),
        Command::Train(a) => train::run(a),
        Command::Experiment(a) => experiment::run(a),
    }
}

/// Loads a scenario named on the command line, or the bundled factory.
pub fn load_scenario(arg: Option<&str>) -> anyhow::Result<shopfloor_core::scenario::Scenario> {
    let name = arg.unwrap_or("factory");
    Ok(shopfloor_core::scenario::Scenario::resolve(name)?)
}
