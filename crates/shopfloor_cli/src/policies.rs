//! `--policy` specs: `scripted`, `orca`, `orca:perceived`, `dwa`, `dwa:perceived`, `random`,
//! `checkpoint:PATH` (a checkpoint file or a run folder, which means its kept parameters),
//! parsed, printed and loaded by [`shopfloor_eval::PolicySpec`], the same spec experiment arms
//! use; any other name goes to the binary's policy resolver ([`crate::Setup::policies`]), so a
//! user's own binary runs its own policies with `run --policy` and `scenario walk --policy`.

use std::path::Path;
use std::str::FromStr;

use shopfloor_core::Env;
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::policy::Policy;
use shopfloor_core::scenario::Scenario;
use shopfloor_eval::PolicyRequest;
pub use shopfloor_eval::spec::PolicySpec;

use crate::{BadInput, Setup};

/// A `--policy` argument: a built-in spec, loaded as it always was, or a name for the binary's
/// policy resolver (which refuses what it does not know, with its own message).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CliPolicy {
    /// A spec [`PolicySpec`] parses.
    Builtin(PolicySpec),
    /// Anything else, as written.
    Resolved(String),
}

impl FromStr for CliPolicy {
    type Err = std::convert::Infallible;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.parse::<PolicySpec>() {
            Ok(spec) => Self::Builtin(spec),
            Err(_) => Self::Resolved(s.to_string()),
        })
    }
}

impl std::fmt::Display for CliPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Builtin(spec) => spec.fmt(f),
            Self::Resolved(name) => f.write_str(name),
        }
    }
}

impl CliPolicy {
    /// For a checkpoint: gives `scenario` the observation its network was trained with when the
    /// scenario sets none (as an experiment arm does); nothing for other policies.
    pub fn adopt_observation(
        &self,
        scenario: &mut Scenario,
        setup: &Setup,
    ) -> Result<(), BadInput> {
        match self {
            Self::Builtin(spec) => spec
                .adopt_observation_with(scenario, Path::new("."), &setup.policies.fusions())
                .map(drop)
                .map_err(BadInput::from),
            Self::Resolved(_) => Ok(()),
        }
    }

    /// A fresh policy for `env`, checked against it (observation, action count, a tracker
    /// where the policy reads one).
    pub fn load_for(&self, env: &Env, setup: &Setup) -> Result<Box<dyn Policy>, BadInput> {
        let fusions = setup.policies.fusions();
        match self {
            Self::Builtin(spec) => spec.load_for_with(env, &fusions).map_err(BadInput::from),
            Self::Resolved(name) => {
                // The world's own map (a real map's boxes are not built twice).
                let request = PolicyRequest {
                    spec: name,
                    scenario: env.scenario(),
                    map: env.world().resource::<FloorMap>(),
                    base_dir: Path::new("."),
                    fusions: &fusions,
                };
                let factory = setup.policies.resolve(&request).map_err(BadInput::from)?;
                factory.check(env).map_err(BadInput::from)?;
                factory.make().map_err(BadInput::from)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_specs_parse_as_built_in_and_other_names_wait_for_the_resolver() {
        assert_eq!(
            "checkpoint:runs/a".parse::<CliPolicy>().unwrap(),
            CliPolicy::Builtin(PolicySpec::Checkpoint("runs/a".into()))
        );
        assert_eq!(
            "beeline".parse::<CliPolicy>().unwrap(),
            CliPolicy::Resolved("beeline".into())
        );
        for s in ["scripted", "dwa:perceived", "beeline", "my:policy"] {
            assert_eq!(s.parse::<CliPolicy>().unwrap().to_string(), s);
        }
    }

    #[test]
    fn the_stock_resolver_refuses_an_unknown_name_with_the_list_of_specs() {
        let setup = Setup {
            plugins: shopfloor_core::PluginSet::new,
            policies: &shopfloor_eval::BuiltinPolicies,
            recorder: None,
        };
        let mut sim = shopfloor_core::SimBuilder::new(Scenario::bundled("factory").unwrap());
        sim.add_plugin(shopfloor_core::TruthObservationPlugin);
        let env = sim.build().unwrap();
        let err = "greedy"
            .parse::<CliPolicy>()
            .unwrap()
            .load_for(&env, &setup)
            .map(drop)
            .unwrap_err();
        assert!(
            err.0
                .starts_with("unknown policy `greedy`: expected scripted"),
            "{}",
            err.0
        );
    }
}
