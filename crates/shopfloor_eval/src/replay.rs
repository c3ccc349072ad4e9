//! `shopfloor replay KEY --from DIR`: re-runs exactly the episode a replay key names, from the
//! results folder's manifest (its arm's stored scenario RON, policy and lanes), optionally with
//! a step observer (a rerun recorder), and compares the new row with the one on file. A failed
//! episode thus becomes a regression check in one command: the replay fails when the episode
//! no longer reproduces its row.

use std::path::Path;

use shopfloor_core::PluginSet;
use shopfloor_core::episode::{EpisodeResult, StepObserver};

use crate::batch::EPISODES_CSV;
use crate::error::EvalError;
use crate::experiment::prepare_manifest;
use crate::key::ReplayKey;
use crate::manifest::Manifest;
use crate::policies::PolicyResolver;
use crate::results::{Row, read_rows};
use crate::runner::LaneObserver;
use crate::workers::{EnvCache, run_unit};

/// A replayed episode.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The key.
    pub key: ReplayKey,
    /// The new row.
    pub row: Row,
    /// The row in the folder's `episodes.csv`, if it has one.
    pub recorded: Option<Row>,
    /// The episode's result (with its trajectory).
    pub result: EpisodeResult,
    /// Metric columns of the experiment (to print rows).
    pub metrics: Vec<String>,
}

impl Replay {
    /// Whether the new row equals the recorded one (`None` when there is none to compare).
    pub fn matches(&self) -> Option<bool> {
        self.recorded
            .as_ref()
            .map(|r| r.to_record(&self.metrics) == self.row.to_record(&self.metrics))
    }

    /// The columns whose values differ from the recorded row: `(column, recorded, new)`.
    pub fn differences(&self) -> Vec<(String, String, String)> {
        let Some(rec) = &self.recorded else {
            return Vec::new();
        };
        let cols = crate::results::columns(&self.metrics);
        let (a, b) = (
            rec.to_record(&self.metrics),
            self.row.to_record(&self.metrics),
        );
        cols.into_iter()
            .zip(a.into_iter().zip(b))
            .filter(|(_, (x, y))| x != y)
            .map(|(c, (x, y))| (c, x, y))
            .collect()
    }
}

/// Re-runs the episode `key` of the results in `dir`.
pub fn replay(
    key: &ReplayKey,
    dir: &Path,
    plugins: &PluginSet,
    policies: &dyn PolicyResolver,
    observer: Option<&mut dyn StepObserver>,
) -> Result<Replay, EvalError> {
    let manifest = Manifest::read(dir)?;
    let names: Vec<&str> = manifest.plan.arms.iter().map(|a| a.name.as_str()).collect();
    let bad = |message: String| EvalError::Key {
        key: key.to_string(),
        message,
    };
    let arm = manifest.plan.arm_index(&key.arm).ok_or_else(|| {
        bad(format!(
            "{} has no arm `{}` (arms: {})",
            dir.display(),
            key.arm,
            names.join(", ")
        ))
    })?;
    let a = &manifest.plan.arms[arm];
    if a.scenario_hash != key.scenario_hash {
        return Err(bad(format!(
            "arm `{}` in {} ran scenario {}, not {}: the key comes from another run",
            a.name,
            dir.display(),
            a.scenario_hash,
            key.scenario_hash
        )));
    }
    if !a.seeds.contains(&key.seed) || key.episode >= a.episodes_per_seed {
        return Err(bad(format!(
            "seed {} episode {} is not among arm `{}`'s episodes",
            key.seed, key.episode, a.name
        )));
    }
    if key.version != shopfloor_core::VERSION {
        tracing::warn!(
            "{key} was recorded by shopfloor {}; this is {}, so the episode may differ",
            key.version,
            shopfloor_core::VERSION
        );
    }
    // A plan of this arm alone: its units are cut exactly as in the full plan.
    let mut single = manifest.clone();
    single.plan.arms = vec![a.clone()];
    single.plan.baseline = 0;
    let prepared = prepare_manifest(&single, dir, plugins, policies)?;
    let plan = &prepared.plan;
    let pos = plan
        .position(0, key.seed, key.episode)
        .expect("checked to be in the arm's plan");
    let units = plan.units();
    let unit = units
        .iter()
        .find(|u| u.start <= pos && pos < u.start + u.len)
        .expect("every episode is in a unit");
    let episodes = plan.episodes();
    let lane = pos - unit.start;
    let watch = observer.map(|observer| LaneObserver { lane, observer });
    let mut results = run_unit(
        &prepared,
        plugins,
        &mut EnvCache::default(),
        unit,
        &episodes,
        true,
        watch,
    )?;
    let result = results.swap_remove(lane);
    let row = Row::from_result(plan.key(&episodes[pos]), &result);
    let csv = dir.join(EPISODES_CSV);
    let recorded = if csv.exists() {
        read_rows(&csv, &plan.metrics)?
            .into_iter()
            .find(|r| r.key == row.key)
    } else {
        None
    };
    Ok(Replay {
        key: key.clone(),
        row,
        recorded,
        result,
        metrics: plan.metrics.clone(),
    })
}
