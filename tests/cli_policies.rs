//! A binary's own policies on the command line: `run --policy NAME` hands a name that is not a
//! built-in spec to the binary's resolver, which builds the policy and checks it against the
//! world first; a name no one knows, or a policy whose check fails, is bad input (exit code 2).

use std::process::ExitCode;
use std::sync::Arc;

use shopfloor::core::prelude::*;
use shopfloor_eval::{
    BuiltinPolicies, FnFactory, PolicyError, PolicyFactory, PolicyRequest, PolicyResolver,
};

/// Always drives straight on (action 0).
struct Straight;

impl Policy for Straight {
    fn act(&mut self, _obs: &Observation, _ctx: &PolicyContext) -> usize {
        0
    }

    fn name(&self) -> String {
        "straight".into()
    }
}

/// A factory whose check refuses every world.
struct Picky;

impl PolicyFactory for Picky {
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        Ok(Box::new(Straight))
    }

    fn check(&self, _env: &Env) -> Result<(), PolicyError> {
        Err("picky needs a floor with a beacon".into())
    }
}

/// `straight` and `picky`, the rest built in.
struct Mine;

impl PolicyResolver for Mine {
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError> {
        match request.spec {
            "straight" => Ok(Arc::new(FnFactory(|| {
                Ok(Box::new(Straight) as Box<dyn Policy>)
            }))),
            "picky" => Ok(Arc::new(Picky)),
            _ => BuiltinPolicies.resolve(request),
        }
    }
}

fn run(policy: &str) -> ExitCode {
    let setup = shopfloor_cli::Setup {
        policies: &Mine,
        ..shopfloor::cli_setup()
    };
    shopfloor_cli::main_with_args(
        setup,
        [
            "mine",
            "run",
            "factory",
            "--policy",
            policy,
            "--episodes",
            "1",
            "--json",
        ],
    )
}

#[test]
fn run_takes_the_resolvers_names_and_still_the_built_in_specs() {
    assert_eq!(run("straight"), ExitCode::SUCCESS);
    assert_eq!(run("scripted"), ExitCode::SUCCESS);
}

#[test]
fn an_unknown_name_and_a_failed_check_are_bad_input() {
    assert_eq!(run("greedy"), ExitCode::from(2));
    assert_eq!(run("picky"), ExitCode::from(2));
}

#[test]
fn the_stock_binary_refuses_a_name_it_does_not_know() {
    let code = shopfloor_cli::main_with_args(
        shopfloor::cli_setup(),
        [
            "shopfloor",
            "run",
            "--policy",
            "straight",
            "--episodes",
            "1",
        ],
    );
    assert_eq!(code, ExitCode::from(2));
}
