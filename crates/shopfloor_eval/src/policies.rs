//! How an arm's policy is made: a [`PolicyFactory`] builds fresh policies for the evaluator
//! (one per episode, so no state leaks between episodes), a [`PolicyResolver`] turns an
//! experiment's policy spec (`scripted`, `orca`, `orca:perceived`, `random`, `checkpoint:PATH`)
//! into a factory, and the
//! [`BatchPolicy`] hook lets a policy choose actions for several environments stepped in
//! lockstep with one call (batched network inference).
//!
//! # Batched inference
//!
//! The evaluator runs an arm's episodes in *units* of `lanes` episodes. All lanes of a unit are
//! stepped in lockstep: at every step the active lanes' observations go to one
//! [`BatchPolicy::act_batch`] call. A factory opts in by returning `true` from
//! [`PolicyFactory::batched`] and a real implementation from [`PolicyFactory::make_batch`];
//! every other factory gets the blanket per-environment fallback [`PerEnv`], which simply calls
//! each lane's own [`Policy`]. Units are fixed by the plan (never by the thread count), so a
//! batched policy gives the same rows whatever `--jobs` is, and a replay re-runs the whole unit.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use shopfloor_core::Env;
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::navigation::Navigator;
use shopfloor_core::observation::Observation;
use shopfloor_core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor_core::scenario::Scenario;
use shopfloor_crowd::DwaPolicy;
use shopfloor_crowd::orca::{Obstacles, OrcaPolicy};
use shopfloor_learn::net::FusionRegistry;

use crate::policy_error::PolicyError;

/// Chooses actions for several environments at once.
///
/// Lanes are numbered `0..lanes` within one unit; `reset` is called when a lane starts its
/// episode, then `act_batch` at every step with the lanes still running (ascending).
pub trait BatchPolicy: Send {
    /// Lane `lane` starts an episode (after `Env::reset_episode`).
    fn reset(&mut self, lane: usize, ctx: &PolicyContext);
    /// Appends one action per entry of `lanes` to `actions` (cleared by the caller), or says
    /// why it cannot (the episode then fails with that message).
    fn act_batch(
        &mut self,
        lanes: &[usize],
        observations: &[&Observation],
        contexts: &[PolicyContext],
        actions: &mut Vec<usize>,
    ) -> Result<(), PolicyError>;
}

/// The blanket fallback: one [`Policy`] per lane, each acting on its own observation.
pub struct PerEnv(pub Vec<Box<dyn Policy>>);

impl BatchPolicy for PerEnv {
    fn reset(&mut self, lane: usize, ctx: &PolicyContext) {
        self.0[lane].reset(ctx);
    }

    fn act_batch(
        &mut self,
        lanes: &[usize],
        observations: &[&Observation],
        contexts: &[PolicyContext],
        actions: &mut Vec<usize>,
    ) -> Result<(), PolicyError> {
        for ((&lane, obs), ctx) in lanes.iter().zip(observations).zip(contexts) {
            actions.push(self.0[lane].act(obs, ctx));
        }
        Ok(())
    }
}

/// Builds an arm's policies.
pub trait PolicyFactory: Send + Sync {
    /// A fresh policy for one environment.
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError>;

    /// Whether [`make_batch`](Self::make_batch) batches inference (then the arm runs units of
    /// the experiment's `batch_size` lanes; otherwise one lane per unit).
    fn batched(&self) -> bool {
        false
    }

    /// A policy for `lanes` environments stepped in lockstep; by default one
    /// [`make`](Self::make) per lane.
    fn make_batch(&self, lanes: usize) -> Result<Box<dyn BatchPolicy>, PolicyError> {
        let policies = (0..lanes)
            .map(|_| self.make())
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Box::new(PerEnv(policies)))
    }

    /// Checks that the policy fits an environment of its arm (observation shape, action count),
    /// before any episode runs.
    fn check(&self, _env: &Env) -> Result<(), PolicyError> {
        Ok(())
    }

    /// Files the policy reads (checkpoints); their digests go into the manifest, so a replay
    /// notices when one changed.
    fn files(&self) -> Vec<PathBuf> {
        Vec::new()
    }
}

/// A factory from a closure, for policies that need nothing more.
pub struct FnFactory<F>(pub F);

impl<F> PolicyFactory for FnFactory<F>
where
    F: Fn() -> Result<Box<dyn Policy>, PolicyError> + Send + Sync,
{
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        (self.0)()
    }
}

/// A factory of policies that read the people tracker (`social_force:perceived`): `check`
/// fails unless the environment's robot has one.
pub struct TrackedFactory<F>(pub F);

impl<F> PolicyFactory for TrackedFactory<F>
where
    F: Fn() -> Result<Box<dyn Policy>, PolicyError> + Send + Sync,
{
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        (self.0)()
    }

    fn check(&self, env: &Env) -> Result<(), PolicyError> {
        check_tracker(env)
    }
}

