//! Benchmark suites: an experiment whose arms are named `GROUP.LABEL` (one group per
//! scenario, one label per policy setting) with `group_baseline: "LABEL"`. Each arm is compared
//! with its own group's baseline arm only (paired over the seeds they share), and the report
//! has one table per group and one overall table per label, whose paired test pairs episodes by
//! (group, seed, episode), so every scenario's episodes meet their own baseline's.

use std::collections::BTreeMap;

use serde::Serialize;
use shopfloor_core::components::CollisionKind;
use shopfloor_report::stats::{Interval, mean_interval, wilson};

use crate::pairing::{PairedComparison, paired_by};
use crate::plan::{ArmPlan, Plan};
use crate::results::Row;

/// An episode entered a person's intimate space (gap below 0.45 m) without hitting anyone:
/// the near misses the suite's tables count.
pub const NEAR_MISS_METRIC: &str = "people.intimate_intrusions";

/// `GROUP.LABEL` split at the last dot, or `None` for a name without one.
pub fn split_name(name: &str) -> Option<(&str, &str)> {
    name.rsplit_once('.')
        .filter(|(g, l)| !g.is_empty() && !l.is_empty())
}

/// Why a suite's arms do not make a suite ([`check_groups`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SuiteError {
    /// An arm's name has no `GROUP.LABEL` form.
    #[error("arm `{arm}` is not named GROUP.LABEL (a suite's arms are, e.g. `doorway.{baseline}`)")]
    NotGrouped {
        /// The arm's name.
        arm: String,
        /// The suite's baseline label.
        baseline: String,
    },
    /// A group has no arm with the baseline label.
    #[error("group `{group}` has no arm labelled `{baseline}` (no arm named `{group}.{baseline}`)")]
    NoBaseline {
        /// The group.
        group: String,
        /// The suite's baseline label.
        baseline: String,
    },
}

/// Checks a suite's arms: every name is `GROUP.LABEL`, and every group has an arm labelled
/// `baseline`.
pub fn check_groups(arms: &[ArmPlan], baseline: &str) -> Result<(), SuiteError> {
    let mut groups: BTreeMap<&str, bool> = BTreeMap::new();
    for a in arms {
        let Some((g, l)) = split_name(&a.name) else {
            return Err(SuiteError::NotGrouped {
                arm: a.name.clone(),
                baseline: baseline.to_string(),
            });
        };
        *groups.entry(g).or_default() |= l == baseline;
    }
    match groups.iter().find(|(_, has)| !**has) {
        Some((g, _)) => Err(SuiteError::NoBaseline {
            group: g.to_string(),
            baseline: baseline.to_string(),
        }),
        None => Ok(()),
    }
}

/// The index of the arm every arm is compared with under a suite: its group's baseline arm.
pub fn baseline_of(plan: &Plan, label: &str, arm: usize) -> Option<usize> {
    let (group, _) = split_name(&plan.arms[arm].name)?;
    let want = format!("{group}.{label}");
    plan.arms.iter().position(|a| a.name == want)
}

/// One label's figures over some episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LabelRow {
    /// The label (or, in a group's table, the label of the group's arm).
    pub label: String,
    /// Episodes.
    pub episodes: usize,
    /// Passed every gate (Wilson 95%).
    pub success_rate: Interval,
    /// Ended in any collision.
    pub collision_rate: Interval,
    /// Ended in a collision with a person.
    pub person_collision_rate: Interval,
    /// Entered a person's intimate space without a collision ([`NEAR_MISS_METRIC`] above 0).
    pub near_miss_rate: Interval,
    /// Control steps of the successful episodes.
    pub steps_to_goal: Interval,
    /// Success weighted by path length (`nav.spl`).
    pub spl: Interval,
    /// Share of steps with every person outside the robot's personal space
    /// (`people.space_compliance`).
    pub space_compliance: Interval,
    /// Paired difference against the baseline label over the shared (group, seed, episode)
    /// triples (absent for the baseline itself).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paired: Option<PairedComparison>,
}

/// One group's table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupTable {
    /// The group (a scenario of the suite).
    pub group: String,
    /// Its arms, in plan order.
    pub rows: Vec<LabelRow>,
}

