//! Learning experiments: several arms (fusion strategy × algorithm) trained with the same seeds
//! and budget on one scenario, summarised like the paper's Table 2 (success rate during
//! training, global reward average) plus greedy success over seeded evaluation episodes after
//! training, as Markdown, JSON and one PNG of the learning curves.
//!
//! A finished arm (its run folder has `summary.json` and a checkpoint with the same config) is
//! reused, and an unfinished one is resumed, so an interrupted experiment picks up where it
//! stopped.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shopfloor_core::PluginSet;
use shopfloor_core::scenario::Scenario;
use shopfloor_report::Table;
use shopfloor_report::stats::mean_interval;

use crate::checkpoint;
use crate::config::{Algo, ConfigError, TrainConfig};
use crate::evaluate::EvalSummary;
use crate::metrics::EpisodeRow;
use crate::net::FusionRegistry;
use crate::train::{SelectedParams, TrainError, TrainOptions, TrainSummary, train};

/// One arm of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// Row label (`Late Fusion DDQN`).
    pub label: String,
    /// Fusion strategy.
    pub fusion: String,
    /// Algorithm (default Ddqn).
    #[serde(default = "ddqn")]
    pub algo: Algo,
}

fn ddqn() -> Algo {
    Algo::Ddqn
}

/// An experiment file (`experiments/table2.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// Name, used for output file names.
    pub name: String,
    /// Scenario path or bundled name.
    pub scenario: String,
    /// Training seeds; every arm trains once per seed.
    pub seeds: Vec<u64>,
    /// The arms.
    pub arms: Vec<Arm>,
    /// The training config every arm shares (its `fusion`, `algo` and `seed` are set per run).
    #[serde(default)]
    pub train: TrainConfig,
    /// Runs trained at the same time (each on one math thread).
    #[serde(default = "one")]
    pub jobs: usize,
    /// Scenario fields to override for every arm, by path, as in evaluation experiments:
    /// `{"observation.image": true, "sensors.camera.enabled": true}`.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub overrides: std::collections::BTreeMap<String, ron::Value>,
}

fn one() -> usize {
    1
}

impl Experiment {
    /// The experiment's scenario: `base` (what `scenario` names) with the `overrides` applied
    /// and validated; the error names the override.
    pub fn apply_overrides(&self, base: &Scenario) -> Result<Scenario, String> {
        if self.overrides.is_empty() {
            return Ok(base.clone());
        }
        let pairs: Vec<(String, String)> = self
            .overrides
            .iter()
            .map(|(k, v)| (k.clone(), ron::to_string(v).unwrap_or_default()))
            .collect();
        let s = shopfloor_core::scenario::overrides::apply_ron_overrides(base, &pairs)
            .map_err(|e| format!("overrides: {e}"))?;
        let issues = shopfloor_core::scenario::validate(&s);
        if issues.is_empty() {
            Ok(s)
        } else {
            let listed: Vec<String> = issues.iter().map(|i| i.to_string()).collect();
            Err(format!(
                "with the overrides the scenario is invalid: {}",
                listed.join("; ")
            ))
        }
    }

    /// Reads and validates an experiment file.
    pub fn from_path(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ConfigError::Io {
            origin: origin.clone(),
            source,
        })?;
        let text = shopfloor_core::ron_file::utf8_text(bytes, &origin)?;
        Self::from_ron_str(&text, &origin)
    }

    /// Parses and validates experiment text.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let e: Experiment =
            shopfloor_core::ron_file::parse_ron(&ron::Options::default(), text, origin)?;
        let mut issues: Vec<String> = e
            .train
            .issues()
            .into_iter()
            .map(|i| format!("train.{i}"))
            .collect();
        if e.seeds.is_empty() {
            issues.push("seeds: give at least one".into());
        }
        if e.arms.is_empty() {
            issues.push("arms: give at least one".into());
        }
        if e.jobs == 0 {
            issues.push("jobs: must be at least 1".into());
        }
        for (i, a) in e.arms.iter().enumerate() {
            if e.arms[..i].iter().any(|b| b.label == a.label) {
                issues.push(format!("arms[{i}].label: `{}` is used twice", a.label));
            }
        }
        if issues.is_empty() {
            Ok(e)
        } else {
            Err(ConfigError::Invalid {
                origin: origin.to_string(),
                issues,
            })
        }
    }

    /// The config of one run.
    pub fn run_config(&self, arm: &Arm, seed: u64) -> TrainConfig {
        TrainConfig {
            fusion: arm.fusion.clone(),
            algo: arm.algo,
            seed,
            ..self.train.clone()
        }
    }
}

