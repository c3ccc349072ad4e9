//! # shopfloor_eval
//!
//! Seeded evaluation batches: many episodes over several arms (scenario x policy x safety, with
//! overrides), run in parallel, compared side by side, reproducibly, from one machine up to a
//! cluster.
//!
//! - [`experiment`]: experiment files (`experiments/*.ron`), checked arm by arm before anything runs;
//! - overrides of scenario fields by path (`people.count`, `sensors.gps.noise_std`) come from
//!   `shopfloor_core::scenario::overrides` (its RON front end);
//! - [`plan`]: the canonical episode order, units (lanes stepped in lockstep) and shards;
//! - [`spec`]: the one [`PolicySpec`] (`scripted`, `random`, `checkpoint:PATH`) and its resolver;
//! - [`policies`]: policy factories, resolvers and the [`BatchPolicy`] hook for batched inference;
//!   [`PolicyError`] is their error;
//! - [`batch`]: the parallel run streaming `episodes.csv` in plan order, with `--resume`;
//! - [`trajectories`]: which episodes the trajectory plots show, recorded while the batch runs;
//! - [`results`], [`summary`], [`report`]: rows, statistics with 95% intervals, Markdown, PNGs
//!   (the report only writes files: it runs nothing);
//! - [`key`], [`replay()`]: replay keys and exact replays; [`merge()`]: shards back into one result;
//! - [`paths`]: the normalised display paths plans and summaries show for files (checkpoints,
//!   detectors and maps are identified by the SHA-256 of their bytes, never by a path).
//!
//! Results depend only on the plan: the same experiment gives byte-identical `episodes.csv` and
//! `summary.json` whatever `--jobs`, however it is sharded and merged, and after a resume.
//!
//! ```no_run
//! use shopfloor_eval::{BuiltinPolicies, RunOptions, load_experiment, run};
//! let plugins = shopfloor_core::PluginSet::new().with(shopfloor_core::TruthObservationPlugin);
//! let prepared = load_experiment("experiments/baselines.ron".as_ref(), &plugins, &BuiltinPolicies)?;
//! let report = run(&prepared, &plugins, &RunOptions {
//!     jobs: 2,
//!     out: "runs/baselines".into(),
//!     resume: false,
//!     shard: None,
//!     plots: true,
//!     progress: false,
//! })?;
//! println!("{:.1} episodes/s", report.episodes_per_second());
//! # Ok::<(), shopfloor_eval::EvalError>(())
//! ```

pub mod batch;
mod checkpoint;
pub mod error;
pub mod experiment;
mod files;
pub mod key;
pub mod manifest;
pub mod merge;
pub mod pairing;
pub mod paths;
pub mod plan;
pub mod policies;
pub mod policy_error;
pub mod replay;
pub mod report;
pub mod results;
pub mod runner;
pub mod spec;
pub mod suite;
pub mod summary;
pub mod trajectories;
mod workers;

pub use batch::{RunOptions, RunReport, run};
pub use error::EvalError;
pub use experiment::{Prepared, load_experiment, prepare_manifest};
pub use key::ReplayKey;
pub use manifest::Manifest;
pub use merge::{MergeOptions, merge};
pub use plan::{Plan, Shard};
pub use policies::{BatchPolicy, FnFactory, PerEnv, PolicyFactory, PolicyRequest, PolicyResolver};
pub use policy_error::PolicyError;
pub use replay::{Replay, replay};
pub use results::{Row, RowError};
pub use spec::{BuiltinPolicies, PolicySpec};
pub use summary::Summary;
