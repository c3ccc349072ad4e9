//! Policy specs, the one way a policy is named everywhere (`shopfloor run --policy`, experiment
//! arms, replays, Python): `scripted`, `orca`, `orca:perceived`, `dwa`, `dwa:perceived`, `random`
//! or `checkpoint:PATH`,
//! where `PATH` is a
//! `.safetensors` file or a training run folder, which means its kept parameters
//! (`best.safetensors` when the run kept a best validation, else `checkpoint.safetensors`).
//!
//! A [`PolicySpec`] parses with [`str::parse`], prints back to the same text with `Display`,
//! and loads either one policy for one environment ([`PolicySpec::load_for`]) or an arm's
//! factory ([`PolicySpec::factory`]); [`BuiltinPolicies`] is the resolver that knows exactly
//! these specs.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use shopfloor_core::Env;
use shopfloor_core::policy::{GoalSeekingPolicy, Policy, RandomPolicy, ScriptedPolicy};
use shopfloor_core::scenario::Scenario;
use shopfloor_crowd::{DwaPolicy, OrcaPolicy, SocialForcePolicy};
use shopfloor_learn::CheckpointPolicy;
use shopfloor_learn::net::FusionRegistry;

use crate::policies::{
    DwaFactory, FnFactory, OrcaFactory, PolicyFactory, PolicyRequest, PolicyResolver,
    ScriptedFactory, TrackedFactory, resolve_path,
};
use crate::policy_error::PolicyError;

/// The specs [`PolicySpec`] knows, for error messages.
pub const BUILTIN_SPECS: &str = "scripted, goal, orca, orca:perceived, dwa, dwa:perceived, \
     social_force, social_force:perceived, random or checkpoint:PATH";

/// A policy named by its spec.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PolicySpec {
    /// `scripted`: the scripted gate follower.
    Scripted,
    /// `goal`: straight at the due gate, no route, blind to people (the goal-seeking baseline).
    Goal,
    /// `orca`: the scripted route with ORCA avoidance of people and solids (ground truth).
    Orca,
    /// `orca:perceived`: the same, avoiding the people the robot's lidar tracker perceives.
    OrcaPerceived,
    /// `dwa`: the scripted route followed by a dynamic-window local planner (Nav2's DWB
    /// critics) that avoids people (ground truth) and solids.
    Dwa,
    /// `dwa:perceived`: the same, avoiding the people the robot's lidar tracker perceives.
    DwaPerceived,
    /// `social_force`: the scripted route driven as a social-force particle among the people
    /// (ground truth).
    SocialForce,
    /// `social_force:perceived`: the same among the people the lidar tracker perceives.
    SocialForcePerceived,
    /// `random`: uniformly random actions.
    Random,
    /// `checkpoint:PATH`: a trained network, from a checkpoint file or a run folder.
    Checkpoint(String),
}

/// A spec that is none of [`BUILTIN_SPECS`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown policy `{0}`: expected {BUILTIN_SPECS}")]
pub struct UnknownPolicy(pub String);

impl From<UnknownPolicy> for PolicyError {
    fn from(e: UnknownPolicy) -> Self {
        Self::Unknown(e.to_string())
    }
}

impl FromStr for PolicySpec {
    type Err = UnknownPolicy;

    fn from_str(s: &str) -> Result<Self, UnknownPolicy> {
        match s {
            "scripted" => Ok(Self::Scripted),
            "goal" => Ok(Self::Goal),
            "orca" => Ok(Self::Orca),
            "orca:perceived" => Ok(Self::OrcaPerceived),
            "dwa" => Ok(Self::Dwa),
            "dwa:perceived" => Ok(Self::DwaPerceived),
            "social_force" => Ok(Self::SocialForce),
            "social_force:perceived" => Ok(Self::SocialForcePerceived),
            "random" => Ok(Self::Random),
            _ => match s.strip_prefix("checkpoint:") {
                Some(path) if !path.is_empty() => Ok(Self::Checkpoint(path.to_string())),
                _ => Err(UnknownPolicy(s.to_string())),
            },
        }
    }
}

