//! The files written after the episodes: `summary.json`, `summary.md`, `failures.csv` and the
//! PNG plots (success and reward per arm with their intervals, trajectories over the floor map
//! like the paper's Figures 9 and 12). All of them derive from the plan and the rows.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use shopfloor_core::PluginSet;
use shopfloor_report::Table;
use shopfloor_report::plot::{Bar, PALETTE, Trajectory, bar_chart, floor_plot};
use shopfloor_report::stats::Interval;

use crate::batch::run_units_collect;
use crate::error::EvalError;
use crate::experiment::Prepared;
use crate::plan::{Plan, Shard, Unit};
use crate::results::Row;
pub use crate::summary::{Summary, summarize};

/// The failures file's name inside a results folder.
pub const FAILURES_CSV: &str = "failures.csv";

fn write(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    shopfloor_core::io::write_atomic(path, bytes).map_err(|e| EvalError::io(path, "writing", e))
}

/// What trajectory plots need: the runtime arms, the plugins and the worker count.
pub struct PlotContext<'a> {
    /// The arms.
    pub prepared: &'a Prepared,
    /// The plugins environments are built from.
    pub plugins: &'a PluginSet,
    /// Worker threads for the re-runs.
    pub jobs: usize,
}

/// Writes `summary.json`, `summary.md`, `failures.csv` and (with a plot context) the PNGs into
/// `out`.
pub fn finalize(
    plan: &Plan,
    rows: &[Row],
    out: &Path,
    shard: Option<Shard>,
    plots: Option<PlotContext<'_>>,
) -> Result<Summary, EvalError> {
    let summary = summarize(plan, rows, shard);
    let mut json = serde_json::to_string_pretty(&summary).expect("summaries serialise");
    json.push('\n');
    write(&out.join("summary.json"), json.as_bytes())?;
    write_failures(&out.join(FAILURES_CSV), rows)?;
    let pngs = match plots {
        Some(ctx) => write_plots(ctx.prepared, ctx.plugins, rows, out, &summary, ctx.jobs)?,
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
    let labels: BTreeSet<&String> = s.arms.iter().flat_map(|a| a.outcomes.keys()).collect();
    if !labels.is_empty() {
        let _ = writeln!(md, "## Outcomes\n");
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
        let _ = writeln!(md, "{t}");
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
    let _ = writeln!(md, "## Metrics (mean [95% CI])\n\n{t}");
    if !s.comparisons.is_empty() {
        let _ = writeln!(md, "## Differences (a - b, 95% CI)\n");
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
        let _ = writeln!(md, "{t}");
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

fn write_plots(
    prepared: &Prepared,
    plugins: &PluginSet,
    rows: &[Row],
    out: &Path,
    summary: &Summary,
    jobs: usize,
) -> Result<Vec<String>, EvalError> {
    let plan = &prepared.plan;
    let report = |p: &Path, e: anyhow::Error| EvalError::Report {
        path: p.display().to_string(),
        message: format!("{e:#}"),
    };
    let mut written = Vec::new();
    let arms: Vec<_> = summary.arms.iter().filter(|a| a.episodes > 0).collect();
    if arms.is_empty() {
        return Ok(written);
    }
    let path = out.join("success.png");
    let bars: Vec<Bar> = arms
        .iter()
        .map(|a| Bar {
            label: a.name.clone(),
            value: a.success_rate.value * 100.0,
            lo: a.success_rate.lo * 100.0,
            hi: a.success_rate.hi * 100.0,
        })
        .collect();
    bar_chart(
        &path,
        &format!("{}: success rate (95% Wilson CI)", plan.name),
        "success (%)",
        &bars,
    )
    .map_err(|e| report(&path, e))?;
    written.push("success.png".to_string());
    let path = out.join("reward.png");
    let bars: Vec<Bar> = arms
        .iter()
        .map(|a| Bar {
            label: a.name.clone(),
            value: a.reward.value,
            lo: a.reward.lo,
            hi: a.reward.hi,
        })
        .collect();
    bar_chart(
        &path,
        &format!("{}: mean episode reward (95% CI)", plan.name),
        "reward",
        &bars,
    )
    .map_err(|e| report(&path, e))?;
    written.push("reward.png".to_string());

    // Trajectories: re-run the first episodes of each arm (among these rows) with positions on.
    let k = plan.plots.trajectories;
    if k == 0 {
        return Ok(written);
    }
    let all_units = plan.units();
    let mut chosen: Vec<Vec<&Row>> = vec![Vec::new(); plan.arms.len()];
    let mut needed: BTreeSet<usize> = BTreeSet::new();
    let mut sorted: Vec<(usize, &Row)> = rows
        .iter()
        .filter_map(|r| {
            let arm = plan.arm_index(&r.key.arm)?;
            Some((plan.position(arm, r.key.seed, r.key.episode)?, r))
        })
        .collect();
    sorted.sort_by_key(|(p, _)| *p);
    for (pos, r) in sorted {
        let arm = plan.arm_index(&r.key.arm).expect("filtered above");
        if chosen[arm].len() < k {
            chosen[arm].push(r);
            let unit = all_units
                .iter()
                .find(|u| u.start <= pos && pos < u.start + u.len)
                .expect("every episode is in a unit");
            needed.insert(unit.index);
        }
    }
    let units: Vec<Unit> = needed.iter().map(|&i| all_units[i]).collect();
    let results = run_units_collect(prepared, plugins, &units, jobs, true)?;
    let episodes = plan.episodes();
    let mut by_position = std::collections::BTreeMap::new();
    for (u, rs) in units.iter().zip(results) {
        for (lane, r) in rs.into_iter().enumerate() {
            by_position.insert(u.start + lane, r);
        }
    }
    for (arm, a) in plan.arms.iter().enumerate() {
        if chosen[arm].is_empty() {
            continue;
        }
        let mut trajectories = Vec::new();
        for (i, row) in chosen[arm].iter().enumerate() {
            let pos = plan
                .position(arm, row.key.seed, row.key.episode)
                .expect("chosen rows are in the plan");
            let result = &by_position[&pos];
            let again = Row::from_result(plan.key(&episodes[pos]), result);
            if again.to_record(&plan.metrics) != row.to_record(&plan.metrics) {
                tracing::warn!(
                    "{}: re-running it for the trajectory plot gave a different row than episodes.csv",
                    row.key
                );
            }
            trajectories.push(Trajectory {
                points: result.trajectory.clone().unwrap_or_default(),
                colour: PALETTE[i % PALETTE.len()],
                failed: !result.success(),
            });
        }
        let name = format!("trajectories_{}.png", a.name);
        let path = out.join(&name);
        let title = format!(
            "{}: {} on {} (first {} episodes; x = failure)",
            a.name,
            a.policy,
            a.scenario_name,
            trajectories.len()
        );
        floor_plot(&path, &title, &prepared.arms[arm].map, &trajectories)
            .map_err(|e| report(&path, e))?;
        written.push(name);
    }
    Ok(written)
}