/// What a suite adds to `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteSummary {
    /// The label every arm is compared with.
    pub baseline: String,
    /// One table per group, in plan order.
    pub groups: Vec<GroupTable>,
    /// One row per label over every group, in order of first appearance.
    pub overall: Vec<LabelRow>,
}

fn share(rows: &[&Row], f: impl Fn(&Row) -> bool) -> Interval {
    wilson(
        rows.iter().filter(|r| f(r)).count() as u64,
        rows.len() as u64,
    )
}

fn metric_mean(rows: &[&Row], name: &str) -> Interval {
    let v: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.metrics.get(name).copied())
        .filter(|v| v.is_finite())
        .collect();
    mean_interval(&v)
}

fn label_row(label: &str, rows: &[&Row], baseline: Option<&[&Row]>) -> LabelRow {
    let successes: Vec<f64> = rows
        .iter()
        .filter(|r| r.success)
        .map(|r| r.steps as f64)
        .collect();
    let group_key = |r: &Row| split_name(&r.key.arm).map_or(String::new(), |(g, _)| g.to_string());
    LabelRow {
        label: label.to_string(),
        episodes: rows.len(),
        success_rate: share(rows, |r| r.success),
        collision_rate: share(rows, |r| r.collision.is_some()),
        person_collision_rate: share(rows, |r| r.collision == Some(CollisionKind::Person)),
        near_miss_rate: share(rows, |r| {
            r.collision.is_none() && r.metrics.get(NEAR_MISS_METRIC).is_some_and(|v| *v > 0.0)
        }),
        steps_to_goal: mean_interval(&successes),
        spl: metric_mean(rows, "nav.spl"),
        space_compliance: metric_mean(rows, "people.space_compliance"),
        paired: baseline.and_then(|b| paired_by(rows, b, group_key)),
    }
}

/// The suite's tables from the rows (any order).
pub fn summarize_suite(plan: &Plan, rows: &[Row], baseline: &str) -> SuiteSummary {
    let mut by_arm: BTreeMap<&str, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        by_arm.entry(r.key.arm.as_str()).or_default().push(r);
    }
    let empty = Vec::new();
    let arm_rows = |name: &str| by_arm.get(name).unwrap_or(&empty);
    let mut groups: Vec<GroupTable> = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    let mut by_label: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for a in &plan.arms {
        let Some((g, l)) = split_name(&a.name) else {
            continue;
        };
        let own = arm_rows(&a.name);
        let base = arm_rows(&format!("{g}.{baseline}"));
        let row = label_row(l, own, (l != baseline).then_some(base.as_slice()));
        match groups.iter_mut().find(|t| t.group == g) {
            Some(t) => t.rows.push(row),
            None => groups.push(GroupTable {
                group: g.to_string(),
                rows: vec![row],
            }),
        }
        if !labels.iter().any(|x| x == l) {
            labels.push(l.to_string());
        }
        by_label
            .entry(l.to_string())
            .or_default()
            .extend(own.iter());
    }
    let base_all = by_label.get(baseline).cloned().unwrap_or_default();
    let overall = labels
        .iter()
        .map(|l| {
            let own = by_label.get(l).cloned().unwrap_or_default();
            label_row(l, &own, (l != baseline).then_some(base_all.as_slice()))
        })
        .collect();
    SuiteSummary {
        baseline: baseline.to_string(),
        groups,
        overall,
    }
}

fn pct(i: &Interval) -> String {
    i.fmt_percent()
}

fn label_table(rows: &[LabelRow], baseline: &str) -> shopfloor_report::Table {
    let mut t = shopfloor_report::Table::new([
        "arm".to_string(),
        "episodes".to_string(),
        "success".to_string(),
        "person collisions".to_string(),
        "any collision".to_string(),
        "near misses".to_string(),
        "steps to goal".to_string(),
        "SPL".to_string(),
        "space compliance".to_string(),
        format!("success vs {baseline} (paired, p)"),
    ]);
    for r in rows {
        let paired = match &r.paired {
            Some(p) => {
                let d = &p.success_rate.difference;
                format!(
                    "{:+.1} pp [{:+.1}, {:+.1}] ({})",
                    d.value * 100.0,
                    d.lo * 100.0,
                    d.hi * 100.0,
                    shopfloor_report::paired::p_value(p.success_rate.p_value)
                )
            }
            None => "baseline".to_string(),
        };
        t.row([
            r.label.clone(),
            r.episodes.to_string(),
            pct(&r.success_rate),
            pct(&r.person_collision_rate),
            pct(&r.collision_rate),
            pct(&r.near_miss_rate),
            r.steps_to_goal.fmt(0),
            r.spl.fmt(2),
            r.space_compliance.fmt(3),
            paired,
        ]);
    }
    t
}

