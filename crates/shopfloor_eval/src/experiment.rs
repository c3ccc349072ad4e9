//! Experiment files (`experiments/*.ron`): arms, each a scenario, a policy, a safety setting and
//! optional overrides of scenario fields, run over a list or range of seeds. Loading parses with
//! errors that name the file, line and column, then checks every arm (scenario, overrides,
//! environment, policy, checkpoint and detector files) before any episode runs.
//!
//! ```ron
//! (
//!     name: "baselines",
//!     seeds: Range(start: 0, end: 20),
//!     episodes_per_seed: 1,
//!     arms: [
//!         (name: "scripted", scenario: "factory", policy: "scripted"),
//!         (name: "random", scenario: "factory", policy: "random"),
//!         (name: "people", scenario: "factory_people", policy: "scripted", safety: Oracle,
//!          overrides: {"people.count": 5}),
//!     ],
//! )
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ron::extensions::Extensions;
use ron::value::RawValue;
use serde::{Deserialize, Serialize};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::scenario::{SafetyMode, Scenario};
use shopfloor_core::{Env, EnvError, PluginSet};

use crate::error::EvalError;
use crate::files::{
    check_files, file_digests, pin_detector, policy_display, policy_restore, portable_ron,
    restore_paths, safety_label, scenario_display,
};
use crate::key::valid_arm_name;
use crate::manifest::Manifest;
use crate::paths::absolute;
use crate::plan::{ArmPlan, Plan, PlotSettings};
use crate::policies::{PolicyFactory, PolicyRequest, PolicyResolver};
use crate::results::{DEFAULT_METRICS, FIXED_COLUMNS};
use shopfloor_core::scenario::overrides::{OverrideError, apply_ron_overrides};

/// Seeds of an experiment or arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Seeds {
    /// These seeds, in this order.
    List(Vec<u64>),
    /// Seeds `start..end` (end excluded).
    Range {
        /// First seed.
        start: u64,
        /// One past the last seed.
        end: u64,
    },
}

impl Seeds {
    fn resolve(&self, origin: &str, field: &str) -> Result<Vec<u64>, EvalError> {
        let invalid = |message: String| EvalError::Invalid {
            origin: origin.to_string(),
            field: field.to_string(),
            message,
        };
        let seeds: Vec<u64> = match self {
            Seeds::List(v) => v.clone(),
            Seeds::Range { start, end } => {
                if end <= start {
                    return Err(invalid(format!(
                        "the range {start}..{end} is empty (end is excluded)"
                    )));
                }
                if end - start > 10_000_000 {
                    return Err(invalid(format!(
                        "{} seeds is more than 10 million",
                        end - start
                    )));
                }
                (*start..*end).collect()
            }
        };
        if seeds.is_empty() {
            return Err(invalid("no seeds listed".into()));
        }
        // A range has no duplicates; checking one of 10 million seeds took seconds.
        let mut seen = BTreeSet::new();
        if matches!(self, Seeds::List(_))
            && let Some(dup) = seeds.iter().find(|s| !seen.insert(**s))
        {
            return Err(invalid(format!(
                "seed {dup} is listed twice (every episode must be unique)"
            )));
        }
        Ok(seeds)
    }
}

/// The safety setting of an arm: the scenario's own, or one that replaces its `safety.mode`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub enum SafetySetting {
    /// Keep the scenario's `safety` section (default).
    #[default]
    Scenario,
    /// No arbiter.
    Off,
    /// The ground-truth detector (ablation).
    Oracle,
    /// A trained detector checkpoint.
    Detector(String),
}

