//! The setup phase: checks the config and the run folder, builds the environments, the agent
//! and the replay buffer, and either starts fresh episodes or restores the checkpoint
//! ([`super::resume`]). Everything it draws comes from streams derived from the run's seed.

use shopfloor_core::rng::{SimRng, derive_rng};
use shopfloor_core::scenario::Scenario;
use shopfloor_core::{Env, PluginSet};

use super::context::{RunPaths, TrainContext};
use super::error::{TrainError, io_at};
use super::options::TrainOptions;
use super::resume;
use super::slot::Slot;
use super::state::{Counters, RunLogs, TrainerState};
use crate::agent::{Agent, AgentOptions};
use crate::checkpoint::{self, Checkpoint, CheckpointError, CheckpointKind, ObservationMeta};
use crate::config::TrainConfig;
use crate::metrics::{CsvLog, EpisodeRow, EvalRow};
use crate::net::{FusionRegistry, NetSpec};
use crate::replay::ReplayBuffer;

/// The network spec for an environment and config.
pub fn spec_for(env: &Env, cfg: &TrainConfig) -> NetSpec {
    let obs = ObservationMeta::of_env(env);
    NetSpec {
        fusion: cfg.fusion.clone(),
        image: obs.image_shape,
        vector_len: obs.vector_names.len(),
        actions: env.scenario().actions.len(),
        layers: cfg.network,
    }
}

/// Opens the run in `opts.out_dir`: a fresh one, or the checkpoint's on `opts.resume`.
pub(super) fn open<'a>(
    scenario: &'a Scenario,
    plugins: &'a PluginSet,
    cfg: &'a TrainConfig,
    registry: &'a FusionRegistry,
    opts: &'a TrainOptions,
) -> Result<(TrainContext<'a>, TrainerState, RunLogs), TrainError> {
    let out = opts.out_dir.as_path();
    std::fs::create_dir_all(out).map_err(io_at(out))?;
    let paths = RunPaths::in_folder(out);
    check_config(cfg)?;
    // Temp files of a killed run's atomic writes (checkpoint, replay file, plots).
    shopfloor_core::io::remove_stale_temps(out).map_err(io_at(out))?;
    let resumed = if opts.resume && paths.checkpoint.exists() {
        Some(read_resumable(&paths.checkpoint, scenario, cfg)?)
    } else if opts.resume {
        // Killed before its first checkpoint: nothing to continue, so the run starts over.
        tracing::warn!(
            "{}: no checkpoint yet, starting the run from the beginning",
            out.display()
        );
        None
    } else {
        if paths.checkpoint.exists() {
            return Err(TrainError::RunFolder(format!(
                "{} already holds a run (checkpoint.safetensors): pass --resume to continue it, or choose another --out",
                out.display()
            )));
        }
        None
    };

    let mut envs = Vec::with_capacity(cfg.num_envs);
    for _ in 0..cfg.num_envs {
        envs.push(plugins.build(scenario.clone())?);
    }
    let spec = spec_for(&envs[0], cfg);
    if spec.actions > 256 {
        return Err(TrainError::Config(format!(
            "{} actions: at most 256 are supported",
            spec.actions
        )));
    }
    let obs_meta = ObservationMeta::of_env(&envs[0]);
    let agent = Agent::new(registry, &spec, cfg, AgentOptions::default())?;
    let encoder = agent.online().encoder().cloned();
    let image_bytes = encoder.as_ref().map_or(0, |e| e.encoded_len());
    let replay = ReplayBuffer::new(cfg.replay_capacity, image_bytes, spec.vector_len)
        .with_returns(cfg.n_step, cfg.gamma as f32);
    let explore: SimRng = derive_rng(cfg.seed, 0, "learn.explore");
    let replay_rng: SimRng = derive_rng(cfg.seed, 0, "learn.replay");
    let pool = thread_pool(cfg)?;
    let slots: Vec<Slot> = envs.into_iter().map(Slot::new).collect();
    let best = resumed
        .as_ref()
        .and_then(|ck| ck.meta.training.as_ref())
        .and_then(|t| t.best);
    if resumed.is_none() && paths.best.exists() {
        // Left by a run interrupted before its first checkpoint: this run starts over.
        std::fs::remove_file(&paths.best).map_err(io_at(&paths.best))?;
    }
    let mut ctx = TrainContext {
        scenario,
        plugins,
        cfg,
        registry,
        opts,
        paths,
        spec,
        obs_meta,
        encoder,
        pool,
        resumed_from: None,
        steps_at_start: 0,
    };
    let mut state = TrainerState {
        agent,
        replay,
        explore,
        replay_rng,
        counters: Counters::fresh(cfg),
        slots,
        best,
    };
    let logs = match &resumed {
        Some(ck) => resume::restore(&ctx, &mut state, ck)?,
        None => start_fresh(&ctx, &mut state)?,
    };
    ctx.resumed_from = resumed.map(|ck| ck.meta.progress.env_steps);
    ctx.steps_at_start = state.counters.env_steps;
    Ok((ctx, state, logs))
}