/// One finished run of an arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The arm's label.
    pub label: String,
    /// The seed.
    pub seed: u64,
    /// Its run folder.
    pub dir: PathBuf,
    /// The training summary.
    pub summary: TrainSummary,
}

/// An arm over its seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmResult {
    /// The arm.
    pub arm: Arm,
    /// Success rate during training, mean over seeds (paper Table 2).
    pub training_success_rate: f64,
    /// Student-t 95% interval of the training success rate across seeds, clipped to [0, 1]
    /// (the mean itself with one seed).
    pub training_success_ci: (f64, f64),
    /// Global reward average during training, mean over seeds (paper Table 2).
    pub global_reward_average: f64,
    /// Student-t 95% interval of the global reward average across seeds.
    pub global_reward_ci: (f64, f64),
    /// Greedy evaluation successes / episodes after training, pooled over seeds.
    pub eval_success_rate: Option<f64>,
    /// Pooled greedy successes.
    pub eval_successes: u64,
    /// Pooled greedy episodes.
    pub eval_episodes: u64,
    /// Wilson 95% interval of the pooled greedy success rate.
    pub eval_success_ci: Option<(f64, f64)>,
    /// Mean greedy reward, mean over seeds.
    pub eval_mean_reward: Option<f64>,
    /// Runs whose result is the parameters of their best validation (`eval.keep_best`).
    #[serde(default)]
    pub best_selected: usize,
    /// Pooled greedy test successes of the *last* parameters of each run (the selected ones
    /// where the last were selected), for comparison with the selection.
    #[serde(default)]
    pub last_eval_successes: u64,
    /// Pooled greedy test episodes of the last parameters.
    #[serde(default)]
    pub last_eval_episodes: u64,
    /// Environment steps per run.
    pub env_steps: u64,
    /// Gradient updates per run (mean over seeds).
    pub updates: f64,
    /// Training wall time per run, seconds (mean over seeds; 0 for reused runs).
    pub wall_seconds: f64,
    /// The runs.
    pub runs: Vec<RunResult>,
}

/// The report of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentReport {
    /// Experiment name.
    pub name: String,
    /// Scenario name and hash.
    pub scenario: (String, String),
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The shared training config.
    pub train: TrainConfig,
    /// One entry per arm, in file order.
    pub arms: Vec<ArmResult>,
}

