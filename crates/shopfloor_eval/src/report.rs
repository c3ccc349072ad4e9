//! The files written after the episodes: `summary.json`, `summary.md`, `failures.csv` and the
//! PNG plots (success and reward per arm with their intervals, trajectories over the floor map
//! like the paper's Figures 9 and 12). All of them derive from the plan, the rows and the
//! trajectories the batch recorded ([`PlotData`]): the report runs no episode.

pub use shopfloor_report::paired::p_value;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use shopfloor_report::Table;
use shopfloor_report::plot::{Bar, PALETTE, Trajectory, bar_chart, floor_gallery, floor_plot};
use shopfloor_report::stats::Interval;

use crate::error::EvalError;
use crate::plan::{Plan, Shard};
use crate::results::Row;
pub use crate::summary::{Summary, summarize};
use crate::trajectories::PlotData;

/// The failures file's name inside a results folder.
pub const FAILURES_CSV: &str = "failures.csv";

fn write(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    shopfloor_core::io::write_atomic(path, bytes).map_err(|e| EvalError::io(path, "writing", e))
}

/// Writes `summary.json`, `summary.md`, `failures.csv` and (with plot data) the PNGs into
/// `out`.
pub fn finalize(
    plan: &Plan,
    rows: &[Row],
    out: &Path,
    shard: Option<Shard>,
    plots: Option<&PlotData<'_>>,
) -> Result<Summary, EvalError> {
    let summary = summarize(plan, rows, shard);
    let mut json = serde_json::to_string_pretty(&summary).expect("summaries serialise");
    json.push('\n');
    write(&out.join("summary.json"), json.as_bytes())?;
    write_failures(&out.join(FAILURES_CSV), rows)?;
    let pngs = match plots {
        Some(data) => write_plots(plan, data, out, &summary)?,
        None => Vec::new(),
    };
    write(
        &out.join("summary.md"),
        markdown(plan, &summary, &pngs).as_bytes(),
    )?;
    Ok(summary)
}

fn write_failures(path: &Path, rows: &[Row]) -> Result<(), EvalError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| EvalError::results(path, e.to_string());
    w.write_record([
        "key",
        "arm",
        "seed",
        "episode",
        "outcome",
        "gates_passed",
        "steps",
        "reward",
    ])
    .map_err(err)?;
    for r in rows.iter().filter(|r| r.failed()) {
        w.write_record([
            r.key.to_string(),
            r.key.arm.clone(),
            r.key.seed.to_string(),
            r.key.episode.to_string(),
            r.outcome.clone(),
            r.gates_passed.to_string(),
            r.steps.to_string(),
            format!("{}", r.reward),
        ])
        .map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| EvalError::results(path, e.to_string()))?;
    write(path, &bytes)
}

fn pct(i: &Interval) -> String {
    i.fmt_percent()
}

