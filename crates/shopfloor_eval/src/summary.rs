//! Per-arm statistics computed from the rows (never from what happened to run in this process,
//! so resumed, sharded-and-merged and single runs give byte-identical `summary.json`): rates
//! with Wilson 95% intervals, means with Student-t 95% intervals, and the difference between
//! arms (Newcombe's interval for rates, Welch's for means); where two arms ran the same seeds
//! and episodes, also the paired difference (McNemar's exact test and Newcombe's paired
//! interval for rates, the paired t test for means).

use std::collections::BTreeMap;

use serde::Serialize;
use shopfloor_core::components::CollisionKind;
use shopfloor_report::stats::{Interval, mean_difference, mean_interval, rate_difference, wilson};

pub use crate::pairing::PairedComparison;
use crate::pairing::paired_comparison;
use crate::plan::{ArmPlan, Plan, Shard};
use crate::results::Row;

/// A metric's statistics over the episodes that report it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricSummary {
    /// Episodes with a finite value.
    pub episodes: usize,
    /// Mean and its 95% interval.
    pub mean: Interval,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// One arm's statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmSummary {
    /// Arm name.
    pub name: String,
    /// The scenario as the experiment names it.
    pub scenario: String,
    /// Content hash of the resolved scenario.
    pub scenario_hash: String,
    /// Policy spec.
    pub policy: String,
    /// Safety setting.
    pub safety: String,
    /// Overrides applied.
    pub overrides: BTreeMap<String, String>,
    /// SHA-256 of the checkpoint and detector files the arm read, by display path (relative to
    /// the experiment's folder); left out when it read none.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub files: BTreeMap<String, String>,
    /// Episodes.
    pub episodes: usize,
    /// Share of episodes that passed every gate.
    pub success_rate: Interval,
    /// Share that ended in a collision.
    pub collision_rate: Interval,
    /// Share that missed a gate.
    pub miss_rate: Interval,
    /// Share that reached the time limit.
    pub timeout_rate: Interval,
    /// Collision rate by kind (`wall`, `obstacle`, `post`, `person`).
    pub collisions: BTreeMap<String, Interval>,
    /// Episodes by outcome label.
    pub outcomes: BTreeMap<String, usize>,
    /// Mean episode reward.
    pub reward: Interval,
    /// Mean control steps.
    pub steps: Interval,
    /// Mean gates passed.
    pub gates_passed: Interval,
    /// Mean path length, metres.
    pub path_length: Interval,
    /// Plugin metrics (people, safety, localisation), by name.
    pub metrics: BTreeMap<String, MetricSummary>,
}

/// The difference `a - b` between two arms.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// First arm.
    pub a: String,
    /// Second arm.
    pub b: String,
    /// Success rate difference (Newcombe).
    pub success_rate: Interval,
    /// Collision rate difference (Newcombe).
    pub collision_rate: Interval,
    /// Mean reward difference (Welch).
    pub reward: Interval,
    /// Mean steps difference (Welch).
    pub steps: Interval,
    /// The paired difference over the (seed, episode) pairs both arms ran; absent when they
    /// share none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paired: Option<PairedComparison>,
}

/// What `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Experiment name.
    pub experiment: String,
    /// Free text.
    pub description: String,
    /// shopfloor version of the plan.
    pub shopfloor_version: String,
    /// The shard these rows are (`None`: the whole plan).
    pub shard: Option<String>,
    /// Episodes in the rows.
    pub episodes: usize,
    /// Failed episodes (collision, miss, timeout).
    pub failures: usize,
    /// Per-arm statistics, in plan order.
    pub arms: Vec<ArmSummary>,
    /// Differences: every arm against the baseline, then every other pair (in a suite, every
    /// arm against its group's baseline only).
    pub comparisons: Vec<Comparison>,
    /// A suite's tables (plans with `group_baseline`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub suite: Option<crate::suite::SuiteSummary>,
}

fn rate(rows: &[&Row], f: impl Fn(&Row) -> bool) -> (u64, u64) {
    (
        rows.iter().filter(|r| f(r)).count() as u64,
        rows.len() as u64,
    )
}

fn values(rows: &[&Row], f: impl Fn(&Row) -> f64) -> Vec<f64> {
    rows.iter().map(|r| f(r)).collect()
}

fn is_collision(r: &Row) -> bool {
    r.collision.is_some()
}

fn is_miss(r: &Row) -> bool {
    r.outcome.starts_with("miss")
}

