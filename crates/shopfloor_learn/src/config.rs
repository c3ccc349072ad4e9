//! The training configuration: a RON file with a default for every field, unknown fields
//! rejected, and errors that name the file, line and column (like the scenario loader) or the
//! field. Every field is documented in `docs/learning.md`.
//!
//! ```
//! use shopfloor_learn::config::{Algo, TrainConfig};
//! let cfg = TrainConfig::from_ron_str("(fusion: \"late\", algo: Dqn, total_steps: 5000)", "inline").unwrap();
//! assert_eq!(cfg.algo, Algo::Dqn);
//! assert_eq!(cfg.batch_size, 32); // a default
//! let err = TrainConfig::from_ron_str("(batch_sise: 8)", "cfg.ron").unwrap_err();
//! assert!(err.to_string().starts_with("cfg.ron:1:"));
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};
use shopfloor_core::ron_file::parse_ron;

use crate::net::NetworkConfig;

/// The value-learning algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Algo {
    /// DQN: the target is `r + γ max_a Q_target(s', a)`.
    Dqn,
    /// Double DQN (paper Eq. 3): `r + γ Q_target(s', argmax_a Q_online(s', a))`.
    Ddqn,
}

impl Algo {
    /// `dqn` or `ddqn`.
    pub fn label(self) -> &'static str {
        match self {
            Algo::Dqn => "dqn",
            Algo::Ddqn => "ddqn",
        }
    }
}

impl std::str::FromStr for Algo {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "dqn" => Ok(Algo::Dqn),
            "ddqn" | "double-dqn" => Ok(Algo::Ddqn),
            _ => Err(format!("unknown algorithm `{s}`: expected ddqn or dqn")),
        }
    }
}

/// The regression loss on the TD error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Loss {
    /// Mean squared error (the paper's).
    Mse,
    /// Huber (smooth L1) with threshold `delta`.
    Huber {
        /// Where the loss turns from quadratic to linear.
        delta: f64,
    },
}

/// How the target network follows the online one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum TargetUpdate {
    /// Copy the online weights every `period` gradient updates.
    Hard {
        /// Gradient updates between copies.
        period: u64,
    },
    /// After every gradient update, `target ← τ·online + (1 − τ)·target`.
    Polyak {
        /// The mixing factor τ in `(0, 1]`.
        tau: f64,
    },
}

/// Shape of the epsilon schedule between `start` and `end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DecayShape {
    /// Straight line, reaching `end` at `decay_steps`.
    Linear,
    /// `end + (start − end)·exp(−5·t / decay_steps)` (within 1% of `end` at `decay_steps`).
    Exponential,
}

/// Epsilon-greedy exploration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Exploration {
    /// Epsilon at step 0.
    pub start: f64,
    /// Final epsilon.
    pub end: f64,
    /// Environment steps over which epsilon decays.
    pub decay_steps: u64,
    /// Linear or exponential decay.
    pub shape: DecayShape,
    /// Guided exploration: the probability that an exploratory step takes the scripted gate
    /// follower's action (it plans on the map with the true pose) instead of a uniformly random
    /// one, so the replay buffer holds passes through gates from the start. Only the behaviour
    /// policy changes: the network still learns from the rewards, and the greedy policy that is
    /// evaluated and exported never reads the map. Default 0 (plain epsilon-greedy), left out
    /// of written configs then, so files written before it existed stay byte-identical.
    #[serde(skip_serializing_if = "is_zero")]
    pub guide: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_one(v: &usize) -> bool {
    *v == 1
}

impl Default for Exploration {
    fn default() -> Self {
        Self {
            start: 1.0,
            end: 0.05,
            decay_steps: 60_000,
            shape: DecayShape::Linear,
            guide: 0.0,
        }
    }
}

impl Exploration {
    /// Epsilon after `step` environment steps.
    pub fn epsilon(&self, step: u64) -> f64 {
        if self.decay_steps == 0 {
            return self.end;
        }
        let t = step as f64 / self.decay_steps as f64;
        match self.shape {
            DecayShape::Linear => self.start + (self.end - self.start) * t.min(1.0),
            DecayShape::Exponential => self.end + (self.start - self.end) * (-5.0 * t).exp(),
        }
    }
}