/// An arm as written in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmFile {
    /// Name: letters, digits, `_`, `-`, `.` (it appears in replay keys and file names).
    pub name: String,
    /// Scenario file or bundled name (default `factory`).
    #[serde(default = "default_scenario")]
    pub scenario: String,
    /// Policy spec ([`crate::spec::PolicySpec`]): `scripted` (default), `random`,
    /// `checkpoint:PATH` (a checkpoint file, or a run folder: its kept parameters).
    #[serde(default = "default_policy")]
    pub policy: String,
    /// Safety setting (default: the scenario's).
    #[serde(default)]
    pub safety: SafetySetting,
    /// Scenario fields to override, by path: `{"people.count": 3}`.
    #[serde(default)]
    pub overrides: BTreeMap<String, Box<RawValue>>,
    /// Seeds for this arm instead of the experiment's.
    #[serde(default)]
    pub seeds: Option<Seeds>,
    /// Episodes per seed for this arm instead of the experiment's.
    #[serde(default)]
    pub episodes_per_seed: Option<u64>,
}

fn default_scenario() -> String {
    "factory".into()
}
fn default_policy() -> String {
    "scripted".into()
}

/// An experiment file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Name for reports (default: the file name without `.ron`).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Seeds every arm runs (unless the arm lists its own).
    pub seeds: Seeds,
    /// Episodes `0..episodes_per_seed` of each seed (default 1).
    #[serde(default = "one")]
    pub episodes_per_seed: u64,
    /// The arms.
    pub arms: Vec<ArmFile>,
    /// The arm others are compared with (default: the first).
    #[serde(default)]
    pub baseline: Option<String>,
    /// Episode metrics written as their own CSV columns (default [`DEFAULT_METRICS`]); other
    /// metrics go to the `extra` column.
    #[serde(default)]
    pub metrics: Option<Vec<String>>,
    /// Lanes per unit for policies that batch inference (default 8).
    #[serde(default = "default_batch")]
    pub batch_size: usize,
    /// Plot settings.
    #[serde(default)]
    pub plots: PlotSettings,
    /// A benchmark suite: every arm is named `GROUP.LABEL` (a group per scenario), each is
    /// compared with the arm labelled this in its own group (paired over shared seeds), and
    /// the report has a table per group and one overall table per label.
    #[serde(default)]
    pub group_baseline: Option<String>,
}

fn one() -> u64 {
    1
}
fn default_batch() -> usize {
    8
}

/// A runtime arm: the plan's arm with its scenario, map and policy factory.
pub struct PreparedArm {
    /// The resolved scenario.
    pub scenario: Scenario,
    /// Its floor map.
    pub map: FloorMap,
    /// Its policy factory.
    pub factory: Arc<dyn PolicyFactory>,
}

/// An experiment ready to run: the plan and every arm checked.
pub struct Prepared {
    /// The plan (what the manifest stores).
    pub plan: Plan,
    /// The experiment file: absolute for [`load_experiment`] (the plan's relative paths are
    /// relative to its folder), as given to [`prepare`].
    pub experiment: String,
    /// The arms, in plan order.
    pub arms: Vec<PreparedArm>,
}

impl Prepared {
    /// Builds an environment for arm `arm`.
    pub fn build_env(&self, plugins: &PluginSet, arm: usize) -> Result<Env, EnvError> {
        plugins.build(self.arms[arm].scenario.clone())
    }
}

/// Parses an experiment file's text; `origin` names it in errors.
pub fn parse_experiment(text: &str, origin: &str) -> Result<ExperimentFile, EvalError> {
    let options = ron::Options::default().with_default_extension(Extensions::IMPLICIT_SOME);
    Ok(shopfloor_core::ron_file::parse_ron(&options, text, origin)?)
}

