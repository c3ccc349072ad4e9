//! The training loop over the Env API: epsilon-greedy collection from one or more environments
//! (stepped in parallel, actions from one batched forward pass), uniform replay, updates every
//! `train_freq` steps, periodic greedy evaluation on a validation seed that keeps the best
//! parameters (`best.safetensors`), checkpoints, a greedy test evaluation on another seed after
//! training, per-episode CSV, a learning-curve PNG and a progress bar.
//!
//! One iteration: (1) every environment draws `u` from the exploration stream and, if `u < ε`,
//! a random action from it, in environment order; (2) the others get their greedy action from
//! one batched forward; (3) the environments step in parallel; (4) in environment order, the
//! transitions enter the replay buffer and finished episodes are logged and handed the next
//! episode index; (5) finished environments reset (in parallel); (6) due update rounds run,
//! sampling from the replay stream; (7) validation (keeping the parameters if they are the best
//! so far) and checkpoint if due. Every random draw
//! comes from a stream derived from the run's seed, and nothing depends on which thread
//! finished first, so a run is a function of its seed and config.
//!
//! Resuming reloads the newest checkpoint: weights, Adam, RNG positions, counters, the replay
//! buffer, and each environment's unfinished episode, rebuilt by replaying its recorded actions
//! from the episode's seed. The CSV files are cut back to the checkpoint's row counts. The
//! resumed run then continues exactly as the uninterrupted one would have (tested), losing at
//! most the work since that checkpoint.

use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::RngExt;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use shopfloor_core::rng::{SimRng, derive_rng};
use shopfloor_core::scenario::Scenario;
use shopfloor_core::{Env, EnvError, PluginSet};

use crate::agent::{Agent, AgentOptions};
use crate::checkpoint::{
    self, BestEval, CheckpointError, CheckpointKind, CheckpointMeta, ObservationMeta, Progress,
    ReplayFile, ScenarioMeta, SlotState, TrainingState,
};
use crate::config::TrainConfig;
use crate::encode::ImageEncoder;
use crate::evaluate::{EvalError, EvalSummary, for_each_mut, greedy_evaluate};
use crate::metrics::{CsvLog, EpisodeRow, EvalRow};
use crate::net::{FusionRegistry, NetError, NetSpec, QNet};
use crate::policy::CheckpointPolicy;
use crate::replay::{ReplayBuffer, ReplayError};
use crate::rng_state::RngState;

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Building or stepping an environment failed.
    #[error("environment: {0}")]
    Env(#[from] EnvError),
    /// The network could not be built or run.
    #[error("{0}")]
    Net(#[from] NetError),
    /// A checkpoint could not be read or written.
    #[error("{0}")]
    Checkpoint(#[from] CheckpointError),
    /// The replay file is bad.
    #[error("{0}")]
    Replay(#[from] ReplayError),
    /// Evaluation failed.
    #[error("evaluation: {0}")]
    Eval(#[from] EvalError),
    /// A file of the run folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The run folder cannot be used as asked.
    #[error("{0}")]
    RunFolder(String),
    /// The configuration cannot be used with this environment.
    #[error("{0}")]
    Config(String),
}

/// Where and how to run.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// The run folder (checkpoint, CSV files, plots, summary).
    pub out_dir: PathBuf,
    /// Continue the run in `out_dir` from its checkpoint.
    pub resume: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Label of the progress bar and plot.
    pub label: String,
    /// Stop once this many environment steps are done, without a final checkpoint, as if the
    /// process had been killed (for testing resume).
    pub interrupt_at: Option<u64>,
}

impl TrainOptions {
    /// Options for a fresh run in `out_dir`, without a progress bar.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        Self {
            out_dir: out_dir.into(),
            resume: false,
            progress: false,
            label: String::new(),
            interrupt_at: None,
        }
    }
}

/// The result of a training run (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    /// Scenario name.
    pub scenario: String,
    /// Fusion strategy.
    pub fusion: String,
    /// `ddqn` or `dqn`.
    pub algo: String,
    /// Run seed.
    pub seed: u64,
    /// Environment steps done.
    pub env_steps: u64,
    /// Gradient updates done.
    pub updates: u64,
    /// Finished training episodes.
    pub episodes: u64,
    /// Successful episodes / episodes, during training (paper Table 2's "success rate").
    pub training_success_rate: f64,
    /// Mean episode reward during training (paper Table 2's "global reward average").
    pub training_mean_reward: f64,
    /// Greedy evaluation after training on the held-out test seed, of the parameters in
    /// `selected`.
    pub final_eval: Option<EvalSummary>,
    /// Which parameters the run's result is: the last ones, or the best periodic evaluation's
    /// (`eval.keep_best`, in `best.safetensors`).
    #[serde(default)]
    pub selected: SelectedParams,
    /// The periodic (validation) evaluation the best parameters come from.
    #[serde(default)]
    pub best: Option<BestEval>,
    /// The test-seed evaluation of the last parameters, when the best ones were selected and
    /// differ from them (for comparison only: the selection never looks at it).
    #[serde(default)]
    pub final_eval_last: Option<EvalSummary>,
    /// Wall-clock seconds of this invocation (not of resumed parts before it).
    pub wall_seconds: f64,
    /// Environment steps per wall-clock second in this invocation.
    pub steps_per_second: f64,
    /// Whether the run stopped at `interrupt_at` instead of finishing.
    pub interrupted: bool,
    /// Environment steps of the checkpoint it resumed from.
    pub resumed_from: Option<u64>,
    /// Rewards of every training episode, in order (for plots).
    #[serde(skip)]
    pub episode_rewards: Vec<f64>,
}

