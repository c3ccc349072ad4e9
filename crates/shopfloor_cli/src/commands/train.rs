//! `shopfloor train`: trains a fusion strategy with DQN or Double DQN on a scenario, writing a
//! run folder (checkpoint, CSV, learning curve, summary), optionally resuming one or exporting
//! the policy.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use shopfloor_core::Env;
use shopfloor_learn::CheckpointPolicy;
use shopfloor_learn::checkpoint::{self, CheckpointError, Progress};
use shopfloor_learn::config::{Algo, TrainConfig};
use shopfloor_learn::net::NetError;
use shopfloor_learn::train::{
    SelectedParams, TrainError, TrainOptions, TrainSummary, export_policy, spec_for,
};
use shopfloor_report::Table;

use crate::BadInput;
use crate::Setup;

/// Arguments of `shopfloor train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Scenario file or bundled name (factory, factory_people, corridor); default factory.
    pub scenario: Option<String>,
    /// Training config RON (every field optional; see docs/learning.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Fusion strategy: pure, late or interactive (overrides the config).
    #[arg(long)]
    pub fusion: Option<String>,
    /// Algorithm: ddqn or dqn (overrides the config).
    #[arg(long)]
    pub algo: Option<Algo>,
    /// Run seed (overrides the config).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Budget in environment steps (overrides the config; may grow on --resume).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Environments collecting in parallel (overrides the config).
    #[arg(long)]
    pub num_envs: Option<usize>,
    /// Threads stepping the environments (overrides the config).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run folder; default runs/SCENARIO-FUSION-ALGO-sSEED.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Also write the trained policy (online network only) to this .safetensors file (+ .json).
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Whether a training error is the user's input being wrong.
pub(crate) fn train_error_is_bad_input(e: &TrainError) -> bool {
    matches!(
        e,
        TrainError::RunFolder(_)
            | TrainError::Config(_)
            | TrainError::Checkpoint(
                CheckpointError::Missing { .. }
                    | CheckpointError::Corrupt { .. }
                    | CheckpointError::Mismatch { .. }
                    | CheckpointError::Net { .. }
            )
            | TrainError::Net(
                NetError::MissingImage { .. }
                    | NetError::MissingVector { .. }
                    | NetError::UnknownFusion { .. }
            )
            | TrainError::Replay(_)
    )
}

/// Runs the command.
pub fn run(args: TrainArgs, setup: &Setup) -> anyhow::Result<()> {
    // SAFETY: called at the start of the command, before this process starts other threads.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    let scenario = super::load_scenario(args.scenario.as_deref())?;
    let cfg = config_of(&args)?;
    let registry = setup.policies.fusions();
    if !registry.contains(&cfg.fusion) {
        return Err(BadInput(format!(
            "unknown fusion `{}`: expected one of {}",
            cfg.fusion,
            registry.names().join(", ")
        ))
        .into());
    }
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!(
            "{}-{}-{}-s{}",
            scenario.name,
            cfg.fusion,
            cfg.algo.label(),
            cfg.seed
        ))
    });
    let plugins = (setup.plugins)();
    let opts = TrainOptions {
        out_dir: out.clone(),
        resume: args.resume,
        progress: true,
        label: format!("{} {}", cfg.fusion, cfg.algo.label()),
        interrupt_at: None,
    };
    let summary = match shopfloor_learn::train(&scenario, &plugins, &cfg, &registry, &opts) {
        Ok(s) => s,
        Err(e) if train_error_is_bad_input(&e) => return Err(BadInput(e.to_string()).into()),
        Err(e) => return Err(anyhow::Error::new(e).context("training failed")),
    };
    if let Some(path) = &args.export {
        let env = plugins.build(scenario.clone())?;
        export(path, &out, &env, (&cfg, &registry), &summary)?;
    }

    let mut stdout = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut stdout, &summary)?;
        writeln!(stdout)?;
        return Ok(());
    }
    let t = summary_table(&summary, &cfg, &out, args.export.as_deref());
    writeln!(stdout, "{t}")?;
    Ok(())
}