/// Builds an arm's environment, policy factory and file digests by display path (shared by
/// experiment files and manifests); a detector must be pinned already.
fn finish_arm(
    scenario: Scenario,
    spec: &str,
    base_dir: &Path,
    plugins: &PluginSet,
    policies: &dyn PolicyResolver,
    invalid: &dyn Fn(&str, String) -> EvalError,
) -> Result<(PreparedArm, BTreeMap<String, String>), EvalError> {
    let env = plugins
        .build(scenario.clone())
        .map_err(|e| invalid("", e.to_string()))?;
    let map = env.floor_map().clone();
    let fusions = policies.fusions();
    let factory = policies
        .resolve(&PolicyRequest {
            spec,
            scenario: &scenario,
            map: &map,
            base_dir,
            fusions: &fusions,
        })
        .map_err(|m| invalid(".policy", m.to_string()))?;
    factory
        .check(&env)
        .map_err(|m| invalid(".policy", m.to_string()))?;
    let files =
        file_digests(&scenario, &factory.files(), base_dir).map_err(|(f, m)| invalid(f, m))?;
    Ok((
        PreparedArm {
            scenario,
            map,
            factory,
        },
        files,
    ))
}

/// Loads an experiment file and checks every arm; nothing runs yet.
pub fn load_experiment(
    path: &Path,
    plugins: &PluginSet,
    policies: &dyn PolicyResolver,
) -> Result<Prepared, EvalError> {
    let origin = path.display().to_string();
    let bytes =
        std::fs::read(path).map_err(|e| EvalError::io(path, "cannot read experiment", e))?;
    let text = shopfloor_core::ron_file::utf8_text(bytes, &origin)?;
    let file = parse_experiment(&text, &origin)?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let name = file.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "experiment".into())
    });
    let mut prepared = prepare(&file, name, &origin, base_dir, plugins, policies)?;
    prepared.experiment = absolute(path).display().to_string();
    Ok(prepared)
}

/// What every arm of an experiment is resolved against.
struct ArmContext<'a> {
    file: &'a ExperimentFile,
    origin: &'a str,
    base_dir: &'a Path,
    plugins: &'a PluginSet,
    policies: &'a dyn PolicyResolver,
    /// The experiment's seeds (for arms that list none).
    seeds: &'a [u64],
}

/// Checks a parsed experiment and resolves its arms; the plan's paths are shown relative to
/// `base_dir`.
pub fn prepare(
    file: &ExperimentFile,
    name: String,
    origin: &str,
    base_dir: &Path,
    plugins: &PluginSet,
    policies: &dyn PolicyResolver,
) -> Result<Prepared, EvalError> {
    let invalid_at = |field: &str, message: String| EvalError::Invalid {
        origin: origin.to_string(),
        field: field.to_string(),
        message,
    };
    check_settings(file, &invalid_at)?;
    let base_dir = &absolute(base_dir);
    let seeds = file.seeds.resolve(origin, "seeds")?;
    let metrics = resolve_metrics(file, &invalid_at)?;
    let ctx = ArmContext {
        file,
        origin,
        base_dir,
        plugins,
        policies,
        seeds: &seeds,
    };
    let mut names = BTreeSet::new();
    let mut arms = Vec::new();
    let mut plans = Vec::new();
    for (i, a) in file.arms.iter().enumerate() {
        let at = |f: &str| format!("arms[{i}]{f}");
        if !valid_arm_name(&a.name) {
            return Err(invalid_at(
                &at(".name"),
                format!(
                    "`{}` is not an arm name: use letters, digits, `_`, `-` or `.`",
                    a.name
                ),
            ));
        }
        if !names.insert(a.name.clone()) {
            return Err(invalid_at(
                &at(".name"),
                format!("two arms are named `{}`", a.name),
            ));
        }
        let (prepared, plan) = prepare_arm(&ctx, i, a)?;
        plans.push(plan);
        arms.push(prepared);
    }
    let baseline = match &file.baseline {
        None => 0,
        Some(b) => plans
            .iter()
            .position(|a| &a.name == b)
            .ok_or_else(|| invalid_at("baseline", format!("no arm is named `{b}`")))?,
    };
    if let Some(label) = &file.group_baseline {
        crate::suite::check_groups(&plans, label)
            .map_err(|e| invalid_at("group_baseline", e.to_string()))?;
    }
    Ok(Prepared {
        plan: Plan {
            name,
            description: file.description.clone(),
            version: shopfloor_core::VERSION.to_string(),
            arms: plans,
            baseline,
            metrics,
            plots: file.plots.clone(),
            group_baseline: file.group_baseline.clone(),
        },
        experiment: origin.to_string(),
        arms,
    })
}