impl fmt::Display for PolicySpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Scripted => f.write_str("scripted"),
            Self::Goal => f.write_str("goal"),
            Self::Orca => f.write_str("orca"),
            Self::OrcaPerceived => f.write_str("orca:perceived"),
            Self::Dwa => f.write_str("dwa"),
            Self::DwaPerceived => f.write_str("dwa:perceived"),
            Self::SocialForce => f.write_str("social_force"),
            Self::SocialForcePerceived => f.write_str("social_force:perceived"),
            Self::Random => f.write_str("random"),
            Self::Checkpoint(path) => write!(f, "checkpoint:{path}"),
        }
    }
}

/// The checkpoint file a path means: the file itself, or a run folder's kept parameters.
pub fn checkpoint_file(path: &Path) -> PathBuf {
    shopfloor_learn::checkpoint::resolve_policy(path)
}

/// Loads the checkpoint a path means, with the built-in fusion networks; fails at once when
/// there is no such file.
pub fn load_checkpoint(path: &Path) -> Result<CheckpointPolicy, PolicyError> {
    load_checkpoint_with(path, &FusionRegistry::builtin())
}

/// [`load_checkpoint`] for a network of `fusions`.
pub fn load_checkpoint_with(
    path: &Path,
    fusions: &FusionRegistry,
) -> Result<CheckpointPolicy, PolicyError> {
    let file = checkpoint_file(path);
    if !file.is_file() {
        return Err(PolicyError::MissingCheckpoint(file));
    }
    Ok(CheckpointPolicy::load_with(&file, fusions)?)
}

impl PolicySpec {
    /// For a checkpoint: gives `scenario` the observation section the network was trained with
    /// when the scenario does not set its own (see `ObservationMeta::adopt_into`), so a plain
    /// scenario file runs with a policy trained elsewhere. True when it did. A relative path is
    /// looked up in `base_dir` first, then as given.
    pub fn adopt_observation(
        &self,
        scenario: &mut Scenario,
        base_dir: &Path,
    ) -> Result<bool, PolicyError> {
        self.adopt_observation_with(scenario, base_dir, &FusionRegistry::builtin())
    }

    /// [`Self::adopt_observation`] for a checkpoint of a network of `fusions`.
    pub fn adopt_observation_with(
        &self,
        scenario: &mut Scenario,
        base_dir: &Path,
        fusions: &FusionRegistry,
    ) -> Result<bool, PolicyError> {
        let Self::Checkpoint(path) = self else {
            return Ok(false);
        };
        if scenario.observation != shopfloor_core::scenario::ObservationSpec::default() {
            return Ok(false);
        }
        let policy = load_checkpoint_with(&resolve_path(base_dir, path), fusions)?;
        Ok(policy.meta().observation.adopt_into(scenario))
    }

    /// A fresh policy for `env`; a checkpoint must have been trained on `env`'s observation
    /// (image shape, vector fields, action count). A relative path is taken as given.
    pub fn load_for(&self, env: &Env) -> Result<Box<dyn Policy>, PolicyError> {
        self.load_for_with(env, &FusionRegistry::builtin())
    }

    /// [`Self::load_for`] for a checkpoint of a network of `fusions`.
    pub fn load_for_with(
        &self,
        env: &Env,
        fusions: &FusionRegistry,
    ) -> Result<Box<dyn Policy>, PolicyError> {
        Ok(match self {
            Self::Scripted => Box::new(ScriptedPolicy::default()),
            Self::Goal => Box::new(GoalSeekingPolicy::default()),
            Self::Orca => Box::new(OrcaPolicy::default()),
            Self::OrcaPerceived => {
                crate::policies::check_tracker(env)?;
                Box::new(OrcaPolicy::default().perceived())
            }
            Self::Dwa => Box::new(DwaPolicy::default()),
            Self::DwaPerceived => {
                crate::policies::check_tracker(env)?;
                Box::new(DwaPolicy::default().perceived())
            }
            Self::SocialForce => Box::new(SocialForcePolicy::default()),
            Self::SocialForcePerceived => {
                crate::policies::check_tracker(env)?;
                Box::new(SocialForcePolicy::default().perceived())
            }
            Self::Random => Box::new(RandomPolicy::default()),
            Self::Checkpoint(path) => {
                let policy = load_checkpoint_with(Path::new(path), fusions)?;
                policy.check_compatible(env)?;
                Box::new(policy)
            }
        })
    }