impl ExperimentReport {
    /// The Markdown table.
    pub fn to_markdown(&self) -> String {
        let selection = self.arms.iter().any(|a| a.best_selected > 0);
        let mut header = vec![
            "Proposal",
            "Success Rate (%)",
            "Global Reward Average",
            if selection {
                "Greedy success, best validation (95% CI)"
            } else {
                "Greedy success after training (95% CI)"
            },
            "Greedy mean reward",
        ];
        if selection {
            header.push("Greedy success, last parameters");
        }
        header.extend(["Env steps", "Updates"]);
        let mut t = Table::new(header);
        let seeds = self.seeds.len();
        for a in &self.arms {
            let greedy = match (a.eval_success_rate, a.eval_success_ci) {
                (Some(r), Some((lo, hi))) => format!(
                    "{:.0}% ({}/{}, {:.0}-{:.0}%)",
                    r * 100.0,
                    a.eval_successes,
                    a.eval_episodes,
                    lo * 100.0,
                    hi * 100.0
                ),
                _ => "-".into(),
            };
            let mut row = vec![
                a.arm.label.clone(),
                with_ci(
                    a.training_success_rate,
                    a.training_success_ci,
                    100.0,
                    1,
                    seeds,
                ),
                with_ci(a.global_reward_average, a.global_reward_ci, 1.0, 2, seeds),
                greedy,
                a.eval_mean_reward.map_or("-".into(), |r| format!("{r:.2}")),
            ];
            if selection {
                row.push(if a.last_eval_episodes > 0 {
                    format!(
                        "{:.0}% ({}/{})",
                        a.last_eval_successes as f64 / a.last_eval_episodes as f64 * 100.0,
                        a.last_eval_successes,
                        a.last_eval_episodes
                    )
                } else {
                    "-".into()
                });
            }
            row.extend([a.env_steps.to_string(), format!("{:.0}", a.updates)]);
            t.row(row);
        }
        format!(
            "# {} on {} (seeds {:?})\n\nSuccess rate and global reward average are over all training \
             episodes (exploration included), as in the paper's Table 2, as the mean over seeds with \
             its Student-t 95% interval across seeds when there are several; greedy success is over \
             {} evaluation episodes per seed after training.{}\n\n{}\n",
            self.name,
            self.scenario.0,
            self.seeds,
            self.train.eval.final_episodes,
            if selection {
                format!(
                    " The evaluated parameters are each run's best periodic evaluation on {} \
                     validation episodes of seed {} (eval.keep_best), never chosen on the test \
                     episodes of seed {}; the last parameters' test success is shown for comparison.",
                    self.train.eval.episodes, self.train.eval.validation_seed, self.train.eval.seed
                )
            } else {
                String::new()
            },
            t.to_markdown()
        )
    }
}

/// `value` (scaled), with `[lo, hi]` across seeds when there are several.
fn with_ci(value: f64, (lo, hi): (f64, f64), scale: f64, digits: usize, seeds: usize) -> String {
    if seeds > 1 {
        format!(
            "{:.d$} [{:.d$}, {:.d$}]",
            value * scale,
            lo * scale,
            hi * scale,
            d = digits
        )
    } else {
        format!("{:.d$}", value * scale, d = digits)
    }
}

/// Why an experiment failed.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A run failed.
    #[error("run `{label}` seed {seed}: {source}")]
    Run {
        /// The arm.
        label: String,
        /// The seed.
        seed: u64,
        /// The cause.
        source: Box<TrainError>,
    },
    /// An output file could not be written.
    #[error("{0}")]
    Output(String),
    /// `run_cell` was given an index past the last cell.
    #[error("cell {index} does not exist: the experiment has {count} cells (0..{count})")]
    NoCell {
        /// The index asked for.
        index: usize,
        /// How many cells there are.
        count: usize,
    },
    /// `collect_experiment` found cells without a finished run.
    #[error("{}", missing_message(out, cells))]
    Missing {
        /// The experiment's output folder.
        out: PathBuf,
        /// The cells without a finished run.
        cells: Vec<Cell>,
    },
}

fn missing_message(out: &Path, cells: &[Cell]) -> String {
    let list: Vec<String> = cells
        .iter()
        .map(|c| {
            format!(
                "cell {} ({} seed {}: {})",
                c.index,
                c.label,
                c.seed,
                out.join(&c.dir_name).display()
            )
        })
        .collect();
    format!(
        "{} of the experiment's runs have not finished: {}",
        cells.len(),
        list.join(", ")
    )
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect::<String>()
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// A finished run in `dir` trained with exactly `cfg`, if there is one.
fn finished_run(dir: &Path, cfg: &TrainConfig) -> Option<TrainSummary> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let mut summary: TrainSummary = serde_json::from_str(&text).ok()?;
    let ck = checkpoint::read(dir).ok()?;
    if &ck.meta.config != cfg || summary.env_steps != cfg.total_steps || summary.interrupted {
        return None;
    }
    summary.episode_rewards = read_rewards(dir).ok()?;
    // The figures of the invocation that trained it, which a resumed run has other values of:
    // not part of the result, so a collected report is the same after kills and resumes.
    summary.wall_seconds = 0.0;
    summary.steps_per_second = 0.0;
    summary.phase_seconds = Default::default();
    summary.resumed_from = None;
    Some(summary)
}

fn read_rewards(dir: &Path) -> Result<Vec<f64>, String> {
    let mut rdr = csv::Reader::from_path(dir.join("episodes.csv")).map_err(|e| e.to_string())?;
    rdr.deserialize::<EpisodeRow>()
        .map(|r| r.map(|r| r.reward).map_err(|e| e.to_string()))
        .collect()
}

