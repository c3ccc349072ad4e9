//! Paired differences between two sets of episode rows: the rows that share a (group, seed,
//! episode) are compared with McNemar's exact test and Newcombe's paired interval for rates
//! and the paired t test for means (a plain evaluation's group is empty; a suite's is the
//! scenario, so each scenario's episodes meet their own baseline's).

use std::collections::BTreeMap;

use serde::Serialize;
use shopfloor_core::components::CollisionKind;
use shopfloor_report::paired::{PairedMean, PairedRate, paired_mean, paired_rate};

use crate::results::Row;

/// The difference `a - b` over the episodes two arms ran with the same seed and episode index
/// (the same start, the same people until the robots' paths diverge).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairedComparison {
    /// Pairs compared.
    pub pairs: u64,
    /// Success (McNemar's exact test, Newcombe's paired interval).
    pub success_rate: PairedRate,
    /// Any collision.
    pub collision_rate: PairedRate,
    /// A collision with a person.
    pub person_collision_rate: PairedRate,
    /// Episode reward (paired t).
    pub reward: PairedMean,
    /// Control steps (paired t).
    pub steps: PairedMean,
}

/// The paired comparison of the rows of `a` and `b` that share a (seed, episode), or `None`.
pub fn paired_comparison(a: &[&Row], b: &[&Row]) -> Option<PairedComparison> {
    paired_by(a, b, |_| ())
}

/// The paired comparison of the rows of `a` and `b` that share a (`group(row)`, seed,
/// episode), or `None` (a suite pairs each scenario's episodes with its own baseline's).
pub fn paired_by<K: Ord>(
    a: &[&Row],
    b: &[&Row],
    group: impl Fn(&Row) -> K,
) -> Option<PairedComparison> {
    let key = |r: &Row| (group(r), r.key.seed, r.key.episode);
    let b_by_episode: BTreeMap<_, &Row> = b.iter().map(|r| (key(r), *r)).collect();
    let mut a_sorted: Vec<&Row> = a.to_vec();
    a_sorted.sort_by_key(|r| key(r));
    let pairs: Vec<(&Row, &Row)> = a_sorted
        .into_iter()
        .filter_map(|ra| b_by_episode.get(&key(ra)).map(|rb| (ra, *rb)))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let flags = |f: fn(&Row) -> bool| -> Vec<(bool, bool)> {
        pairs.iter().map(|(x, y)| (f(x), f(y))).collect()
    };
    let nums = |f: fn(&Row) -> f64| -> (Vec<f64>, Vec<f64>) {
        pairs.iter().map(|(x, y)| (f(x), f(y))).unzip()
    };
    let (reward_a, reward_b) = nums(|r| r.reward);
    let (steps_a, steps_b) = nums(|r| r.steps as f64);
    Some(PairedComparison {
        pairs: pairs.len() as u64,
        success_rate: paired_rate(&flags(|r| r.success)),
        collision_rate: paired_rate(&flags(|r| r.collision.is_some())),
        person_collision_rate: paired_rate(&flags(|r| r.collision == Some(CollisionKind::Person))),
        reward: paired_mean(&reward_a, &reward_b),
        steps: paired_mean(&steps_a, &steps_b),
    })
}