/// Checks the experiment-wide numbers: at least one arm, episodes per seed, batch size.
fn check_settings(
    file: &ExperimentFile,
    invalid_at: &dyn Fn(&str, String) -> EvalError,
) -> Result<(), EvalError> {
    if file.arms.is_empty() {
        return Err(invalid_at("arms", "at least one arm is required".into()));
    }
    if file.episodes_per_seed == 0 {
        return Err(invalid_at("episodes_per_seed", "must be at least 1".into()));
    }
    if !(1..=1024).contains(&file.batch_size) {
        return Err(invalid_at(
            "batch_size",
            format!("{} is outside 1..=1024", file.batch_size),
        ));
    }
    Ok(())
}

/// The metric columns: the file's list (checked) or [`DEFAULT_METRICS`].
fn resolve_metrics(
    file: &ExperimentFile,
    invalid_at: &dyn Fn(&str, String) -> EvalError,
) -> Result<Vec<String>, EvalError> {
    let metrics: Vec<String> = match &file.metrics {
        Some(m) => m.clone(),
        None => DEFAULT_METRICS.iter().map(|s| s.to_string()).collect(),
    };
    let mut seen = BTreeSet::new();
    for (i, m) in metrics.iter().enumerate() {
        let field = format!("metrics[{i}]");
        if m.is_empty() || m.contains([',', '"', '\n', '=', ';']) {
            return Err(invalid_at(&field, format!("`{m}` is not a metric name")));
        }
        if FIXED_COLUMNS.contains(&m.as_str()) || m == "extra" {
            return Err(invalid_at(&field, format!("`{m}` is already a column")));
        }
        if !seen.insert(m) {
            return Err(invalid_at(&field, format!("`{m}` is listed twice")));
        }
    }
    Ok(metrics)
}

/// Resolves arm `i` (named validly and uniquely): its seeds, scenario, policy and plan entry.
fn prepare_arm(
    ctx: &ArmContext<'_>,
    i: usize,
    a: &ArmFile,
) -> Result<(PreparedArm, ArmPlan), EvalError> {
    let shown = format!("arms[{i}] (`{}`)", a.name);
    let invalid = |f: &str, message: String| EvalError::Invalid {
        origin: ctx.origin.to_string(),
        field: if f.is_empty() {
            shown.clone()
        } else {
            format!("{shown}{f}")
        },
        message,
    };
    let arm_seeds = match &a.seeds {
        Some(s) => s.resolve(ctx.origin, &format!("arms[{i}].seeds"))?,
        None => ctx.seeds.to_vec(),
    };
    let per_seed = a.episodes_per_seed.unwrap_or(ctx.file.episodes_per_seed);
    if per_seed == 0 {
        return Err(invalid(".episodes_per_seed", "must be at least 1".into()));
    }
    let (scenario, overrides) = arm_scenario(a, ctx.base_dir, ctx.policies, &invalid)?;
    let (prepared, files) = finish_arm(
        scenario,
        &a.policy,
        ctx.base_dir,
        ctx.plugins,
        ctx.policies,
        &invalid,
    )?;
    let lanes = if prepared.factory.batched() {
        ctx.file.batch_size
    } else {
        1
    };
    let plan = ArmPlan {
        name: a.name.clone(),
        scenario: scenario_display(&a.scenario, ctx.base_dir),
        scenario_name: prepared.scenario.name.clone(),
        scenario_hash: prepared.scenario.content_hash(),
        scenario_ron: portable_ron(&prepared.scenario, ctx.base_dir),
        policy: policy_display(&a.policy, ctx.base_dir),
        safety: safety_label(&prepared.scenario.safety.mode, ctx.base_dir),
        overrides: overrides.into_iter().collect(),
        seeds: arm_seeds,
        episodes_per_seed: per_seed,
        lanes,
        files,
    };
    Ok((prepared, plan))
}