/// One (arm, seed) run of an experiment: the unit a cluster job array runs per task.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Cell {
    /// Position in [`Experiment::cells`] (arm-major: arm `a`, seed `s` is `a * seeds + s`).
    pub index: usize,
    /// Index of the arm in the file.
    pub arm: usize,
    /// The arm's label.
    pub label: String,
    /// The training seed.
    pub seed: u64,
    /// The run folder's name under the experiment's output folder (`late-fusion-ddqn-s0`).
    pub dir_name: String,
}

impl Experiment {
    /// Every arm × seed run, arm-major, in the order the report lists them.
    pub fn cells(&self) -> Vec<Cell> {
        self.arms
            .iter()
            .enumerate()
            .flat_map(|(a, arm)| self.seeds.iter().map(move |&seed| (a, arm, seed)))
            .enumerate()
            .map(|(index, (arm, a, seed))| Cell {
                index,
                arm,
                label: a.label.clone(),
                seed,
                dir_name: format!("{}-s{seed}", slug(&a.label)),
            })
            .collect()
    }
}

/// Trains (or reuses) one run; an unfinished run folder is resumed.
fn run_cell_in(
    exp: &Experiment,
    cell: &Cell,
    scenario: &Scenario,
    plugins: &PluginSet,
    registry: &FusionRegistry,
    out: &Path,
    progress: bool,
) -> Result<RunResult, ExperimentError> {
    let arm = &exp.arms[cell.arm];
    let seed = cell.seed;
    let cfg = exp.run_config(arm, seed);
    let dir = out.join(&cell.dir_name);
    let summary = match finished_run(&dir, &cfg) {
        Some(s) => {
            tracing::info!(
                "{}: reusing the finished run in {}",
                arm.label,
                dir.display()
            );
            s
        }
        None => {
            let opts = TrainOptions {
                out_dir: dir.clone(),
                resume: dir.join(checkpoint::CHECKPOINT_FILE).exists(),
                progress,
                label: format!("{} s{seed}", arm.label),
                interrupt_at: None,
            };
            train(scenario, plugins, &cfg, registry, &opts).map_err(|source| {
                ExperimentError::Run {
                    label: arm.label.clone(),
                    seed,
                    source: Box::new(source),
                }
            })?
        }
    };
    Ok(RunResult {
        label: arm.label.clone(),
        seed,
        dir,
        summary,
    })
}

/// Trains (or reuses) only run `index` of [`Experiment::cells`] into `out/<cell dir_name>`:
/// what one task of a cluster job array does. [`collect_experiment`] builds the report once
/// every cell has finished.
pub fn run_cell(
    exp: &Experiment,
    index: usize,
    scenario: &Scenario,
    plugins: &PluginSet,
    registry: &FusionRegistry,
    out: &Path,
    progress: bool,
) -> Result<RunResult, ExperimentError> {
    let cells = exp.cells();
    let cell = cells.get(index).ok_or(ExperimentError::NoCell {
        index,
        count: cells.len(),
    })?;
    run_cell_in(exp, cell, scenario, plugins, registry, out, progress)
}

/// Runs (or reuses) every arm × seed under `out` and writes `NAME.md`, `NAME.json` and
/// `NAME_learning_curves.png` there.
pub fn run_experiment(
    exp: &Experiment,
    scenario: &Scenario,
    plugins: &PluginSet,
    registry: &FusionRegistry,
    out: &Path,
    progress: bool,
) -> Result<ExperimentReport, ExperimentError> {
    let cells = exp.cells();
    let progress = progress && exp.jobs == 1;
    let run_one = |c: &Cell| run_cell_in(exp, c, scenario, plugins, registry, out, progress);
    let results: Vec<Result<RunResult, ExperimentError>> = if exp.jobs > 1 && cells.len() > 1 {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(exp.jobs)
            .build()
            .map_err(|e| ExperimentError::Output(format!("cannot start {} jobs: {e}", exp.jobs)))?;
        use rayon::prelude::*;
        pool.install(|| cells.par_iter().map(run_one).collect())
    } else {
        cells.iter().map(run_one).collect()
    };
    let mut runs = Vec::with_capacity(results.len());
    for r in results {
        runs.push(r?);
    }
    write_report(exp, scenario, runs, out)
}