fn check_config(cfg: &TrainConfig) -> Result<(), TrainError> {
    let issues = cfg.issues();
    if issues.is_empty() {
        Ok(())
    } else {
        Err(TrainError::Config(format!(
            "invalid training config: {}",
            issues.join("; ")
        )))
    }
}

/// The checkpoint at `path`, if it is a training checkpoint of this scenario and config.
fn read_resumable(
    path: &std::path::Path,
    scenario: &Scenario,
    cfg: &TrainConfig,
) -> Result<Checkpoint, TrainError> {
    let ck = checkpoint::read(path)?;
    if ck.meta.kind != CheckpointKind::Training || ck.meta.training.is_none() {
        return Err(TrainError::RunFolder(format!(
            "{}: a policy checkpoint cannot be resumed (it has no training state)",
            path.display()
        )));
    }
    if ck.meta.scenario.hash != scenario.content_hash() {
        return Err(CheckpointError::Mismatch {
            path: path.to_path_buf(),
            reason: format!(
                "the run was trained on scenario `{}` ({}), not on `{}` ({})",
                ck.meta.scenario.name,
                ck.meta.scenario.hash,
                scenario.name,
                scenario.content_hash()
            ),
        }
        .into());
    }
    let diffs = config_differences(&ck.meta.config, cfg);
    if !diffs.is_empty() {
        return Err(CheckpointError::Mismatch {
            path: path.to_path_buf(),
            reason: format!(
                "the training config differs from the run's (only total_steps may change on resume): {}",
                diffs.join("; ")
            ),
        }
        .into());
    }
    Ok(ck)
}

/// Compares the configs of a resumed run, ignoring `total_steps` (which may grow).
fn config_differences(saved: &TrainConfig, given: &TrainConfig) -> Vec<String> {
    let a = serde_json::to_value(TrainConfig {
        total_steps: 0,
        ..saved.clone()
    })
    .expect("configs serialise");
    let b = serde_json::to_value(TrainConfig {
        total_steps: 0,
        ..given.clone()
    })
    .expect("configs serialise");
    let (serde_json::Value::Object(a), serde_json::Value::Object(b)) = (a, b) else {
        return vec!["config".into()];
    };
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, v)| {
            format!(
                "{k}: saved {v}, given {}",
                b.get(k).cloned().unwrap_or_default()
            )
        })
        .collect()
}

fn thread_pool(cfg: &TrainConfig) -> Result<Option<rayon::ThreadPool>, TrainError> {
    if cfg.threads <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .thread_name(|i| format!("shopfloor-env-{i}"))
        .build()
        .map(Some)
        .map_err(|e| TrainError::Config(format!("cannot start {} threads: {e}", cfg.threads)))
}

/// Resets every environment into a new episode, in order, and creates the CSV logs.
fn start_fresh(ctx: &TrainContext, state: &mut TrainerState) -> Result<RunLogs, TrainError> {
    let c = &mut state.counters;
    for slot in &mut state.slots {
        slot.pending_reset = Some(c.next_episode);
        slot.reset(ctx.cfg.seed, ctx.encoder.as_ref());
        slot.start_episode(c.next_episode);
        c.next_episode += 1;
        slot.obs_id = state.replay.push_obs(&slot.enc, &slot.vec);
    }
    let paths = &ctx.paths;
    Ok(RunLogs {
        episodes: CsvLog::<EpisodeRow>::create(&paths.episodes).map_err(io_at(&paths.episodes))?,
        eval: CsvLog::<EvalRow>::create(&paths.eval).map_err(io_at(&paths.eval))?,
        history: Vec::new(),
    })
}