/// The suite's Markdown: the overall table, then one table per group.
pub fn markdown(s: &SuiteSummary) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Overall (every group; paired tests pair episodes by group, seed and episode)\n\n{}",
        label_table(&s.overall, &s.baseline)
    );
    for g in &s.groups {
        let _ = writeln!(
            md,
            "## {}\n\n{}",
            g.group,
            label_table(&g.rows, &s.baseline)
        );
    }
    md
}

/// The heat map's cells: success (%) by group (rows) and label (columns).
pub fn success_grid(s: &SuiteSummary) -> (Vec<String>, Vec<String>, Vec<Vec<Option<f64>>>) {
    let labels: Vec<String> = s.overall.iter().map(|r| r.label.clone()).collect();
    let groups: Vec<String> = s.groups.iter().map(|g| g.group.clone()).collect();
    let cells = s
        .groups
        .iter()
        .map(|g| {
            labels
                .iter()
                .map(|l| {
                    g.rows
                        .iter()
                        .find(|r| &r.label == l && r.episodes > 0)
                        .map(|r| r.success_rate.value * 100.0)
                })
                .collect()
        })
        .collect();
    (groups, labels, cells)
}

/// One point of a sweep: (N, success %, person collisions %).
pub type SweepPoint = (f64, f64, f64);

/// A sweep: the groups named `PREFIX_N` (N a whole number, e.g. `factory_people_16`), at least
/// two of them, drawn as success and person collisions against N, one line per label.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The groups' common prefix.
    pub prefix: String,
    /// Per label, in order of first appearance: (N, success %, person collisions %), by N.
    pub lines: Vec<(String, Vec<SweepPoint>)>,
}

/// `PREFIX_N` split into the prefix and N.
fn sweep_point(group: &str) -> Option<(&str, f64)> {
    let (prefix, n) = group.rsplit_once('_')?;
    if prefix.is_empty() || n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    n.parse::<f64>().ok().map(|n| (prefix, n))
}

/// The suite's sweeps, in order of their first group.
pub fn sweeps(s: &SuiteSummary) -> Vec<Sweep> {
    let mut out: Vec<Sweep> = Vec::new();
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for g in &s.groups {
        if let Some((prefix, _)) = sweep_point(&g.group) {
            *counts.entry(prefix).or_default() += 1;
        }
    }
    for g in &s.groups {
        let Some((prefix, n)) = sweep_point(&g.group) else {
            continue;
        };
        if counts[prefix] < 2 {
            continue;
        }
        let sweep = match out.iter_mut().position(|w| w.prefix == prefix) {
            Some(i) => &mut out[i],
            None => {
                out.push(Sweep {
                    prefix: prefix.to_string(),
                    lines: Vec::new(),
                });
                out.last_mut().expect("just pushed")
            }
        };
        for r in g.rows.iter().filter(|r| r.episodes > 0) {
            let point = (
                n,
                r.success_rate.value * 100.0,
                r.person_collision_rate.value * 100.0,
            );
            match sweep.lines.iter_mut().find(|(l, _)| *l == r.label) {
                Some((_, points)) => points.push(point),
                None => sweep.lines.push((r.label.clone(), vec![point])),
            }
        }
    }
    for w in &mut out {
        for (_, points) in &mut w.lines {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_split_into_groups_labels_and_sweep_points() {
        assert_eq!(split_name("doorway.dwa"), Some(("doorway", "dwa")));
        assert_eq!(split_name("a.b.c"), Some(("a.b", "c")));
        assert_eq!(split_name("plain"), None);
        assert_eq!(split_name(".x"), None);
        assert_eq!(
            sweep_point("factory_people_16"),
            Some(("factory_people", 16.0))
        );
        assert_eq!(sweep_point("factory_people"), None);
        assert_eq!(sweep_point("circle_x3"), None);
    }
}