/// Builds the report of an experiment whose runs were trained elsewhere (one cluster task per
/// cell, [`run_cell`]) from their run folders under `out`, and writes `NAME.md`, `NAME.json`
/// and `NAME_learning_curves.png` there, as [`run_experiment`] would have. Trains nothing: a
/// cell without a finished run (same config, full budget) is an error that lists them all.
pub fn collect_experiment(
    exp: &Experiment,
    scenario: &Scenario,
    out: &Path,
) -> Result<ExperimentReport, ExperimentError> {
    let mut runs = Vec::new();
    let mut missing = Vec::new();
    for cell in exp.cells() {
        let arm = &exp.arms[cell.arm];
        let dir = out.join(&cell.dir_name);
        match finished_run(&dir, &exp.run_config(arm, cell.seed)) {
            Some(summary) => runs.push(RunResult {
                label: cell.label.clone(),
                seed: cell.seed,
                dir,
                summary,
            }),
            None => missing.push(cell),
        }
    }
    if !missing.is_empty() {
        return Err(ExperimentError::Missing {
            out: out.to_path_buf(),
            cells: missing,
        });
    }
    write_report(exp, scenario, runs, out)
}

/// The report of `runs`, written under `out` as `NAME.md`, `NAME.json` and
/// `NAME_learning_curves.png`.
fn write_report(
    exp: &Experiment,
    scenario: &Scenario,
    runs: Vec<RunResult>,
    out: &Path,
) -> Result<ExperimentReport, ExperimentError> {
    let arms: Vec<ArmResult> = exp
        .arms
        .iter()
        .map(|arm| arm_result(exp, arm, &runs))
        .collect();
    let report = ExperimentReport {
        name: exp.name.clone(),
        scenario: (scenario.name.clone(), scenario.content_hash()),
        seeds: exp.seeds.clone(),
        train: exp.train.clone(),
        arms,
    };
    let write = |name: String, bytes: &[u8]| {
        let p = out.join(name);
        shopfloor_core::io::write_atomic(&p, bytes)
            .map_err(|e| ExperimentError::Output(format!("{}: {e}", p.display())))
    };
    write(format!("{}.md", exp.name), report.to_markdown().as_bytes())?;
    let mut json = serde_json::to_string_pretty(&report).expect("reports serialise");
    json.push('\n');
    write(format!("{}.json", exp.name), json.as_bytes())?;
    write_learning_curves(exp, &report, out)?;
    Ok(report)
}

/// `arm`'s result over its runs among `runs`.
fn arm_result(exp: &Experiment, arm: &Arm, runs: &[RunResult]) -> ArmResult {
    let rs: Vec<RunResult> = runs
        .iter()
        .filter(|r| r.label == arm.label)
        .cloned()
        .collect();
    let n = rs.len().max(1) as f64;
    let evals: Vec<&EvalSummary> = rs
        .iter()
        .filter_map(|r| r.summary.final_eval.as_ref())
        .collect();
    let (succ, eps) = pooled(evals.iter().copied());
    let ci = (eps > 0).then(|| {
        let w = shopfloor_report::stats::wilson(succ, eps);
        (w.lo, w.hi)
    });
    let (last_succ, last_eps) = pooled(rs.iter().filter_map(|r| {
        r.summary
            .final_eval_last
            .as_ref()
            .or(r.summary.final_eval.as_ref())
    }));
    let over_seeds = |f: fn(&TrainSummary) -> f64| {
        let i = mean_interval(&rs.iter().map(|r| f(&r.summary)).collect::<Vec<_>>());
        (i.lo, i.hi)
    };
    ArmResult {
        arm: arm.clone(),
        training_success_rate: rs
            .iter()
            .map(|r| r.summary.training_success_rate)
            .sum::<f64>()
            / n,
        // A rate's t interval can leave [0, 1] with few seeds; the rate cannot.
        training_success_ci: {
            let (lo, hi) = over_seeds(|s| s.training_success_rate);
            (lo.max(0.0), hi.min(1.0))
        },
        global_reward_average: rs
            .iter()
            .map(|r| r.summary.training_mean_reward)
            .sum::<f64>()
            / n,
        global_reward_ci: over_seeds(|s| s.training_mean_reward),
        eval_success_rate: (eps > 0).then(|| succ as f64 / eps as f64),
        eval_successes: succ,
        eval_episodes: eps,
        eval_success_ci: ci,
        eval_mean_reward: (!evals.is_empty())
            .then(|| mean_interval(&evals.iter().map(|e| e.mean_reward).collect::<Vec<_>>()).value),
        best_selected: rs
            .iter()
            .filter(|r| r.summary.selected == SelectedParams::Best)
            .count(),
        last_eval_successes: last_succ,
        last_eval_episodes: last_eps,
        env_steps: exp.train.total_steps,
        updates: rs.iter().map(|r| r.summary.updates as f64).sum::<f64>() / n,
        wall_seconds: rs.iter().map(|r| r.summary.wall_seconds).sum::<f64>() / n,
        runs: rs,
    }
}