/// The Markdown report.
pub fn markdown(plan: &Plan, s: &Summary, pngs: &[String]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Evaluation: {}\n", s.experiment);
    if !s.description.is_empty() {
        let _ = writeln!(md, "{}\n", s.description);
    }
    let shard = s
        .shard
        .as_ref()
        .map(|x| format!(", shard {x}"))
        .unwrap_or_default();
    let _ = writeln!(
        md,
        "{} episodes ({} failed), shopfloor {}{shard}. Intervals are 95%: Wilson for rates, Student-t for means.\n",
        s.episodes, s.failures, s.shopfloor_version
    );
    if let Some(suite) = &s.suite {
        let _ = writeln!(md, "{}", crate::suite::markdown(suite));
    }
    let _ = writeln!(md, "## Arms\n");
    let mut t = Table::new([
        "arm",
        "scenario",
        "policy",
        "safety",
        "episodes",
        "success",
        "collisions",
        "misses",
        "timeouts",
        "reward",
        "steps",
    ]);
    for a in &s.arms {
        t.row([
            a.name.clone(),
            a.scenario.clone(),
            a.policy.clone(),
            a.safety.clone(),
            a.episodes.to_string(),
            pct(&a.success_rate),
            pct(&a.collision_rate),
            pct(&a.miss_rate),
            pct(&a.timeout_rate),
            a.reward.fmt(2),
            a.steps.fmt(1),
        ]);
    }
    let _ = writeln!(md, "{t}");
    let with_overrides: Vec<_> = plan
        .arms
        .iter()
        .filter(|a| !a.overrides.is_empty())
        .collect();
    if !with_overrides.is_empty() {
        let _ = writeln!(md, "Overrides:\n");
        for a in with_overrides {
            let list: Vec<String> = a
                .overrides
                .iter()
                .map(|(k, v)| format!("`{k}` = `{v}`"))
                .collect();
            let _ = writeln!(md, "- {}: {}", a.name, list.join(", "));
        }
        let _ = writeln!(md);
    }
    // A suite's tables above replace the per-arm sections (hundreds of arms wide).
    if s.suite.is_none() {
        per_arm_sections(&mut md, s);
    }
    let _ = writeln!(md, "## Files\n");
    let _ = writeln!(
        md,
        "- `episodes.csv`: one row per episode, with its replay key"
    );
    let _ = writeln!(
        md,
        "- `failures.csv`: the {} failed episodes; re-run one with `shopfloor replay KEY --from <this folder>`",
        s.failures
    );
    for p in pngs {
        let _ = writeln!(md, "- `{p}`");
    }
    md
}

/// The outcome, metric and difference tables of a plain (non-suite) evaluation.
fn per_arm_sections(md: &mut String, s: &Summary) {
    let labels: BTreeSet<&String> = s.arms.iter().flat_map(|a| a.outcomes.keys()).collect();
    if !labels.is_empty() {
        let _ = writeln!(*md, "## Outcomes\n");
        let mut t = Table::new(
            std::iter::once("arm".to_string()).chain(labels.iter().map(|l| l.to_string())),
        );
        for a in &s.arms {
            t.row(
                std::iter::once(a.name.clone()).chain(
                    labels
                        .iter()
                        .map(|l| a.outcomes.get(*l).copied().unwrap_or(0).to_string()),
                ),
            );
        }
        let _ = writeln!(*md, "{t}");
    }
    let mut t = Table::new(
        std::iter::once("metric".to_string()).chain(s.arms.iter().map(|a| a.name.clone())),
    );
    t.row(
        std::iter::once("gates passed".to_string())
            .chain(s.arms.iter().map(|a| a.gates_passed.fmt(2))),
    );
    t.row(
        std::iter::once("path length (m)".to_string())
            .chain(s.arms.iter().map(|a| a.path_length.fmt(1))),
    );
    let names: BTreeSet<&String> = s.arms.iter().flat_map(|a| a.metrics.keys()).collect();
    for name in names {
        t.row(std::iter::once(name.clone()).chain(s.arms.iter().map(
            |a| match a.metrics.get(name) {
                Some(m) if m.episodes > 0 => format!("{} (n={})", m.mean.fmt(3), m.episodes),
                _ => "-".into(),
            },
        )));
    }
    let _ = writeln!(*md, "## Metrics (mean [95% CI])\n\n{t}");
    if !s.comparisons.is_empty() {
        let _ = writeln!(*md, "## Differences (a - b, 95% CI)\n");
        let mut t = Table::new([
            "a",
            "b",
            "success rate",
            "collision rate",
            "reward",
            "steps",
        ]);
        for c in &s.comparisons {
            let pp = |i: &Interval| {
                format!(
                    "{:+.1} pp [{:+.1}, {:+.1}]",
                    i.value * 100.0,
                    i.lo * 100.0,
                    i.hi * 100.0
                )
            };
            t.row([
                c.a.clone(),
                c.b.clone(),
                pp(&c.success_rate),
                pp(&c.collision_rate),
                c.reward.fmt(2),
                c.steps.fmt(1),
            ]);
        }
        let _ = writeln!(*md, "{t}");
    }
    if let Some(t) = paired_table(s) {
        let _ = writeln!(
            *md,
            "## Paired differences (a - b over shared seeds)\n\n{t}"
        );
    }
}

