//! # shopfloor_cli
//!
//! The `shopfloor` command line: `run`, `snapshot`, `train`, `experiment`, `eval`, `replay`,
//! `merge`, `detector`, `scenario`. Exit code 0 on success, 1 when a run fails, 2 for bad input (a broken
//! scenario, experiment or checkpoint, or a bad argument), always with a message that says
//! where the problem is.
//!
//! The CLI builds worlds from the plugin set the binary hands it ([`Setup`]); the `shopfloor`
//! binary passes `shopfloor::standard_plugins`. A user's own binary passes its own, so its
//! plugins (and the scenario sections they read) reach every command:
//!
//! ```no_run
//! fn plugins() -> shopfloor_core::PluginSet {
//!     // shopfloor::standard_plugins().with(MyPlugin)
//!     shopfloor_core::PluginSet::new()
//! }
//! fn main() -> std::process::ExitCode {
//!     shopfloor_cli::main_entry(shopfloor_cli::Setup {
//!         plugins,
//!         policies: &shopfloor_eval::BuiltinPolicies, // or a resolver with your own specs
//!         recorder: None,
//!     })
//! }
//! ```
//!
//! `examples/custom_cli.rs` is such a binary, with the proximity sensor of
//! `examples/custom_sensor.rs` configured from the scenario file and the `beeline` policy of
//! `examples/custom_policy_eval.rs` evaluated, merged and replayed by name.

mod commands;
pub mod policies;
pub mod recording;
pub mod safety;

use std::process::ExitCode;

use clap::Parser;
use shopfloor_core::PluginSet;

use recording::RecorderFactory;

/// What the binary plugs into the command line.
#[derive(Clone, Copy)]
pub struct Setup {
    /// The plugins every command builds its worlds from (`shopfloor::standard_plugins`).
    pub plugins: fn() -> PluginSet,
    /// Turns the policy specs of experiment arms into policies, for `eval`, `merge` and
    /// `replay` (`shopfloor_eval::BuiltinPolicies`; a user's resolver adds its own specs and
    /// hands the rest to the built-in one), and says which fusion networks there are
    /// (`PolicyResolver::fusions`), for `train`, `experiment` and every `checkpoint:PATH`.
    pub policies: &'static dyn shopfloor_eval::PolicyResolver,
    /// Opens the recorder of `shopfloor replay --record/--spawn`; `None` in a build without one.
    pub recorder: Option<RecorderFactory>,
}

impl std::fmt::Debug for Setup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Setup")
            .field("plugins", &(self.plugins)().names())
            .field("recorder", &self.recorder.is_some())
            .finish_non_exhaustive()
    }
}

/// Marks an error as the user's input being wrong (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

impl From<shopfloor_eval::PolicyError> for BadInput {
    fn from(e: shopfloor_eval::PolicyError) -> Self {
        Self(e.to_string())
    }
}

/// shopfloor: simulate, train and evaluate autonomous mobile robots on an industrial floor.
#[derive(Debug, Parser)]
#[command(name = "shopfloor", version, about, long_about = None)]
pub struct Cli {
    /// Log level filter (also RUST_LOG), e.g. `info`, `debug`, `shopfloor_learn=debug`.
    #[arg(long, global = true, default_value = "warn")]
    pub log: String,
    #[command(subcommand)]
    command: commands::Command,
}

/// Whether an error is the user's input being wrong.
fn is_bad_input(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<BadInput>()
            || c.is::<shopfloor_core::scenario::ScenarioError>()
            || matches!(
                c.downcast_ref::<shopfloor_core::EnvError>(),
                Some(shopfloor_core::EnvError::Build(_) | shopfloor_core::EnvError::Reset(_))
            )
    })
}

fn init_logging(level: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// The error and its causes joined by `: `, leaving out a cause whose text the message
/// already holds (errors that write their source into their own message, as `thiserror`
/// messages with `{source}` do, would otherwise print it twice).
fn error_message(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
    }
    out
}

/// Runs the CLI with the process arguments.
pub fn main_entry(setup: Setup) -> ExitCode {
    main_with_args(setup, std::env::args_os())
}

/// Runs the CLI with `args` (the program's name first, as [`std::env::args_os`] gives them):
/// what [`main_entry`] does with the process's arguments, for a binary that runs several
/// commands or a test that runs one.
pub fn main_with_args<I, T>(setup: Setup, args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = e.exit_code();
            let _ = e.print();
            return ExitCode::from(code as u8);
        }
    };
    init_logging(&cli.log);
    match commands::dispatch(cli.command, &setup) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_message(&e));
            if is_bad_input(&e) {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

#[cfg(test)]
mod error_message_tests {
    use super::error_message;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read scenario: {source}")]
    struct Repeats {
        source: std::io::Error,
    }

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated_and_new_context_is_kept() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = anyhow::Error::new(Repeats { source: io }).context("x.ron");
        assert_eq!(
            error_message(&e),
            "x.ron: cannot read scenario: no such file"
        );
        let e = anyhow::anyhow!("inner cause").context("outer");
        assert_eq!(error_message(&e), "outer: inner cause");
    }
}