/// An arm's scenario: loaded (relative to the experiment's folder first, then as given: path
/// or bundled name), overridden, given the arm's safety setting, its detector pinned (looked
/// up like the setting's, whichever of the scenario, an override or the setting names it) and
/// validated; with the overrides as `(path, RON)`.
fn arm_scenario(
    a: &ArmFile,
    base_dir: &Path,
    policies: &dyn PolicyResolver,
    invalid: &dyn Fn(&str, String) -> EvalError,
) -> Result<(Scenario, Vec<(String, String)>), EvalError> {
    let candidate = base_dir.join(&a.scenario);
    let base = if Path::new(&a.scenario).is_relative() && candidate.is_file() {
        Scenario::from_path(&candidate)
    } else {
        Scenario::resolve(&a.scenario)
    }
    .map_err(|e| invalid(".scenario", e.to_string()))?;
    let overrides: Vec<(String, String)> = a
        .overrides
        .iter()
        .map(|(k, v)| (k.clone(), v.get_ron().trim().to_string()))
        .collect();
    let mut scenario = apply_ron_overrides(&base, &overrides).map_err(|e| match e {
        OverrideError::Path { path, message } => {
            invalid(&format!(".overrides.\"{path}\""), message)
        }
        other => invalid(".overrides", other.to_string()),
    })?;
    if let Some(mode) = safety_mode(a) {
        if a.overrides.contains_key("safety.mode") || a.overrides.contains_key("safety") {
            return Err(invalid(
                ".safety",
                "conflicts with the override of safety.mode; set one".into(),
            ));
        }
        scenario.safety.mode = mode;
    }
    pin_detector(&mut scenario, base_dir).map_err(|e| invalid(".safety", e.to_string()))?;
    if let Ok(spec) = a.policy.parse::<crate::spec::PolicySpec>() {
        spec.adopt_observation_with(&mut scenario, base_dir, &policies.fusions())
            .map_err(|m| invalid(".policy", m.to_string()))?;
    }
    let issues = shopfloor_core::scenario::validate(&scenario);
    if !issues.is_empty() {
        let listed: Vec<String> = issues.iter().map(|i| format!("  - {i}")).collect();
        let what = if overrides.is_empty() {
            "the scenario is invalid".to_string()
        } else {
            let names: Vec<&str> = overrides.iter().map(|(p, _)| p.as_str()).collect();
            format!(
                "with the overrides ({}) the scenario is invalid",
                names.join(", ")
            )
        };
        return Err(invalid(
            ".overrides",
            format!("{what}:\n{}", listed.join("\n")),
        ));
    }
    Ok((scenario, overrides))
}

/// The safety mode an arm's setting replaces the scenario's with, if it does (a detector path
/// as written: [`pin_detector`] resolves it).
fn safety_mode(a: &ArmFile) -> Option<SafetyMode> {
    match &a.safety {
        SafetySetting::Scenario => None,
        SafetySetting::Off => Some(SafetyMode::Off),
        SafetySetting::Oracle => Some(SafetyMode::Oracle),
        SafetySetting::Detector(p) => Some(SafetyMode::Detector(p.clone())),
    }
}

/// Where a manifest's relative paths are looked up: the recorded experiment's folder, the one
/// the results folder's recorded way to the experiment leads to (after the whole tree moved),
/// then the current directory.
fn manifest_dirs(manifest: &Manifest, dir: &Path) -> Vec<PathBuf> {
    let parent = |p: &Path| p.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut dirs = vec![parent(Path::new(&manifest.experiment))];
    if let Some(rel) = &manifest.experiment_from_results {
        dirs.push(parent(&dir.join(rel)));
    }
    dirs.push(PathBuf::from("."));
    dirs
}