/// The training config: the file (or the default) with the command line's overrides.
fn config_of(args: &TrainArgs) -> anyhow::Result<TrainConfig> {
    let mut cfg = match &args.config {
        Some(p) => TrainConfig::from_path(p).map_err(|e| BadInput(e.to_string()))?,
        None => TrainConfig::default(),
    };
    if let Some(f) = &args.fusion {
        cfg.fusion = f.clone();
    }
    if let Some(a) = args.algo {
        cfg.algo = a;
    }
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if let Some(s) = args.steps {
        cfg.total_steps = s;
    }
    if let Some(n) = args.num_envs {
        cfg.num_envs = n;
    }
    if let Some(n) = args.threads {
        cfg.threads = n;
    }
    Ok(cfg
        .validated("command line")
        .map_err(|e| BadInput(e.to_string()))?)
}

/// Writes the run's selected parameters (in `out`) to `path` as a policy checkpoint.
fn export(
    path: &Path,
    out: &Path,
    env: &Env,
    (cfg, fusions): (&TrainConfig, &shopfloor_learn::FusionRegistry),
    summary: &TrainSummary,
) -> anyhow::Result<()> {
    let (policy, progress) = match summary.selected {
        SelectedParams::Best => {
            let best = out.join(checkpoint::BEST_FILE);
            let policy = CheckpointPolicy::load_with(&best, fusions)
                .context("reading the best parameters")?;
            let progress = policy.meta().progress;
            (policy, progress)
        }
        SelectedParams::Last => (
            CheckpointPolicy::load_with(out.join(checkpoint::CHECKPOINT_FILE), fusions)
                .context("reading the final checkpoint")?,
            Progress {
                env_steps: summary.env_steps,
                updates: summary.updates,
                episodes: summary.episodes,
                eval_rows: 0,
            },
        ),
    };
    debug_assert_eq!(policy.net().spec(), &spec_for(env, cfg));
    export_policy(path, policy.net(), env, cfg, progress)
        .with_context(|| format!("exporting the policy to {}", path.display()))?;
    Ok(())
}

/// The summary as the table the command prints.
fn summary_table(
    summary: &TrainSummary,
    cfg: &TrainConfig,
    out: &Path,
    exported: Option<&Path>,
) -> Table {
    let mut t = Table::new(["metric", "value"]);
    t.row(["scenario", &summary.scenario])
        .row([
            "fusion / algorithm",
            &format!("{} / {}", summary.fusion, summary.algo),
        ])
        .row(["seed", &summary.seed.to_string()])
        .row(["environment steps", &summary.env_steps.to_string()])
        .row(["gradient updates", &summary.updates.to_string()])
        .row(["training episodes", &summary.episodes.to_string()])
        .row([
            "success rate during training",
            &format!("{:.1}%", summary.training_success_rate * 100.0),
        ])
        .row([
            "global reward average",
            &format!("{:.2}", summary.training_mean_reward),
        ]);
    if let Some(e) = &summary.final_eval {
        t.row([
            format!(
                "greedy success, {} episodes of seed {} (95% CI)",
                e.episodes, e.seed
            ),
            format!(
                "{:.1}% ({:.1}-{:.1}%)",
                e.success_rate * 100.0,
                e.success_ci.0 * 100.0,
                e.success_ci.1 * 100.0
            ),
        ])
        .row([
            "greedy mean reward".to_string(),
            format!("{:.2}", e.mean_reward),
        ]);
    }
    if let Some(b) = &summary.best {
        t.row([
            "selected parameters".to_string(),
            format!(
                "{} (best validation: {:.0}% success at {} steps, seed {})",
                match summary.selected {
                    SelectedParams::Best => "best",
                    SelectedParams::Last => "last",
                },
                b.success_rate * 100.0,
                b.env_steps,
                cfg.eval.validation_seed
            ),
        ]);
    }
    if let Some(e) = &summary.final_eval_last {
        t.row([
            "greedy success of the last parameters".to_string(),
            format!("{:.1}%", e.success_rate * 100.0),
        ]);
    }
    t.row([
        "wall time (this invocation)",
        &format!(
            "{:.0} s ({:.0} steps/s)",
            summary.wall_seconds, summary.steps_per_second
        ),
    ])
    .row(["run folder", &out.display().to_string()]);
    if let Some(p) = exported {
        t.row(["exported policy", &p.display().to_string()]);
    }
    t
}