/// Which parameters of a run are its result.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectedParams {
    /// The parameters at the end of training (`checkpoint.safetensors`).
    #[default]
    Last,
    /// The parameters of the best periodic evaluation (`best.safetensors`).
    Best,
}

/// One collecting environment.
struct Slot {
    env: Env,
    episode: u64,
    obs_id: u64,
    enc: Vec<u8>,
    vec: Vec<f32>,
    next_enc: Vec<u8>,
    next_vec: Vec<f32>,
    action: usize,
    reward: f64,
    terminated: bool,
    done: bool,
    error: Option<EnvError>,
    pending_reset: Option<u64>,
    ep_reward: f64,
    loss_sum: f64,
    loss_n: u64,
    actions: Vec<u8>,
}

fn capture(env: &Env, encoder: Option<&ImageEncoder>, enc: &mut Vec<u8>, vec: &mut Vec<f32>) {
    let obs = env.observation();
    if let Some(e) = encoder {
        enc.resize(e.encoded_len(), 0);
        e.encode(&obs.image, enc);
    }
    vec.clear();
    vec.extend_from_slice(&obs.vector);
}

impl Slot {
    fn new(env: Env) -> Self {
        Self {
            env,
            episode: 0,
            obs_id: 0,
            enc: Vec::new(),
            vec: Vec::new(),
            next_enc: Vec::new(),
            next_vec: Vec::new(),
            action: 0,
            reward: 0.0,
            terminated: false,
            done: false,
            error: None,
            pending_reset: None,
            ep_reward: 0.0,
            loss_sum: 0.0,
            loss_n: 0,
            actions: Vec::new(),
        }
    }

    fn step(&mut self, encoder: Option<&ImageEncoder>) {
        match self.env.step(self.action) {
            Ok(s) => {
                self.reward = s.reward;
                self.terminated = s.terminated;
                self.done = s.terminated || s.truncated;
                capture(&self.env, encoder, &mut self.next_enc, &mut self.next_vec);
            }
            Err(e) => self.error = Some(e),
        }
    }

    fn reset(&mut self, seed: u64, encoder: Option<&ImageEncoder>) {
        if let Some(ep) = self.pending_reset {
            self.env.reset_episode(seed, ep);
            capture(&self.env, encoder, &mut self.enc, &mut self.vec);
        }
    }

    fn start_episode(&mut self, episode: u64) {
        self.episode = episode;
        self.ep_reward = 0.0;
        self.loss_sum = 0.0;
        self.loss_n = 0;
        self.actions.clear();
        self.pending_reset = None;
    }

    fn state(&self) -> SlotState {
        SlotState {
            episode: self.episode,
            obs_id: self.obs_id,
            actions: self.actions.clone(),
            reward: self.ep_reward,
            loss_sum: self.loss_sum,
            loss_n: self.loss_n,
        }
    }
}

/// A writer or reader that hashes what passes through.
struct Hashing<T> {
    inner: T,
    hasher: Sha256,
    bytes: u64,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<R: Read> Read for Hashing<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
}