/// The folder a manifest's display paths are relative to: the first of `dirs` that holds every
/// file the plan names, else the first that exists.
fn manifest_base(manifest: &Manifest, dirs: &[PathBuf]) -> PathBuf {
    let holds_all = |d: &PathBuf| {
        manifest
            .plan
            .arms
            .iter()
            .flat_map(|a| a.files.keys())
            .all(|f| d.join(f).exists())
    };
    dirs.iter()
        .find(|d| d.is_dir() && holds_all(d))
        .or_else(|| dirs.iter().find(|d| d.is_dir()))
        .map_or_else(|| PathBuf::from("."), |d| absolute(d))
}

/// Rebuilds the runtime arms of a results folder's manifest (for replay and merge), checking
/// that each scenario still hashes as recorded and that the files it reads (checkpoints,
/// detectors, maps: looked up relative to the experiment's folder) still hold what they held.
pub fn prepare_manifest(
    manifest: &Manifest,
    dir: &Path,
    plugins: &PluginSet,
    policies: &dyn PolicyResolver,
) -> Result<Prepared, EvalError> {
    let origin = dir.join("manifest.json").display().to_string();
    let candidates = manifest_dirs(manifest, dir);
    let base_dir = manifest_base(manifest, &candidates);
    let dirs: Vec<PathBuf> = std::iter::once(base_dir.clone())
        .chain(candidates)
        .collect();
    let mut arms = Vec::new();
    for (i, a) in manifest.plan.arms.iter().enumerate() {
        let shown = format!("arms[{i}] (`{}`)", a.name);
        let invalid = |f: &str, message: String| EvalError::Invalid {
            origin: origin.clone(),
            field: format!("{shown}{f}"),
            message,
        };
        let scenario = manifest_scenario(&a.scenario_ron, &format!("{origin} {shown}"), &dirs)
            .map_err(|(f, m)| invalid(&f, m))?;
        if scenario.content_hash() != a.scenario_hash {
            return Err(invalid(
                ".scenario_hash",
                format!(
                    "the stored scenario now hashes to {} instead of {}: the scenario schema changed since this run, so its episodes cannot be replayed exactly",
                    scenario.content_hash(),
                    a.scenario_hash
                ),
            ));
        }
        let policy =
            policy_restore(&a.policy, &dirs).map_err(|m| invalid(".policy", m.to_string()))?;
        let (prepared, files) =
            finish_arm(scenario, &policy, &base_dir, plugins, policies, &invalid)?;
        check_files(&a.files, &files).map_err(|e| invalid(".files", e.to_string()))?;
        arms.push(prepared);
    }
    Ok(Prepared {
        plan: manifest.plan.clone(),
        experiment: manifest.experiment.clone(),
        arms,
    })
}

/// A manifest's scenario: parsed, its map and detector found again in `dirs` and checked, and
/// validated. The error is `(field, message)`.
fn manifest_scenario(
    ron: &str,
    origin: &str,
    dirs: &[PathBuf],
) -> Result<Scenario, (String, String)> {
    let bad = |f: &str, m: String| (f.to_string(), m);
    let mut scenario: Scenario =
        shopfloor_core::ron_file::parse_ron(&ron::Options::default(), ron, origin)
            .map_err(|e| bad(".scenario_ron", e.to_string()))?;
    restore_paths(&mut scenario, dirs).map_err(|(f, m)| bad(&format!(".scenario_ron.{f}"), m))?;
    scenario
        .load_map(None)
        .map_err(|i| bad(&format!(".scenario_ron.{}", i.field), i.message))?;
    let issues = shopfloor_core::scenario::validate(&scenario);
    if !issues.is_empty() {
        let listed: Vec<String> = issues.iter().map(|i| format!("  - {i}")).collect();
        return Err(bad(
            ".scenario_ron",
            format!("the stored scenario is invalid:\n{}", listed.join("\n")),
        ));
    }
    Ok(scenario)
}