    /// The factory of an arm with this policy; a relative checkpoint path is looked up in the
    /// request's `base_dir` first, then as given.
    pub fn factory(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError> {
        match self {
            Self::Scripted => Ok(Arc::new(ScriptedFactory::new(
                request.map,
                request.scenario,
            ))),
            Self::Orca => Ok(Arc::new(OrcaFactory::new(request.map, request.scenario))),
            Self::OrcaPerceived => Ok(Arc::new(
                OrcaFactory::new(request.map, request.scenario).perceived(),
            )),
            Self::Dwa => Ok(Arc::new(DwaFactory::new(request.map, request.scenario))),
            Self::DwaPerceived => Ok(Arc::new(
                DwaFactory::new(request.map, request.scenario).perceived(),
            )),
            Self::SocialForce => Ok(Arc::new(FnFactory(|| {
                Ok(Box::new(SocialForcePolicy::default()) as Box<dyn Policy>)
            }))),
            Self::SocialForcePerceived => Ok(Arc::new(TrackedFactory(|| {
                Ok(Box::new(SocialForcePolicy::default().perceived()) as Box<dyn Policy>)
            }))),
            Self::Goal => Ok(Arc::new(FnFactory(|| {
                Ok(Box::new(GoalSeekingPolicy::default()) as Box<dyn Policy>)
            }))),
            Self::Random => Ok(Arc::new(FnFactory(|| {
                Ok(Box::new(RandomPolicy::default()) as Box<dyn Policy>)
            }))),
            Self::Checkpoint(path) => {
                let path = resolve_path(request.base_dir, path);
                Ok(crate::checkpoint::factory(load_checkpoint_with(
                    &path,
                    request.fusions,
                )?))
            }
        }
    }
}

/// The built-in specs: `scripted`, `goal`, `orca`, `orca:perceived`, `dwa`, `dwa:perceived`, `random`,
/// and `checkpoint:PATH` (a trained network, loaded
/// once per arm and shared), as [`PolicySpec`] parses them.
#[derive(Debug, Clone, Copy, Default)]
pub struct BuiltinPolicies;

impl PolicyResolver for BuiltinPolicies {
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError> {
        let spec: PolicySpec = request.spec.parse()?;
        spec.factory(request)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_of_parse_round_trips() {
        for s in [
            "scripted",
            "goal",
            "orca",
            "orca:perceived",
            "dwa",
            "dwa:perceived",
            "social_force",
            "social_force:perceived",
            "random",
            "checkpoint:runs/late",
            "checkpoint:assets/policy_late.safetensors",
            "checkpoint:a:b",
        ] {
            let spec: PolicySpec = s.parse().unwrap();
            assert_eq!(spec.to_string(), s);
            assert_eq!(spec.to_string().parse::<PolicySpec>().unwrap(), spec);
        }
        for bad in ["", "greedy", "checkpoint:", "Scripted", "ORCA"] {
            let err = bad.parse::<PolicySpec>().unwrap_err().to_string();
            assert_eq!(
                err,
                format!(
                    "unknown policy `{bad}`: expected scripted, goal, orca, orca:perceived, \
                     dwa, dwa:perceived, social_force, social_force:perceived, random or \
                     checkpoint:PATH"
                )
            );
        }
    }

    #[test]
    fn an_orca_arm_builds_policies_that_drive_the_route() {
        use shopfloor_core::floor_map::FloorMap;
        use shopfloor_core::prelude::*;
        let scenario = Scenario::bundled("factory_people").unwrap();
        let map = FloorMap::from_scenario(&scenario);
        let request = PolicyRequest {
            spec: "orca",
            scenario: &scenario,
            map: &map,
            base_dir: Path::new("."),
            fusions: &FusionRegistry::builtin(),
        };
        let factory = BuiltinPolicies.resolve(&request).unwrap();
        let mut policy = factory.make().unwrap();
        assert_eq!(policy.name(), "orca");
        let mut sim = SimBuilder::new(scenario.clone());
        sim.add_plugin(TruthObservationPlugin);
        let mut env = sim.build().unwrap();
        let result =
            shopfloor_core::episode::run_episode(&mut env, policy.as_mut(), 0, 0, false, &mut ())
                .unwrap();
        assert!(result.gates_passed >= 1, "{result:?}");
    }
}