/// What a resolver gets to build an arm's factory.
#[derive(Debug, Clone, Copy)]
pub struct PolicyRequest<'a> {
    /// The spec as written in the experiment (`scripted`, `checkpoint:runs/late/checkpoint.safetensors`).
    pub spec: &'a str,
    /// The arm's resolved scenario.
    pub scenario: &'a Scenario,
    /// Its floor map.
    pub map: &'a FloorMap,
    /// The experiment file's folder: relative paths are looked up here first, then in the
    /// current directory.
    pub base_dir: &'a Path,
    /// The fusion networks a `checkpoint:PATH` may have been trained with (the resolver's
    /// [`PolicyResolver::fusions`]).
    pub fusions: &'a FusionRegistry,
}

/// Turns policy specs into factories, and says which fusion networks checkpoints may use: the
/// one extension value a binary hands the evaluator (and `shopfloor_cli::Setup` hands every
/// command) for policies of its own.
pub trait PolicyResolver: Send + Sync {
    /// The factory for a spec, or why there is none.
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError>;

    /// The fusion networks that checkpoints (and training, from the command line) may use:
    /// the built-in ones unless a resolver adds its own (`FusionRegistry::register`).
    fn fusions(&self) -> FusionRegistry {
        FusionRegistry::builtin()
    }
}

/// A path relative to `base_dir` if the file exists there, else as given.
pub fn resolve_path(base_dir: &Path, path: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_relative() {
        let candidate = base_dir.join(p);
        if candidate.exists() {
            return candidate;
        }
    }
    p.to_path_buf()
}

/// The navigator of a scenario's world, shared by every follower of a factory; `None` when
/// its gates cannot be routed (each policy then plans its own per drawn world).
fn shared_navigator(map: &FloorMap, scenario: &Scenario) -> Option<Arc<Navigator>> {
    Navigator::new(map, scenario).ok().map(Arc::new)
}

/// The scripted gate follower, sharing one navigator (cost grid and passages) across all its
/// policies.
pub struct ScriptedFactory {
    navigator: Option<Arc<Navigator>>,
}

impl ScriptedFactory {
    /// Precomputes the navigator for a scenario.
    pub fn new(map: &FloorMap, scenario: &Scenario) -> Self {
        Self {
            navigator: shared_navigator(map, scenario),
        }
    }
}

impl PolicyFactory for ScriptedFactory {
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        Ok(Box::new(match &self.navigator {
            Some(n) => ScriptedPolicy::with_navigator(n.clone()),
            None => ScriptedPolicy::default(),
        }))
    }
}

/// The `orca` policy (or `orca:perceived`), sharing one set of planning grids and ORCA
/// obstacles across all its policies.
pub struct OrcaFactory {
    navigator: Option<Arc<Navigator>>,
    obstacles: Arc<Obstacles>,
    perceived: bool,
}

/// The `dwa` policy (or `dwa:perceived`), sharing one navigator across all its policies.
pub struct DwaFactory {
    navigator: Option<Arc<Navigator>>,
    perceived: bool,
}

impl DwaFactory {
    /// Precomputes the navigator for a scenario.
    pub fn new(map: &FloorMap, scenario: &Scenario) -> Self {
        Self {
            navigator: shared_navigator(map, scenario),
            perceived: false,
        }
    }

    /// The factory of `dwa:perceived` policies.
    pub fn perceived(self) -> Self {
        Self {
            perceived: true,
            ..self
        }
    }
}

impl PolicyFactory for DwaFactory {
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        let route = self
            .navigator
            .clone()
            .map_or_else(ScriptedPolicy::default, ScriptedPolicy::with_navigator);
        let policy = DwaPolicy::with_route(route);
        Ok(Box::new(if self.perceived {
            policy.perceived()
        } else {
            policy
        }))
    }
}

/// Fails unless `env`'s robot has a people tracker (for `orca:perceived`, `dwa:perceived`,
/// `social_force:perceived`).
pub fn check_tracker(env: &Env) -> Result<(), PolicyError> {
    if PolicyContext::from_env(env).perceived_people().is_some() {
        Ok(())
    } else {
        Err(PolicyError::Unfit(
            "a `:perceived` policy (orca:perceived, dwa:perceived, social_force:perceived) \
             avoids the people the lidar tracks, but the robot has no lidar: set sensors.lidar \
             (in an experiment arm, overrides: {\"sensors.lidar\": Some(())})"
                .into(),
        ))
    }
}

impl OrcaFactory {
    /// Precomputes the navigator and obstacles for a scenario.
    pub fn new(map: &FloorMap, scenario: &Scenario) -> Self {
        Self {
            navigator: shared_navigator(map, scenario),
            obstacles: Arc::new(OrcaPolicy::obstacles_for(map, scenario)),
            perceived: false,
        }
    }

    /// The factory of `orca:perceived` policies.
    pub fn perceived(self) -> Self {
        Self {
            perceived: true,
            ..self
        }
    }
}

impl PolicyFactory for OrcaFactory {
    fn make(&self) -> Result<Box<dyn Policy>, PolicyError> {
        let policy = OrcaPolicy::with_shared(self.navigator.clone(), self.obstacles.clone());
        Ok(Box::new(if self.perceived {
            policy.perceived()
        } else {
            policy
        }))
    }

    fn check(&self, env: &Env) -> Result<(), PolicyError> {
        if self.perceived {
            check_tracker(env)
        } else {
            Ok(())
        }
    }
}