/// Adam's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerConfig {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator epsilon.
    pub eps: f64,
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self {
            lr: 2.5e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Greedy evaluation on held-out seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Environment steps between periodic evaluations (0: none).
    pub every_steps: u64,
    /// Episodes per periodic evaluation.
    pub episodes: u64,
    /// Seed of the test episodes of the evaluation after training (episodes `0..n` of it),
    /// apart from the training seed's.
    pub seed: u64,
    /// Episodes of the evaluation after training (0: none).
    pub final_episodes: u64,
    /// Seed of the periodic evaluations' episodes, apart from the training and test seeds, so
    /// that choosing the best parameters on them does not choose on the test episodes.
    pub validation_seed: u64,
    /// Keep the parameters of the best periodic evaluation (highest success rate, then mean
    /// reward; the earliest on ties) in `best.safetensors`, and evaluate and export those after
    /// training instead of the last ones (as Stable-Baselines3's `EvalCallback` keeps a best
    /// model). Without periodic evaluations the last parameters are used.
    pub keep_best: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            every_steps: 20_000,
            episodes: 20,
            seed: 1_000_003,
            final_episodes: 100,
            validation_seed: 2_000_003,
            keep_best: true,
        }
    }
}

/// The longest multi-step return [`TrainConfig::n_step`] allows.
pub const MAX_N_STEP: usize = 64;

/// Everything about a training run except the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Fusion strategy (`pure`, `late`, `interactive`, or a registered one).
    pub fusion: String,
    /// DQN or Double DQN.
    pub algo: Algo,
    /// Seed of the run: training episodes, weight init, exploration and replay streams.
    pub seed: u64,
    /// Budget in environment steps (all environments together).
    pub total_steps: u64,
    /// Sizes of the fully connected layers.
    pub network: NetworkConfig,
    /// Discount factor γ.
    pub gamma: f64,
    /// Multi-step returns: each update regresses on up to `n_step` rewards of the same episode,
    /// `r_0 + γ r_1 + … + γ^(k-1) r_(k-1) + γ^k Q(s_k)`, fewer where the episode ended or its
    /// later transitions are not in the buffer (yet, or any more). 1 is the one-step target of
    /// the paper. Default 1, left out of written configs then, so files written before it
    /// existed stay byte-identical.
    #[serde(skip_serializing_if = "is_one")]
    pub n_step: usize,
    /// Adam's settings.
    pub optimizer: OptimizerConfig,
    /// Regression loss.
    pub loss: Loss,
    /// Clip gradients to this global L2 norm (`None`: no clipping).
    pub max_grad_norm: Option<f64>,
    /// Transitions per gradient update.
    pub batch_size: usize,
    /// Transitions the replay buffer keeps.
    pub replay_capacity: usize,
    /// Environment steps before the first update.
    pub learning_starts: u64,
    /// Environment steps between update rounds.
    pub train_freq: u64,
    /// Gradient updates per round.
    pub gradient_steps: u32,
    /// Target network updates.
    pub target_update: TargetUpdate,
    /// Epsilon-greedy schedule.
    pub exploration: Exploration,
    /// Environments collecting in parallel (batched inference over them).
    pub num_envs: usize,
    /// Threads stepping the environments (the network math always runs on one).
    pub threads: usize,
    /// Greedy evaluation.
    pub eval: EvalConfig,
    /// Environment steps between checkpoints (0: only at the end).
    pub checkpoint_every: u64,
    /// Save the replay buffer with each checkpoint, for an exact resume.
    pub save_replay: bool,
    /// Window of the moving averages in the progress bar and the learning-curve plot.
    pub log_window: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            fusion: "late".into(),
            algo: Algo::Ddqn,
            seed: 0,
            total_steps: 200_000,
            network: NetworkConfig::default(),
            gamma: 0.99,
            n_step: 1,
            optimizer: OptimizerConfig::default(),
            loss: Loss::Mse,
            max_grad_norm: Some(10.0),
            batch_size: 32,
            replay_capacity: 50_000,
            learning_starts: 2_000,
            train_freq: 4,
            gradient_steps: 1,
            target_update: TargetUpdate::Hard { period: 1_000 },
            exploration: Exploration::default(),
            num_envs: 1,
            threads: 1,
            eval: EvalConfig::default(),
            checkpoint_every: 20_000,
            save_replay: true,
            log_window: 20,
        }
    }
}