/// The paired differences of the comparisons whose arms share seeds: each rate's difference
/// with Newcombe's paired 95% interval and McNemar's exact p-value, the mean reward's with the
/// paired t test's; `None` when no comparison is paired.
pub fn paired_table(s: &Summary) -> Option<Table> {
    let mut t = Table::new([
        "a",
        "b",
        "pairs",
        "success rate (p)",
        "person collisions a / b (p)",
        "collision rate (p)",
        "reward (p)",
    ]);
    let pp = |i: &Interval| {
        format!(
            "{:+.1} pp [{:+.1}, {:+.1}]",
            i.value * 100.0,
            i.lo * 100.0,
            i.hi * 100.0
        )
    };
    let mut any = false;
    for c in &s.comparisons {
        let Some(p) = &c.paired else { continue };
        any = true;
        let persons = &p.person_collision_rate;
        t.row([
            c.a.clone(),
            c.b.clone(),
            p.pairs.to_string(),
            format!(
                "{} ({})",
                pp(&p.success_rate.difference),
                p_value(p.success_rate.p_value)
            ),
            format!(
                "{} / {} ({})",
                persons.both + persons.a_only,
                persons.both + persons.b_only,
                p_value(persons.p_value)
            ),
            format!(
                "{} ({})",
                pp(&p.collision_rate.difference),
                p_value(p.collision_rate.p_value)
            ),
            format!(
                "{} ({})",
                p.reward.difference.fmt(2),
                p_value(p.reward.p_value)
            ),
        ]);
    }
    any.then_some(t)
}

/// A report file that could not be written: the error and its causes, outermost first.
fn report_error(path: &Path, e: &dyn std::error::Error) -> EvalError {
    let mut message = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        message = format!("{message}: {c}");
        cause = c.source();
    }
    EvalError::Report {
        path: path.display().to_string(),
        message,
    }
}

fn write_plots(
    plan: &Plan,
    data: &PlotData<'_>,
    out: &Path,
    summary: &Summary,
) -> Result<Vec<String>, EvalError> {
    let arms: Vec<_> = summary.arms.iter().filter(|a| a.episodes > 0).collect();
    if arms.is_empty() {
        return Ok(Vec::new());
    }
    let success: Vec<Bar> = arms
        .iter()
        .map(|a| Bar {
            label: a.name.clone(),
            value: a.success_rate.value * 100.0,
            lo: a.success_rate.lo * 100.0,
            hi: a.success_rate.hi * 100.0,
        })
        .collect();
    let reward: Vec<Bar> = arms
        .iter()
        .map(|a| Bar {
            label: a.name.clone(),
            value: a.reward.value,
            lo: a.reward.lo,
            hi: a.reward.hi,
        })
        .collect();
    let charts = [
        (
            "success.png",
            "success rate (95% Wilson CI)",
            "success (%)",
            success,
        ),
        (
            "reward.png",
            "mean episode reward (95% CI)",
            "reward",
            reward,
        ),
    ];
    let mut written = Vec::new();
    for (name, title, axis, bars) in charts {
        let path = out.join(name);
        bar_chart(&path, &format!("{}: {title}", plan.name), axis, &bars)
            .map_err(|e| report_error(&path, &e))?;
        written.push(name.to_string());
    }
    if let Some(suite) = &summary.suite {
        let (rows, columns, cells) = crate::suite::success_grid(suite);
        let name = "suite_success.png";
        let path = out.join(name);
        let title = format!("{}: success (%) by scenario and arm", plan.name);
        shopfloor_report::plot::heatmap(&path, &title, &rows, &columns, &cells)
            .map_err(|e| report_error(&path, &e))?;
        written.push(name.to_string());
        written.extend(write_sweeps(plan, suite, out)?);
    }
    written.extend(write_trajectory_plots(plan, data, out)?);
    Ok(written)
}