/// Greedy (successes, episodes) pooled over `evals`.
fn pooled<'a>(evals: impl Iterator<Item = &'a EvalSummary>) -> (u64, u64) {
    evals.fold((0, 0), |(s, e), x| (s + x.successes, e + x.episodes))
}

/// Plots the training rewards of each arm's first run into `out/NAME_learning_curves.png`.
fn write_learning_curves(
    exp: &Experiment,
    report: &ExperimentReport,
    out: &Path,
) -> Result<(), ExperimentError> {
    let curves: Vec<(String, Vec<f64>)> = report
        .arms
        .iter()
        .filter_map(|a| {
            let r = a.runs.first()?;
            Some((
                format!("{} (seed {})", a.arm.label, r.seed),
                r.summary.episode_rewards.clone(),
            ))
        })
        .collect();
    let png = out.join(format!("{}_learning_curves.png", exp.name));
    shopfloor_report::plot::learning_curves(
        &png,
        &format!("{}: rewards per training episode", exp.name),
        &curves,
        exp.train.log_window,
    )
    .map_err(|e| ExperimentError::Output(format!("{}: {e:#}", png.display())))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_checks() {
        let e = Experiment::from_ron_str(
            "(name: \"t\", scenario: \"corridor\", seeds: [0, 1], arms: [(label: \"L\", fusion: \"late\")], train: (total_steps: 100))",
            "t.ron",
        )
        .unwrap();
        assert_eq!(e.arms[0].algo, Algo::Ddqn);
        assert_eq!(e.run_config(&e.arms[0], 1).seed, 1);
        let err = Experiment::from_ron_str(
            "(name: \"t\", scenario: \"c\", seeds: [], arms: [(label: \"L\", fusion: \"late\"), (label: \"L\", fusion: \"pure\")])",
            "t.ron",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("seeds") && err.contains("arms[1].label"),
            "{err}"
        );
        assert_eq!(slug("Late Fusion DDQN"), "late-fusion-ddqn");
    }

    #[test]
    fn cells_are_arm_major() {
        let e = Experiment::from_ron_str(
            "(name: \"t\", scenario: \"corridor\", seeds: [5, 7], arms: [(label: \"Late\", fusion: \"late\"), (label: \"Pure DQN\", fusion: \"pure\", algo: Dqn)])",
            "t.ron",
        )
        .unwrap();
        let cells = e.cells();
        let got: Vec<(usize, usize, u64, &str)> = cells
            .iter()
            .map(|c| (c.index, c.arm, c.seed, c.dir_name.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                (0, 0, 5, "late-s5"),
                (1, 0, 7, "late-s7"),
                (2, 1, 5, "pure-dqn-s5"),
                (3, 1, 7, "pure-dqn-s7")
            ]
        );
        assert_eq!(with_ci(0.5, (0.25, 0.75), 100.0, 1, 2), "50.0 [25.0, 75.0]");
        assert_eq!(with_ci(0.5, (0.5, 0.5), 100.0, 1, 1), "50.0");
    }
}