/// Computes the summary of `rows` (any order) for `plan`.
pub fn summarize(plan: &Plan, rows: &[Row], shard: Option<Shard>) -> Summary {
    let by_arm: Vec<Vec<&Row>> = plan
        .arms
        .iter()
        .map(|a| rows.iter().filter(|r| r.key.arm == a.name).collect())
        .collect();
    let arms = plan
        .arms
        .iter()
        .zip(&by_arm)
        .map(|(a, rs)| arm_summary(a, rs))
        .collect();
    let comparisons = comparison_pairs(plan)
        .into_iter()
        .map(|(a, b)| comparison(plan, &by_arm, a, b))
        .collect();
    Summary {
        experiment: plan.name.clone(),
        description: plan.description.clone(),
        shopfloor_version: plan.version.clone(),
        shard: shard.map(|s| s.to_string()),
        episodes: rows.len(),
        failures: rows.iter().filter(|r| r.failed()).count(),
        arms,
        comparisons,
        suite: plan
            .group_baseline
            .as_ref()
            .map(|label| crate::suite::summarize_suite(plan, rows, label)),
    }
}

/// The statistics of arm `a` over its rows `rs`.
fn arm_summary(a: &ArmPlan, rs: &[&Row]) -> ArmSummary {
    let outcomes = outcome_counts(rs);
    let collisions = collision_rates(rs);
    let metrics = metric_summaries(rs);
    let w = |(n, t): (u64, u64)| wilson(n, t);
    ArmSummary {
        name: a.name.clone(),
        scenario: a.scenario.clone(),
        scenario_hash: a.scenario_hash.clone(),
        policy: a.policy.clone(),
        safety: a.safety.clone(),
        overrides: a.overrides.clone(),
        files: a.files.clone(),
        episodes: rs.len(),
        success_rate: w(rate(rs, |r| r.success)),
        collision_rate: w(rate(rs, is_collision)),
        miss_rate: w(rate(rs, is_miss)),
        timeout_rate: w(rate(rs, |r| r.outcome == "timeout")),
        collisions,
        outcomes,
        reward: mean_interval(&values(rs, |r| r.reward)),
        steps: mean_interval(&values(rs, |r| r.steps as f64)),
        gates_passed: mean_interval(&values(rs, |r| r.gates_passed as f64)),
        path_length: mean_interval(&values(rs, |r| r.path_length)),
        metrics,
    }
}

/// Episodes of `rs` by outcome label.
fn outcome_counts(rs: &[&Row]) -> BTreeMap<String, usize> {
    let mut outcomes = BTreeMap::new();
    for r in rs {
        *outcomes.entry(r.outcome.clone()).or_insert(0) += 1;
    }
    outcomes
}

/// The collision rate of `rs` for each kind, by the kind's name.
fn collision_rates(rs: &[&Row]) -> BTreeMap<String, Interval> {
    CollisionKind::ALL
        .iter()
        .map(|&k| {
            let (n, t) = rate(rs, |r| r.collision == Some(k));
            (k.name().to_string(), wilson(n, t))
        })
        .collect()
}

/// The statistics of each plugin metric over the rows of `rs` with a finite value (a metric
/// no row has a finite value of still gets an entry, of no episodes).
fn metric_summaries(rs: &[&Row]) -> BTreeMap<String, MetricSummary> {
    let mut metric_values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for r in rs {
        for (k, v) in &r.metrics {
            let e = metric_values.entry(k.clone()).or_default();
            if v.is_finite() {
                e.push(*v);
            }
        }
    }
    metric_values
        .into_iter()
        .map(|(k, v)| {
            let s = MetricSummary {
                episodes: v.len(),
                mean: mean_interval(&v),
                min: v.iter().copied().fold(f64::INFINITY, f64::min),
                max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            };
            (k, s)
        })
        .collect()
}

/// The `(a, b)` arm pairs compared, in the order `Summary::comparisons` lists them.
fn comparison_pairs(plan: &Plan) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    let b = plan.baseline;
    if let Some(label) = &plan.group_baseline {
        for a in 0..plan.arms.len() {
            match crate::suite::baseline_of(plan, label, a) {
                Some(base) if base != a => pairs.push((a, base)),
                _ => {}
            }
        }
    } else {
        for a in (0..plan.arms.len()).filter(|&a| a != b) {
            pairs.push((a, b));
        }
        for x in (0..plan.arms.len()).filter(|&x| x != b) {
            for y in (x + 1..plan.arms.len()).filter(|&y| y != b) {
                pairs.push((y, x));
            }
        }
    }
    pairs
}

/// The difference between arms `a` and `b` of `plan`, from their rows in `by_arm`.
fn comparison(plan: &Plan, by_arm: &[Vec<&Row>], a: usize, b: usize) -> Comparison {
    let (ra, rb) = (&by_arm[a], &by_arm[b]);
    Comparison {
        a: plan.arms[a].name.clone(),
        b: plan.arms[b].name.clone(),
        success_rate: rate_difference(rate(ra, |r| r.success), rate(rb, |r| r.success)),
        collision_rate: rate_difference(rate(ra, is_collision), rate(rb, is_collision)),
        reward: mean_difference(&values(ra, |r| r.reward), &values(rb, |r| r.reward)),
        steps: mean_difference(
            &values(ra, |r| r.steps as f64),
            &values(rb, |r| r.steps as f64),
        ),
        paired: paired_comparison(ra, rb),
    }
}