fn write_replay(dir: &Path, name: &str, replay: &ReplayBuffer) -> Result<ReplayFile, TrainError> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let io = |source| TrainError::Io {
        path: path.clone(),
        source,
    };
    let file = std::fs::File::create(&tmp).map_err(io)?;
    let mut w = Hashing {
        inner: BufWriter::with_capacity(1 << 20, file),
        hasher: Sha256::new(),
        bytes: 0,
    };
    replay.write_to(&mut w).map_err(io)?;
    w.flush().map_err(io)?;
    let Hashing {
        inner,
        hasher,
        bytes,
    } = w;
    let file = inner.into_inner().map_err(|e| io(e.into_error()))?;
    file.sync_all().map_err(io)?;
    std::fs::rename(&tmp, &path).map_err(io)?;
    Ok(ReplayFile {
        file: name.to_string(),
        sha256: hex::encode(hasher.finalize()),
        bytes,
    })
}

fn read_replay(
    dir: &Path,
    r: &ReplayFile,
    cfg: &TrainConfig,
    image_bytes: usize,
    vector_len: usize,
) -> Result<ReplayBuffer, TrainError> {
    let path = dir.join(&r.file);
    let file = std::fs::File::open(&path).map_err(|source| TrainError::Io {
        path: path.clone(),
        source,
    })?;
    let mut rd = Hashing {
        inner: BufReader::with_capacity(1 << 20, file),
        hasher: Sha256::new(),
        bytes: 0,
    };
    let buf = ReplayBuffer::read_from(&mut rd, cfg.replay_capacity, image_bytes, vector_len)?;
    if hex::encode(rd.hasher.finalize()) != r.sha256 || rd.bytes != r.bytes {
        return Err(ReplayError::Format(format!(
            "{} does not match the checkpoint's hash (corrupt or from another checkpoint)",
            path.display()
        ))
        .into());
    }
    Ok(buf)
}

fn tensors_of(agent: &Agent) -> Result<Vec<(String, Vec<usize>, Vec<f32>)>, NetError> {
    let mut out = Vec::new();
    for (prefix, net) in [("online.", agent.online()), ("target.", agent.target())] {
        for (name, var) in net.params().iter() {
            out.push((
                format!("{prefix}{name}"),
                var.dims().to_vec(),
                var.as_tensor().flatten_all()?.to_vec1::<f32>()?,
            ));
        }
    }
    if let Some((_, moments)) = agent.optimizer_state() {
        for ((name, var), (m, v)) in agent.online().params().iter().zip(moments) {
            out.push((format!("adam.m.{name}"), var.dims().to_vec(), m.clone()));
            out.push((format!("adam.v.{name}"), var.dims().to_vec(), v.clone()));
        }
    }
    Ok(out)
}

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

/// A policy checkpoint (only the online network) of a network trained on `env`'s observation.
pub fn export_policy(
    path: &Path,
    net: &QNet,
    env: &Env,
    config: &TrainConfig,
    progress: Progress,
) -> Result<(), TrainError> {
    let meta = CheckpointMeta {
        format: checkpoint::FORMAT.into(),
        format_version: checkpoint::FORMAT_VERSION,
        shopfloor_version: shopfloor_core::VERSION.into(),
        kind: CheckpointKind::Policy,
        network: net.spec().clone(),
        observation: ObservationMeta::of_env(env),
        scenario: ScenarioMeta {
            name: env.scenario().name.clone(),
            hash: env.scenario().content_hash(),
        },
        config: config.clone(),
        progress,
        training: None,
    };
    let mut tensors = Vec::new();
    for (name, var) in net.params().iter() {
        tensors.push((
            format!("online.{name}"),
            var.dims().to_vec(),
            var.as_tensor()
                .flatten_all()
                .map_err(NetError::from)?
                .to_vec1::<f32>()
                .map_err(NetError::from)?,
        ));
    }
    checkpoint::write(path, &meta, &tensors)?;
    Ok(())
}

