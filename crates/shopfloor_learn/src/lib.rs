//! # shopfloor_learn
//!
//! Double DQN from fused sensors, in candle, on the CPU (paper sections 3.2, 4, 6.1 and 6.2).
//!
//! - [`net`]: the shared CNN of paper Table 1 and the fusion strategies (`pure`, `late`,
//!   `interactive`) in a [`net::FusionRegistry`] that users extend;
//! - [`agent`]: DQN and Double DQN updates; [`replay`]: the uniform replay buffer;
//! - [`train`](mod@train): the training loop over the Env API, with checkpoints, CSV, plots and resume;
//! - [`evaluate`]: batched greedy evaluation; [`experiment`]: Table-2 style experiments; [`policy`]: a checkpoint as a
//!   [`shopfloor_core::policy::Policy`]; [`ensemble`]: several trained networks as one
//!   checkpoint, greedy on the mean of their Q-values;
//! - [`config`]: the training config RON; [`checkpoint`]: the checkpoint format;
//! - [`ops`], [`encode`], [`params`]: re-exported from `shopfloor_nn` (the fused ops, observation
//!   images as quantised conv1 patches, parameters from a seeded ChaCha stream);
//!   [`runtime`]: process settings for CPU training.
//!
//! ```no_run
//! use shopfloor_learn::{FusionRegistry, TrainConfig, TrainOptions, train};
//! let scenario = shopfloor_core::scenario::Scenario::bundled("corridor").unwrap();
//! let plugins = shopfloor_core::PluginSet::new().with(shopfloor_core::TruthObservationPlugin);
//! let cfg = TrainConfig { total_steps: 20_000, ..TrainConfig::default() };
//! let summary = train(&scenario, &plugins, &cfg, &FusionRegistry::builtin(), &TrainOptions::new("runs/corridor")).unwrap();
//! println!("greedy success {:?}", summary.final_eval.map(|e| e.success_rate));
//! ```

pub mod agent;
pub mod checkpoint;
pub mod config;
pub mod ensemble;
pub mod evaluate;
pub mod experiment;
pub mod metrics;
pub mod net;
pub mod policy;
pub mod replay;
pub mod rng_state;
pub mod runtime;
pub mod train;

pub use shopfloor_nn::{encode, ops, params};

pub use agent::{Agent, AgentOptions, td_targets};
pub use checkpoint::{CheckpointError, CheckpointMeta};
pub use config::{Algo, TrainConfig};
pub use net::{FusionRegistry, NetSpec, QNet};
pub use policy::CheckpointPolicy;
pub use train::{TrainError, TrainOptions, TrainSummary, train};
