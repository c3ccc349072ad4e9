//! Evaluating your own policy with the evaluator library: a `PolicyResolver` adds the spec
//! `beeline` (steer straight at the next gate, ignoring obstacles) next to the built-in
//! `scripted`, `random` and `checkpoint:PATH`, an experiment compares it with the scripted
//! follower over 10 seeds, and the results folder gets the usual episodes.csv, summary.md,
//! failures.csv and plots. `shopfloor replay KEY --from DIR` needs the same resolver, so a
//! policy you want to replay from the command line belongs in `BuiltinPolicies`.
//!
//! (factory.ron keeps the straight lines between stations free of machines, so the beeline
//! solves it too; among people, in `factory_people`, both policies collide.)
//!
//! Run it with `cargo run --example custom_policy_eval` (results go to the temp folder).

use std::sync::Arc;

use shopfloor::core::geometry::wrap_angle;
use shopfloor::core::policy::steering_actions;
use shopfloor::core::prelude::*;
use shopfloor_eval::experiment::{parse_experiment, prepare};
use shopfloor_eval::{
    BuiltinPolicies, FnFactory, PolicyFactory, PolicyRequest, PolicyResolver, RunOptions,
};

/// Turns toward the next gate's midpoint; drives forward when facing it.
struct Beeline;

impl Policy for Beeline {
    fn name(&self) -> String {
        "beeline".into()
    }
    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        let (forward, left, right) = steering_actions(ctx.scenario);
        let Some(gate) = ctx.map.gates.get(ctx.truth.next_gate) else {
            return forward;
        };
        let d = gate.mid - ctx.truth.pose.position();
        let err = wrap_angle(d.y.atan2(d.x) - ctx.truth.pose.theta);
        if err.abs() < 0.15 {
            forward
        } else if err > 0.0 {
            left
        } else {
            right
        }
    }
}

/// The built-in specs plus `beeline`.
struct WithBeeline;

impl PolicyResolver for WithBeeline {
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, String> {
        match request.spec {
            "beeline" => Ok(Arc::new(FnFactory(|| {
                Ok(Box::new(Beeline) as Box<dyn Policy>)
            }))),
            _ => BuiltinPolicies.resolve(request),
        }
    }
}

const EXPERIMENT: &str = r#"(
    name: "beeline",
    seeds: Range(start: 0, end: 10),
    arms: [
        (name: "scripted", scenario: "factory", policy: "scripted"),
        (name: "beeline", scenario: "factory", policy: "beeline"),
    ],
    plots: (trajectories: 5),
)"#;

fn main() -> Result<(), shopfloor_eval::EvalError> {
    let plugins = shopfloor::default_plugins();
    let file = parse_experiment(EXPERIMENT, "<beeline experiment>")?;
    let prepared = prepare(
        &file,
        "beeline".into(),
        "<beeline experiment>",
        ".".as_ref(),
        &plugins,
        &WithBeeline,
    )?;
    let out = std::env::temp_dir().join(format!("shopfloor_beeline_{}", std::process::id()));
    let report = shopfloor_eval::run(
        &prepared,
        &plugins,
        &RunOptions {
            jobs: 2,
            out: out.clone(),
            resume: false,
            shard: None,
            plots: true,
            progress: false,
        },
    )?;
    for arm in &report.summary.arms {
        println!(
            "{:>9}: success {}",
            arm.name,
            arm.success_rate.fmt_percent()
        );
    }
    println!("results in {}", out.display());
    Ok(())
}
