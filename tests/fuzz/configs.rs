//! Target (d): RON mutations of the training configs (`configs/*.ron`, `TrainConfig`), the
//! learning experiments (`shopfloor experiment`) and the evaluation experiments
//! (`shopfloor eval`: parsed, then every arm's scenario, overrides, environment, policy and
//! files checked, as `load_experiment` does). Errors must be located: a parse error inside the
//! text, or a field path (`train.batch_size: ...`, `arms[1].policy: ...`).

use proptest::prelude::*;
use proptest::sample::Index;
use shopfloor_eval::EvalError;
use shopfloor_learn::TrainConfig;
use shopfloor_learn::config::ConfigError;
use shopfloor_learn::experiment::Experiment;

use crate::corpus::{CONFIGS, EXPERIMENTS, experiments_dir, pick};
use crate::harness::fuzz;
use crate::located;
use crate::mutate::{Mutation, apply, mutations};

const ORIGIN: &str = "fuzz.ron";

/// A config error is located: parse error inside the text, or issues `field: message`.
fn config_error(e: &ConfigError, text: &str) -> Result<(), String> {
    match e {
        ConfigError::Parse(p) => located::ron(p, text, ORIGIN),
        ConfigError::Invalid { issues, .. } => {
            if issues.is_empty() {
                return Err("invalid config without issues".into());
            }
            for i in issues {
                let (field, message) = i
                    .split_once(": ")
                    .ok_or_else(|| format!("issue `{i}` is not `field: message`"))?;
                located::field_path(field)?;
                if message.trim().is_empty() {
                    return Err(format!("issue `{i}` has no message"));
                }
            }
            Ok(())
        }
        ConfigError::Io { .. } => Err(format!("I/O error from text: {e}")),
    }
}

fn config_case((file, muts): (Index, Vec<Mutation>)) -> Result<(), String> {
    let (name, base) = pick(&CONFIGS, &file);
    let text = apply(base, &muts);
    match TrainConfig::from_ron_str(&text, ORIGIN) {
        Ok(cfg) => TrainConfig::from_ron_str(&cfg.to_ron(), ORIGIN)
            .map(|_| ())
            .map_err(|e| format!("the canonical RON of a valid config fails: {e}")),
        Err(e) => config_error(&e, &text),
    }
    .map_err(|m| format!("{name} mutated: {m}\n--- text ---\n{text}"))
}

fn learn_case((file, muts): (Index, Vec<Mutation>)) -> Result<(), String> {
    let (name, base) = pick(&EXPERIMENTS.0, &file);
    let text = apply(base, &muts);
    match Experiment::from_ron_str(&text, ORIGIN) {
        Ok(_) => Ok(()),
        Err(e) => config_error(&e, &text),
    }
    .map_err(|m| format!("{name} mutated: {m}\n--- text ---\n{text}"))
}

fn eval_error(e: &EvalError, text: &str) -> Result<(), String> {
    match e {
        EvalError::Parse(p) => located::ron(p, text, ORIGIN),
        EvalError::Invalid { field, message, .. } => {
            if !field.is_empty() {
                located::named_field_path(field)?;
            }
            if message.trim().is_empty() {
                return Err(format!("error without a message: {e:?}"));
            }
            Ok(())
        }
        other => Err(format!("unexpected error kind: {other}")),
    }
}

fn eval_case((file, muts): (Index, Vec<Mutation>)) -> Result<(), String> {
    let (name, base) = pick(&EXPERIMENTS.1, &file);
    let text = apply(base, &muts);
    let parsed = shopfloor_eval::experiment::parse_experiment(&text, ORIGIN);
    let result = parsed.and_then(|f| {
        shopfloor_eval::experiment::prepare(
            &f,
            "fuzz".into(),
            ORIGIN,
            &experiments_dir(),
            &shopfloor::standard_plugins(),
            &shopfloor_eval::BuiltinPolicies,
        )
    });
    match result {
        Ok(_) => Ok(()),
        Err(e) => eval_error(&e, &text),
    }
    .map_err(|m| format!("{name} mutated: {m}\n--- text ---\n{text}"))
}

#[test]
fn train_config_mutations() {
    fuzz(
        "train_config",
        300,
        (any::<Index>(), mutations()),
        config_case,
    );
}

#[test]
fn learn_experiment_mutations() {
    fuzz(
        "learn_experiment",
        300,
        (any::<Index>(), mutations()),
        learn_case,
    );
}

#[test]
fn eval_experiment_mutations() {
    fuzz(
        "eval_experiment",
        60,
        (any::<Index>(), mutations()),
        eval_case,
    );
}

#[test]
fn both_kinds_of_experiment_are_present() {
    assert!(!EXPERIMENTS.0.is_empty() && !EXPERIMENTS.1.is_empty());
}