/// A suite's sweeps (groups named `PREFIX_N`): success and person collisions against N.
fn write_sweeps(
    plan: &Plan,
    suite: &crate::suite::SuiteSummary,
    out: &Path,
) -> Result<Vec<String>, EvalError> {
    use shopfloor_report::plot::{Line, line_chart};
    let mut written = Vec::new();
    for sweep in crate::suite::sweeps(suite) {
        for (what, axis, pick) in [
            ("success", "success (%)", 1usize),
            ("person_collisions", "person collisions (%)", 2),
        ] {
            let lines: Vec<Line> = sweep
                .lines
                .iter()
                .enumerate()
                .map(|(k, (label, points))| Line {
                    label: label.clone(),
                    points: points
                        .iter()
                        .map(|p| (p.0, if pick == 1 { p.1 } else { p.2 }))
                        .collect(),
                    colour: PALETTE[k % PALETTE.len()],
                    width: 2,
                })
                .collect();
            let name = format!("sweep_{}_{what}.png", sweep.prefix);
            let path = out.join(&name);
            let title = format!("{}: {} against {} N", plan.name, axis, sweep.prefix);
            line_chart(&path, &title, &format!("{}_N", sweep.prefix), axis, &lines)
                .map_err(|e| report_error(&path, &e))?;
            written.push(name);
        }
    }
    Ok(written)
}

/// One floor plot per arm of its plotted episodes (the first ones in plan order).
fn write_trajectory_plots(
    plan: &Plan,
    data: &PlotData<'_>,
    out: &Path,
) -> Result<Vec<String>, EvalError> {
    let mut written = Vec::new();
    for (arm, a) in plan.arms.iter().enumerate() {
        let episodes = data.trajectories.arm(arm);
        if episodes.is_empty() {
            continue;
        }
        let trajectories: Vec<Trajectory> = episodes
            .iter()
            .enumerate()
            .map(|(i, e)| Trajectory {
                points: e.points.clone(),
                colour: PALETTE[i % PALETTE.len()],
                failed: !e.success,
            })
            .collect();
        let name = format!("trajectories_{}.png", a.name);
        let path = out.join(&name);
        if let Some(scenario) = data.scenarios.get(arm).filter(|s| s.is_distribution()) {
            // Every episode ran in its own drawn world: one panel each.
            let mut panels = Vec::new();
            for (e, t) in episodes.iter().zip(trajectories) {
                let world = scenario
                    .draw_world(e.seed, e.episode)
                    .map_err(|err| report_error(&path, &err))?;
                let caption = format!(
                    "seed {} episode {}: {}",
                    e.seed,
                    e.episode,
                    if e.success { "success" } else { "failure" }
                );
                panels.push((
                    caption,
                    shopfloor_core::floor_map::FloorMap::from_scenario(&world),
                    vec![t],
                ));
            }
            let title = format!(
                "{}: {} on worlds drawn from {} (x = failure)",
                a.name, a.policy, a.scenario_name
            );
            floor_gallery(&path, &title, &panels, 4).map_err(|e| report_error(&path, &e))?;
            written.push(name);
            continue;
        }
        let title = format!(
            "{}: {} on {} (first {} episodes; x = failure)",
            a.name,
            a.policy,
            a.scenario_name,
            trajectories.len()
        );
        floor_plot(&path, &title, data.maps[arm], &trajectories)
            .map_err(|e| report_error(&path, &e))?;
        written.push(name);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    /// The clause reads as a sentence at every size (it once printed `p = < 0.0001`).
    #[test]
    fn p_values_read_as_clauses() {
        assert_eq!(super::p_value(0.5), "p = 0.500");
        assert_eq!(super::p_value(0.0042), "p = 0.0042");
        assert_eq!(super::p_value(1e-6), "p < 0.0001");
    }
}