struct Counters {
    env_steps: u64,
    next_train_at: u64,
    next_eval_at: u64,
    next_checkpoint_at: u64,
    next_episode: u64,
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

/// Trains `cfg.fusion` on `scenario` with environments built by `plugins`, writing the run
/// folder `opts.out_dir`: `checkpoint.safetensors` + `checkpoint.json`, `replay-*.bin`,
/// `episodes.csv`, `eval.csv`, `learning_curve.png`, `summary.json`.
pub fn train(
    scenario: &Scenario,
    plugins: &PluginSet,
    cfg: &TrainConfig,
    registry: &FusionRegistry,
    opts: &TrainOptions,
) -> Result<TrainSummary, TrainError> {
    let started = Instant::now();
    let out = opts.out_dir.as_path();
    let io_at = |p: &Path| {
        let p = p.to_path_buf();
        move |source| TrainError::Io { path: p, source }
    };
    std::fs::create_dir_all(out).map_err(io_at(out))?;
    let ckpt_path = out.join(checkpoint::CHECKPOINT_FILE);

    let issues = cfg.issues();
    if !issues.is_empty() {
        return Err(TrainError::Config(format!(
            "invalid training config: {}",
            issues.join("; ")
        )));
    }
    let resumed = if opts.resume {
        let ck = checkpoint::read(&ckpt_path)?;
        if ck.meta.kind != CheckpointKind::Training || ck.meta.training.is_none() {
            return Err(TrainError::RunFolder(format!(
                "{}: a policy checkpoint cannot be resumed (it has no training state)",
                ckpt_path.display()
            )));
        }
        if ck.meta.scenario.hash != scenario.content_hash() {
            return Err(CheckpointError::Mismatch {
                path: ckpt_path.clone(),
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
                path: ckpt_path.clone(),
                reason: format!(
                    "the training config differs from the run's (only total_steps may change on resume): {}",
                    diffs.join("; ")
                ),
            }
            .into());
        }
        Some(ck)
    } else {
        if ckpt_path.exists() {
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
    let mut agent = Agent::new(registry, &spec, cfg, AgentOptions::default())?;
    let encoder = agent.online().encoder().cloned();
    let image_bytes = encoder.as_ref().map_or(0, |e| e.encoded_len());
    let mut replay = ReplayBuffer::new(cfg.replay_capacity, image_bytes, spec.vector_len);
    let mut explore: SimRng = derive_rng(cfg.seed, 0, "learn.explore");
    let mut replay_rng: SimRng = derive_rng(cfg.seed, 0, "learn.replay");
    let pool = if cfg.threads > 1 {
        Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(cfg.threads)
                .thread_name(|i| format!("shopfloor-env-{i}"))
                .build()
                .map_err(|e| {
                    TrainError::Config(format!("cannot start {} threads: {e}", cfg.threads))
                })?,
        )
    } else {
        None
    };
    let mut slots: Vec<Slot> = envs.into_iter().map(Slot::new).collect();
    let episodes_path = out.join("episodes.csv");
    let eval_path = out.join("eval.csv");
    let mut history: Vec<(f64, bool)> = Vec::new();
    let mut c = Counters {
        env_steps: 0,
        next_train_at: cfg.learning_starts.max(cfg.train_freq),
        next_eval_at: cfg.eval.every_steps,
        next_checkpoint_at: cfg.checkpoint_every,
        next_episode: 0,
    };
    let best_path = out.join(checkpoint::BEST_FILE);
    let mut best: Option<BestEval> = resumed
        .as_ref()
        .and_then(|ck| ck.meta.training.as_ref())
        .and_then(|t| t.best);
    if resumed.is_none() && best_path.exists() {
        // Left by a run interrupted before its first checkpoint: this run starts over.
        std::fs::remove_file(&best_path).map_err(io_at(&best_path))?;
    }
    let (mut episodes_log, mut eval_log, resumed_from) = match &resumed {
        Some(ck) => {
            let st = ck.meta.training.as_ref().expect("checked above");
            if ck.meta.network != spec {
                return Err(CheckpointError::Mismatch {
                    path: ckpt_path.clone(),
                    reason: format!(
                        "the saved network {:?} differs from this environment's {:?}",
                        ck.meta.network, spec
                    ),
                }
                .into());
            }
            if let Some(reason) = ck.meta.observation.incompatibility(&obs_meta) {
                return Err(CheckpointError::Mismatch {
                    path: ckpt_path.clone(),
                    reason,
                }
                .into());
            }
            if st.slots.len() != slots.len() {
                return Err(TrainError::RunFolder(
                    "saved environment count differs".into(),
                ));
            }
            let corrupt = |reason: String| CheckpointError::Corrupt {
                path: ckpt_path.clone(),
                reason,
            };
            agent
                .online()
                .params()
                .load_from("online.", |n| ck.tensor(n))
                .map_err(corrupt)?;
            agent
                .target()
                .params()
                .load_from("target.", |n| ck.tensor(n))
                .map_err(corrupt)?;
            let mut moments = Vec::new();
            for (name, _) in agent.online().params().iter() {
                let get = |k: String| {
                    ck.tensors
                        .get(&k)
                        .map(|(_, d)| d.clone())
                        .ok_or_else(|| corrupt(format!("tensor `{k}` is missing")))
                };
                moments.push((
                    get(format!("adam.m.{name}"))?,
                    get(format!("adam.v.{name}"))?,
                ));
            }
            agent.restore_optimizer(ck.meta.progress.updates, st.adam_step, moments)?;
            explore = st.rng_explore.restore().map_err(corrupt)?;
            replay_rng = st.rng_replay.restore().map_err(corrupt)?;
            let restored_replay = match &st.replay {
                Some(r) => {
                    replay = read_replay(out, r, cfg, image_bytes, spec.vector_len)?;
                    true
                }
                None => false,
            };
            c = Counters {
                env_steps: ck.meta.progress.env_steps,
                next_train_at: st.next_train_at,
                next_eval_at: st.next_eval_at,
                next_checkpoint_at: st.next_checkpoint_at,
                next_episode: st.next_episode,
            };
            for (slot, s) in slots.iter_mut().zip(&st.slots) {
                slot.start_episode(s.episode);
                slot.env.reset_episode(cfg.seed, s.episode);
                for &a in &s.actions {
                    let step = slot.env.step(a as usize)?;
                    if step.terminated || step.truncated {
                        return Err(TrainError::RunFolder(format!(
                            "resuming: episode {} of seed {} ended early while replaying its saved actions \
                             (scenario, plugins or code changed since the checkpoint?)",
                            s.episode, cfg.seed
                        )));
                    }
                }
                capture(&slot.env, encoder.as_ref(), &mut slot.enc, &mut slot.vec);
                slot.actions = s.actions.clone();
                slot.ep_reward = s.reward;
                slot.loss_sum = s.loss_sum;
                slot.loss_n = s.loss_n;
                if restored_replay {
                    let same = replay.obs(s.obs_id).is_some_and(|(img, v)| {
                        img == slot.enc.as_slice() && v == slot.vec.as_slice()
                    });
                    if !same {
                        return Err(TrainError::RunFolder(format!(
                            "resuming: replaying episode {} does not reproduce the saved observation \
                             (scenario, plugins or code changed since the checkpoint?)",
                            s.episode
                        )));
                    }
                    slot.obs_id = s.obs_id;
                } else {
                    slot.obs_id = replay.push_obs(&slot.enc, &slot.vec);
                }
            }
            let (episodes_log, rows) =
                CsvLog::<EpisodeRow>::resume(&episodes_path, ck.meta.progress.episodes)
                    .map_err(io_at(&episodes_path))?;
            history = rows.iter().map(|r| (r.reward, r.success)).collect();
            let (eval_log, _) = CsvLog::<EvalRow>::resume(&eval_path, ck.meta.progress.eval_rows)
                .map_err(io_at(&eval_path))?;
            (episodes_log, eval_log, Some(ck.meta.progress.env_steps))
        }
        None => {
            for slot in &mut slots {
                slot.pending_reset = Some(c.next_episode);
                slot.reset(cfg.seed, encoder.as_ref());
                slot.start_episode(c.next_episode);
                c.next_episode += 1;
                slot.obs_id = replay.push_obs(&slot.enc, &slot.vec);
            }
            (
                CsvLog::<EpisodeRow>::create(&episodes_path).map_err(io_at(&episodes_path))?,
                CsvLog::<EvalRow>::create(&eval_path).map_err(io_at(&eval_path))?,
                None,
            )
        }
    };
    drop(resumed);

    let pb = if opts.progress {
        shopfloor_report::progress::bar(cfg.total_steps, "steps")
    } else {
        indicatif::ProgressBar::hidden()
    };
    if !opts.label.is_empty() {
        pb.set_prefix(opts.label.clone());
    }
    pb.set_position(c.env_steps.min(cfg.total_steps));
    let steps_at_start = c.env_steps;
    let mut eval_envs: Vec<Env> = Vec::new();
    let n_actions = spec.actions;
    let mut interrupted = false;

    let write_ckpt = |agent: &Agent,
                      replay: &ReplayBuffer,
                      slots: &[Slot],
                      c: &Counters,
                      explore: &SimRng,
                      replay_rng: &SimRng,
                      episodes: u64,
                      eval_rows: u64,
                      best: Option<BestEval>,
                      history: &[(f64, bool)]|
     -> Result<(), TrainError> {
        let replay_file = if cfg.save_replay {
            Some(write_replay(
                out,
                &format!("replay-{}.bin", c.env_steps),
                replay,
            )?)
        } else {
            None
        };
        let meta = CheckpointMeta {
            format: checkpoint::FORMAT.into(),
            format_version: checkpoint::FORMAT_VERSION,
            shopfloor_version: shopfloor_core::VERSION.into(),
            kind: CheckpointKind::Training,
            network: spec.clone(),
            observation: obs_meta.clone(),
            scenario: ScenarioMeta {
                name: scenario.name.clone(),
                hash: scenario.content_hash(),
            },
            config: cfg.clone(),
            progress: Progress {
                env_steps: c.env_steps,
                updates: agent.updates(),
                episodes,
                eval_rows,
            },
            training: Some(TrainingState {
                rng_explore: RngState::capture(explore),
                rng_replay: RngState::capture(replay_rng),
                next_train_at: c.next_train_at,
                next_eval_at: c.next_eval_at,
                next_checkpoint_at: c.next_checkpoint_at,
                next_episode: c.next_episode,
                adam_step: agent.optimizer_state().map_or(0, |(s, _)| s),
                slots: slots.iter().map(Slot::state).collect(),
                replay: replay_file.clone(),
                best,
            }),
        };
        checkpoint::write(&ckpt_path, &meta, &tensors_of(agent)?)?;
        // The new checkpoint is committed: older replay files are no longer referenced.
        if let Ok(rd) = std::fs::read_dir(out) {
            for e in rd.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                let keep = replay_file.as_ref().is_some_and(|r| r.file == name);
                if name.starts_with("replay-") && name.ends_with(".bin") && !keep {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        plot_curve(out, &opts.label, cfg, history);
        Ok(())
    };

    while c.env_steps < cfg.total_steps {
        if opts.interrupt_at.is_some_and(|s| c.env_steps >= s) {
            interrupted = true;
            break;
        }
        // (1) and (2): exploration draws in environment order, then one batched forward.
        let eps = cfg.exploration.epsilon(c.env_steps);
        let mut greedy = Vec::new();
        for (i, s) in slots.iter_mut().enumerate() {
            let u: f64 = explore.random();
            if u < eps {
                s.action = explore.random_range(0..n_actions);
            } else {
                greedy.push(i);
            }
        }
        if !greedy.is_empty() {
            let images: Vec<Vec<f32>> = match &encoder {
                Some(e) => greedy
                    .iter()
                    .map(|&i| {
                        let mut v = Vec::with_capacity(e.encoded_len());
                        e.decode_into(&slots[i].enc, &mut v);
                        v
                    })
                    .collect(),
                None => Vec::new(),
            };
            let input = patches_input(
                agent.online(),
                &images,
                greedy.iter().map(|&i| slots[i].vec.as_slice()),
            )?;
            for (&i, a) in greedy.iter().zip(agent.greedy(&input)?) {
                slots[i].action = a;
            }
        }
        // (3) step in parallel.
        let enc_ref = encoder.as_ref();
        for_each_mut(pool.as_ref(), &mut slots, |s| s.step(enc_ref));
        // (4) bookkeeping in environment order.
        let mut any_done = false;
        for s in &mut slots {
            if let Some(e) = s.error.take() {
                return Err(e.into());
            }
            let s2 = replay.push_obs(&s.next_enc, &s.next_vec);
            replay.push(s.obs_id, s.action, s.reward as f32, s.terminated, s2);
            s.obs_id = s2;
            std::mem::swap(&mut s.enc, &mut s.next_enc);
            std::mem::swap(&mut s.vec, &mut s.next_vec);
            s.ep_reward += s.reward;
            s.actions.push(s.action as u8);
            c.env_steps += 1;
            if s.done {
                let info = s.env.info();
                let outcome = info
                    .outcome
                    .unwrap_or(shopfloor_core::mission::Outcome::TimeLimit);
                let row = EpisodeRow {
                    episode: episodes_log.rows(),
                    env_steps: c.env_steps,
                    seed_episode: s.episode,
                    reward: info.episode_reward,
                    steps: info.step,
                    success: outcome == shopfloor_core::mission::Outcome::Success,
                    gates_passed: info.gates_passed,
                    outcome: outcome.label(),
                    epsilon: cfg.exploration.epsilon(c.env_steps),
                    mean_loss: (s.loss_n > 0).then(|| s.loss_sum / s.loss_n as f64),
                };
                history.push((row.reward, row.success));
                episodes_log.append(&row).map_err(io_at(&episodes_path))?;
                s.pending_reset = Some(c.next_episode);
                c.next_episode += 1;
                any_done = true;
            }
        }
        // (5) resets in parallel, then their observations enter the buffer in order.
        if any_done {
            let seed = cfg.seed;
            for_each_mut(pool.as_ref(), &mut slots, |s| s.reset(seed, enc_ref));
            for s in &mut slots {
                if let Some(ep) = s.pending_reset {
                    s.start_episode(ep);
                    s.obs_id = replay.push_obs(&s.enc, &s.vec);
                }
            }
        }
        // (6) update rounds.
        while c.env_steps >= c.next_train_at {
            if replay.len() >= cfg.batch_size {
                for _ in 0..cfg.gradient_steps {
                    let batch = replay
                        .sample(&mut replay_rng, cfg.batch_size, encoder.as_ref())
                        .map_err(NetError::from)?;
                    let loss = agent.update(&batch)? as f64;
                    for s in &mut slots {
                        s.loss_sum += loss;
                        s.loss_n += 1;
                    }
                }
            }
            c.next_train_at += cfg.train_freq;
        }
        // (7) evaluation, then checkpoint (so the checkpoint counts the evaluation's row).
        if cfg.eval.every_steps > 0 && c.env_steps >= c.next_eval_at {
            let summary = run_eval(
                agent.online(),
                plugins,
                scenario,
                cfg,
                &mut eval_envs,
                pool.as_ref(),
                cfg.eval.validation_seed,
                cfg.eval.episodes,
            )?;
            eval_log
                .append(&EvalRow {
                    env_steps: c.env_steps,
                    updates: agent.updates(),
                    episodes: summary.episodes,
                    success_rate: summary.success_rate,
                    mean_reward: summary.mean_reward,
                    mean_gates: summary.mean_gates,
                })
                .map_err(io_at(&eval_path))?;
            let candidate = BestEval {
                env_steps: c.env_steps,
                updates: agent.updates(),
                success_rate: summary.success_rate,
                mean_reward: summary.mean_reward,
            };
            let improved = cfg.eval.keep_best && best.is_none_or(|b| candidate.beats(&b));
            if improved {
                export_policy(
                    &best_path,
                    agent.online(),
                    &slots[0].env,
                    cfg,
                    Progress {
                        env_steps: c.env_steps,
                        updates: agent.updates(),
                        episodes: episodes_log.rows(),
                        eval_rows: eval_log.rows(),
                    },
                )?;
                best = Some(candidate);
            }
            pb.println(format!(
                "{}validation at {} steps: success {:.0}% ({}/{}), mean reward {:.2}{}",
                if opts.label.is_empty() {
                    String::new()
                } else {
                    format!("[{}] ", opts.label)
                },
                c.env_steps,
                summary.success_rate * 100.0,
                summary.successes,
                summary.episodes,
                summary.mean_reward,
                if improved { " (best so far)" } else { "" }
            ));
            while c.next_eval_at <= c.env_steps {
                c.next_eval_at += cfg.eval.every_steps;
            }
        }
        if cfg.checkpoint_every > 0
            && c.env_steps >= c.next_checkpoint_at
            && c.env_steps < cfg.total_steps
        {
            while c.next_checkpoint_at <= c.env_steps {
                c.next_checkpoint_at += cfg.checkpoint_every;
            }
            write_ckpt(
                &agent,
                &replay,
                &slots,
                &c,
                &explore,
                &replay_rng,
                episodes_log.rows(),
                eval_log.rows(),
                best,
                &history,
            )?;
        }
        if c.env_steps % 64 < slots.len() as u64 || c.env_steps >= cfg.total_steps {
            pb.set_position(c.env_steps.min(cfg.total_steps));
            let w = cfg.log_window.min(history.len()).max(1);
            let recent = &history[history.len().saturating_sub(w)..];
            let ma = recent.iter().map(|h| h.0).sum::<f64>() / w as f64;
            let sr = recent.iter().filter(|h| h.1).count() as f64 / w as f64;
            let sps =
                (c.env_steps - steps_at_start) as f64 / started.elapsed().as_secs_f64().max(1e-9);
            pb.set_message(format!(
                "ep {} eps {:.2} avg{} {:.2} succ {:.0}% {:.0} steps/s",
                history.len(),
                cfg.exploration.epsilon(c.env_steps),
                cfg.log_window,
                ma,
                sr * 100.0,
                sps
            ));
        }
    }
    pb.finish_and_clear();

    let episodes = history.len() as u64;
    let mut final_eval = None;
    let mut final_eval_last = None;
    let selected = if cfg.eval.keep_best && best.is_some() {
        SelectedParams::Best
    } else {
        SelectedParams::Last
    };
    if !interrupted {
        write_ckpt(
            &agent,
            &replay,
            &slots,
            &c,
            &explore,
            &replay_rng,
            episodes_log.rows(),
            eval_log.rows(),
            best,
            &history,
        )?;
        if cfg.eval.final_episodes > 0 {
            let test = |net: &QNet, envs: &mut Vec<Env>| {
                run_eval(
                    net,
                    plugins,
                    scenario,
                    cfg,
                    envs,
                    pool.as_ref(),
                    cfg.eval.seed,
                    cfg.eval.final_episodes,
                )
            };
            let last = test(agent.online(), &mut eval_envs)?;
            match best {
                Some(b) if selected == SelectedParams::Best && b.env_steps != c.env_steps => {
                    let policy = CheckpointPolicy::load_with(&best_path, registry)?;
                    final_eval = Some(test(policy.net(), &mut eval_envs)?);
                    final_eval_last = Some(last);
                }
                _ => final_eval = Some(last),
            }
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let summary = TrainSummary {
        scenario: scenario.name.clone(),
        fusion: cfg.fusion.clone(),
        algo: cfg.algo.label().into(),
        seed: cfg.seed,
        env_steps: c.env_steps,
        updates: agent.updates(),
        episodes,
        training_success_rate: history.iter().filter(|h| h.1).count() as f64
            / episodes.max(1) as f64,
        training_mean_reward: history.iter().map(|h| h.0).sum::<f64>() / episodes.max(1) as f64,
        final_eval,
        selected,
        best,
        final_eval_last,
        wall_seconds: wall,
        steps_per_second: (c.env_steps - steps_at_start) as f64 / wall.max(1e-9),
        interrupted,
        resumed_from,
        episode_rewards: history.iter().map(|h| h.0).collect(),
    };
    if !interrupted {
        let path = out.join("summary.json");
        let mut json = serde_json::to_string_pretty(&summary).expect("summaries serialise");
        json.push('\n');
        shopfloor_core::io::write_atomic(&path, json.as_bytes()).map_err(io_at(&path))?;
    }
    Ok(summary)
}

fn patches_input<'a>(
    net: &QNet,
    images: &[Vec<f32>],
    vectors: impl Iterator<Item = &'a [f32]>,
) -> Result<crate::net::NetInput, NetError> {
    use candle_core::{Device, Tensor};
    let vectors: Vec<&[f32]> = vectors.collect();
    let b = vectors.len();
    let image = match net.encoder() {
        Some(e) => {
            let g = e.geometry();
            let flat: Vec<f32> = images.iter().flatten().copied().collect();
            Some(Tensor::from_vec(
                flat,
                (b * g.patches(), g.patch_len()),
                &Device::Cpu,
            )?)
        }
        None => None,
    };
    let v = net.spec().vector_len;
    let vector = if v > 0 {
        let flat: Vec<f32> = vectors.iter().flat_map(|x| x.iter().copied()).collect();
        Some(Tensor::from_vec(flat, (b, v), &Device::Cpu)?)
    } else {
        None
    };
    Ok(crate::net::NetInput {
        batch: b,
        image,
        vector,
    })
}

#[allow(clippy::too_many_arguments)]
fn run_eval(
    net: &QNet,
    plugins: &PluginSet,
    scenario: &Scenario,
    cfg: &TrainConfig,
    envs: &mut Vec<Env>,
    pool: Option<&rayon::ThreadPool>,
    seed: u64,
    episodes: u64,
) -> Result<EvalSummary, TrainError> {
    let want = cfg.num_envs.max(cfg.threads).min(episodes as usize).max(1);
    while envs.len() < want {
        envs.push(plugins.build(scenario.clone())?);
    }
    let results = greedy_evaluate(net, &mut envs[..want], pool, seed, episodes)?;
    Ok(EvalSummary::of(seed, &results))
}

fn plot_curve(out: &Path, label: &str, cfg: &TrainConfig, history: &[(f64, bool)]) {
    if history.is_empty() {
        return;
    }
    let name = if label.is_empty() {
        format!("{} {}", cfg.fusion, cfg.algo.label().to_uppercase())
    } else {
        label.to_string()
    };
    let rewards: Vec<f64> = history.iter().map(|h| h.0).collect();
    if let Err(e) = shopfloor_report::plot::learning_curves(
        &out.join("learning_curve.png"),
        &format!("Rewards per training episode: {name}"),
        &[(name.clone(), rewards)],
        cfg.log_window,
    ) {
        tracing::warn!("learning curve not written: {e:#}");
    }
}