/// Why a training configuration could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{origin}: cannot read training config: {source}")]
    Io {
        /// The path.
        origin: String,
        /// The cause.
        source: std::io::Error,
    },
    /// RON syntax or schema error.
    #[error(transparent)]
    Parse(#[from] shopfloor_core::ron_file::RonParseError),
    /// Values out of range.
    #[error("{origin}: invalid training config:\n{}", issues.iter().map(|i| format!("  - {i}")).collect::<Vec<_>>().join("\n"))]
    Invalid {
        /// File path or name.
        origin: String,
        /// `field: problem` for each.
        issues: Vec<String>,
    },
}

impl TrainConfig {
    /// Parses and validates RON text; `origin` names it in errors.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: TrainConfig = parse_ron(&ron::Options::default(), text, origin)?;
        cfg.validated(origin)
    }

    /// Reads, parses and validates a file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ConfigError::Io {
            origin: origin.clone(),
            source,
        })?;
        let text = shopfloor_core::ron_file::utf8_text(bytes, &origin)?;
        Self::from_ron_str(&text, &origin)
    }

    /// The config as pretty RON.
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("training configs always serialise")
    }

    /// Returns the config if every value is in range, else every problem.
    pub fn validated(self, origin: &str) -> Result<Self, ConfigError> {
        let issues = self.issues();
        if issues.is_empty() {
            Ok(self)
        } else {
            Err(ConfigError::Invalid {
                origin: origin.to_string(),
                issues,
            })
        }
    }

    /// Problems with the values, as `field: what is wrong`.
    pub fn issues(&self) -> Vec<String> {
        let mut v = Vec::new();
        let mut check = |ok: bool, field: &str, msg: &str| {
            if !ok {
                v.push(format!("{field}: {msg}"));
            }
        };
        self.check_run(&mut check);
        self.check_optimizer(&mut check);
        self.check_updates(&mut check);
        self.check_collection(&mut check);
        self.check_eval(&mut check);
        check(self.log_window > 0, "log_window", "must be at least 1");
        v
    }

    /// The run's own settings: the fusion, the budget, the network, the discount and the
    /// multi-step return.
    fn check_run(&self, check: &mut dyn FnMut(bool, &str, &str)) {
        check(!self.fusion.is_empty(), "fusion", "must name a strategy");
        check(self.total_steps > 0, "total_steps", "must be at least 1");
        check(
            self.network.hidden > 0,
            "network.hidden",
            "must be at least 1",
        );
        check(
            self.network.vector_hidden > 0,
            "network.vector_hidden",
            "must be at least 1",
        );
        check(unit(self.gamma), "gamma", "must lie in [0, 1]");
        check(
            (1..=MAX_N_STEP).contains(&self.n_step),
            "n_step",
            &format!("must lie in [1, {MAX_N_STEP}]"),
        );
    }

    /// Adam's settings.
    fn check_optimizer(&self, check: &mut dyn FnMut(bool, &str, &str)) {
        let o = &self.optimizer;
        check(
            o.lr > 0.0 && o.lr.is_finite(),
            "optimizer.lr",
            "must be positive",
        );
        check(
            (0.0..1.0).contains(&o.beta1),
            "optimizer.beta1",
            "must lie in [0, 1)",
        );
        check(
            (0.0..1.0).contains(&o.beta2),
            "optimizer.beta2",
            "must lie in [0, 1)",
        );
        check(o.eps > 0.0, "optimizer.eps", "must be positive");
    }

    /// The gradient updates: the loss, the clipping, the batches, the replay buffer, how
    /// often updates run, and the target network.
    fn check_updates(&self, check: &mut dyn FnMut(bool, &str, &str)) {
        if let Loss::Huber { delta } = self.loss {
            check(delta > 0.0, "loss.delta", "must be positive");
        }
        if let Some(n) = self.max_grad_norm {
            check(
                n > 0.0 && n.is_finite(),
                "max_grad_norm",
                "must be positive (or None)",
            );
        }
        check(self.batch_size > 0, "batch_size", "must be at least 1");
        check(
            self.replay_capacity >= self.batch_size,
            "replay_capacity",
            "must hold at least one batch",
        );
        check(self.train_freq > 0, "train_freq", "must be at least 1");
        check(
            self.gradient_steps > 0,
            "gradient_steps",
            "must be at least 1",
        );
        match self.target_update {
            TargetUpdate::Hard { period } => {
                check(period > 0, "target_update.period", "must be at least 1")
            }
            TargetUpdate::Polyak { tau } => check(
                tau > 0.0 && tau <= 1.0,
                "target_update.tau",
                "must lie in (0, 1]",
            ),
        }
    }

    /// The experience collection: the exploration schedule, the environments and the threads.
    fn check_collection(&self, check: &mut dyn FnMut(bool, &str, &str)) {
        let e = &self.exploration;
        check(unit(e.start), "exploration.start", "must lie in [0, 1]");
        check(unit(e.end), "exploration.end", "must lie in [0, 1]");
        check(unit(e.guide), "exploration.guide", "must lie in [0, 1]");
        check(self.num_envs > 0, "num_envs", "must be at least 1");
        check(self.threads > 0, "threads", "must be at least 1");
    }

    /// The evaluations: episodes when periodic ones run, and the seeds kept apart.
    fn check_eval(&self, check: &mut dyn FnMut(bool, &str, &str)) {
        check(
            self.eval.every_steps == 0 || self.eval.episodes > 0,
            "eval.episodes",
            "must be at least 1 when eval.every_steps is set",
        );
        check(
            self.eval.every_steps == 0
                || self.eval.final_episodes == 0
                || self.eval.validation_seed != self.eval.seed,
            "eval.validation_seed",
            "must differ from eval.seed (periodic evaluations would otherwise choose on the test episodes)",
        );
        check(
            self.eval.validation_seed != self.seed && self.eval.seed != self.seed,
            "eval.seed",
            "eval.seed and eval.validation_seed must differ from the training seed",
        );
    }
}

