//! One module per subcommand.

mod detector;
mod eval;
mod experiment;
mod merge;
mod policy;
mod replay;
mod run;
mod scenario;
mod scenario_walk;
mod snapshot;
mod train;

use clap::Subcommand;

use crate::Setup;

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a seeded batch of episodes of a policy and print a table and a summary.
    Run(run::RunArgs),
    /// Write what the robot sees along the scripted route: camera PNGs and sensor readings.
    Snapshot(snapshot::SnapshotArgs),
    /// Run every arm x seed episode of an experiment file in parallel into a results folder.
    Eval(eval::EvalArgs),
    /// Re-run exactly the episode a replay key names (optionally recording it with rerun).
    Replay(replay::ReplayArgs),
    /// Combine the results folders of an experiment's shards.
    Merge(merge::MergeArgs),
    /// Train a fusion strategy with DQN or Double DQN; write a run folder with checkpoints.
    Train(train::TrainArgs),
    /// Work with trained policies: join several into an ensemble checkpoint.
    Policy(policy::PolicyArgs),
    /// Train every arm of a learning experiment and print the paper's Table 2.
    Experiment(experiment::ExperimentArgs),
    /// The person detector: render a dataset, train, score a checkpoint.
    Detector(detector::DetectorArgs),
    /// Check a scenario file, or draw worlds of a scenario distribution (one as a file, or a
    /// dozen as a picture).
    Scenario(scenario::ScenarioArgs),
}

/// Runs a subcommand with the binary's plugins (and recorder).
pub fn dispatch(cmd: Command, setup: &Setup) -> anyhow::Result<()> {
    match cmd {
        Command::Run(a) => run::run(a, setup),
        Command::Snapshot(a) => snapshot::run(a, setup),
        Command::Eval(a) => eval::run(a, setup),
        Command::Replay(a) => replay::run(a, setup),
        Command::Merge(a) => merge::run(a, setup),
        Command::Train(a) => train::run(a, setup),
        Command::Experiment(a) => experiment::run(a, setup),
        Command::Policy(a) => policy::run(a),
        Command::Detector(a) => detector::run(a),
        Command::Scenario(a) => scenario::run(a, setup),
    }
}

/// Loads a scenario named on the command line, or the bundled factory.
pub fn load_scenario(arg: Option<&str>) -> anyhow::Result<shopfloor_core::scenario::Scenario> {
    let name = arg.unwrap_or("factory");
    Ok(shopfloor_core::scenario::Scenario::resolve(name)?)
}

/// An evaluator error as a CLI error: bad input (exit code 2) or a failed run (1).
fn eval_error(e: shopfloor_eval::EvalError) -> anyhow::Error {
    if e.is_bad_input() {
        crate::BadInput(e.to_string()).into()
    } else {
        e.into()
    }
}