/// Whether `x` lies in `[0, 1]`.
fn unit(x: f64) -> bool {
    (0.0..=1.0).contains(&x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip() {
        let cfg = TrainConfig::default();
        let back = TrainConfig::from_ron_str(&cfg.to_ron(), "x").unwrap();
        assert_eq!(cfg, back);
        assert!(cfg.issues().is_empty());
        // The one-step default is left out of written configs; other values round-trip.
        assert!(!cfg.to_ron().contains("n_step"));
        let three = TrainConfig { n_step: 3, ..cfg };
        assert_eq!(
            TrainConfig::from_ron_str(&three.to_ron(), "x")
                .unwrap()
                .n_step,
            3
        );
        assert!(TrainConfig::from_ron_str("(n_step: 65)", "x").is_err());
    }

    #[test]
    fn unknown_field_names_line_and_column() {
        let err = TrainConfig::from_ron_str("(\n  gamma: 0.9,\n  batch_sise: 8,\n)", "t.ron")
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("t.ron:3:"), "{err}");
        assert!(err.contains("batch_sise"), "{err}");
    }

    #[test]
    fn invalid_values_name_the_field() {
        let err = TrainConfig::from_ron_str(
            "(gamma: 1.5, n_step: 0, batch_size: 64, replay_capacity: 10, target_update: Polyak(tau: 0.0))",
            "t.ron",
        )
        .unwrap_err()
        .to_string();
        for field in ["gamma", "n_step", "replay_capacity", "target_update.tau"] {
            assert!(err.contains(field), "{err}");
        }
    }

    #[test]
    fn validation_and_test_seeds_must_be_apart() {
        let err = TrainConfig::from_ron_str(
            "(eval: (every_steps: 1000, seed: 5, validation_seed: 5))",
            "t.ron",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("eval.validation_seed"), "{err}");
        let err = TrainConfig::from_ron_str("(seed: 9, eval: (validation_seed: 9))", "t.ron")
            .unwrap_err()
            .to_string();
        assert!(err.contains("eval.seed"), "{err}");
        // Without periodic evaluations the validation seed is never used.
        assert!(
            TrainConfig::from_ron_str(
                "(eval: (every_steps: 0, seed: 5, validation_seed: 5))",
                "t.ron"
            )
            .is_ok()
        );
    }

    #[test]
    fn epsilon_schedules() {
        let mut e = Exploration {
            start: 1.0,
            end: 0.1,
            decay_steps: 100,
            shape: DecayShape::Linear,
            guide: 0.0,
        };
        assert_eq!(e.epsilon(0), 1.0);
        assert!((e.epsilon(50) - 0.55).abs() < 1e-12);
        assert!((e.epsilon(1000) - 0.1).abs() < 1e-12);
        e.shape = DecayShape::Exponential;
        assert!((e.epsilon(100) - 0.1).abs() < 0.01);
    }
}
