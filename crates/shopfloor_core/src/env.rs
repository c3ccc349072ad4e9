//! The Env API, with Gymnasium's meaning: `reset(seed) -> (observation, info)` and
//! `step(action) -> Step { observation, reward, terminated, truncated, info }`, where
//! terminated is the task's end (success, collision, missed gate) and truncated the episode
//! limit, decided in one place (`mission_system`).
//!
//! An `Env` is one bevy_ecs `World` and its schedules; it is `Send`, so rayon can step many.

use std::collections::BTreeMap;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::components::{
    BodyVelocity, Collision, EpisodeMetrics, PendingAction, Person, PlanarVelocity, Pose2,
    ResetFailure, Robot, SimClock,
};
use crate::floor_map::FloorMap;
use crate::mission::{MissionState, Outcome};
use crate::observation::{Observation, ObservationLayout};
use crate::rng::RngStreams;
use crate::scenario::Scenario;
use crate::spaces::{Space, Value};

/// Errors of the Env API.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// `step` before the first `reset`.
    #[error("step called before reset: call reset(seed) first")]
    NotReset,
    /// `step` after the episode ended.
    #[error("step called after the episode ended ({0}): call reset first")]
    EpisodeOver(String),
    /// An action outside the action space.
    #[error("action {action} is outside the action space Discrete({n})")]
    InvalidAction {
        /// The action given.
        action: usize,
        /// Number of actions.
        n: usize,
    },
    /// The plugins do not make a working environment.
    #[error("cannot build the environment: {0}")]
    Build(String),
    /// The last reset could not set up its episode (people that do not fit on the floor); the
    /// message names the scenario field. Every `step` returns it until a reset succeeds.
    #[error("cannot start the episode: {0}")]
    Reset(String),
}

/// What `reset` and `step` report besides the observation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Info {
    /// Control steps taken in this episode.
    pub step: u32,
    /// Simulated seconds in this episode.
    pub time: f64,
    /// How the episode ended, once it has.
    pub outcome: Option<Outcome>,
    /// Gates passed in order.
    pub gates_passed: usize,
    /// Total gates of the mission.
    pub gates_total: usize,
    /// Robot path length, metres.
    pub path_length: f64,
    /// Sum of rewards so far.
    pub episode_reward: f64,
    /// The collision that ended the episode, if one did.
    pub collision: Option<Collision>,
    /// Plugin metrics (localisation error, safety counters, ...), by name.
    pub metrics: BTreeMap<String, f64>,
}

/// The result of one `step`.
#[derive(Debug)]
pub struct Step<'a> {
    /// The observation after the step.
    pub observation: &'a Observation,
    /// Reward of the step.
    pub reward: f64,
    /// The task ended (success, collision, missed gate).
    pub terminated: bool,
    /// The episode limit was reached.
    pub truncated: bool,
    /// Episode information after the step.
    pub info: &'a Info,
}

/// Ground truth about the robot and mission, for scripted policies and recorders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// True pose.
    pub pose: Pose2,
    /// True body velocity `(v, w)`.
    pub velocity: (f64, f64),
    /// Index of the next gate.
    pub next_gate: usize,
}

/// Ground truth about one person, for privileged policies (the `orca` policy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonTruth {
    /// The person's index.
    pub index: usize,
    /// Position, metres.
    pub position: crate::geometry::Vec2,
    /// Planar velocity, m/s.
    pub velocity: crate::geometry::Vec2,
    /// Body radius, metres.
    pub radius: f64,
}

/// Every person in `world`, in index order.
pub fn people_truth(world: &World) -> Vec<PersonTruth> {
    let Some(mut q) = world.try_query::<(&Person, &Pose2, &PlanarVelocity)>() else {
        return Vec::new();
    };
    let mut out: Vec<PersonTruth> = q
        .iter(world)
        .map(|(p, pose, v)| PersonTruth {
            index: p.index,
            position: pose.position(),
            velocity: crate::geometry::Vec2::new(v.x, v.y),
            radius: p.radius,
        })
        .collect();
    out.sort_by_key(|p| p.index);
    out
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    NeedsReset,
    Running,
    Done,
    /// The last reset failed with this message.
    Failed,
}

/// A simulation environment.
pub struct Env {
    world: World,
    tick: Schedule,
    reset: Schedule,
    scenario: Arc<Scenario>,
    plugins: Vec<String>,
    status: Status,
    seed: Option<u64>,
    episode: u64,
    observation_space: Space,
    action_space: Space,
    info: Info,
    reset_failure: Option<String>,
    /// For an environment of a scenario distribution: the distribution, the plugins that build
    /// each drawn world, and the `(seed, episode)` whose world is built now.
    redraw: Option<Redraw>,
}

struct Redraw {
    distribution: Arc<Scenario>,
    /// Makes the world of each draw (the plugins the first world was built with).
    maker: Box<dyn WorldMaker>,
    built_for: (u64, u64),
    counts: WorldRebuilds,
    /// An empty world that stands in while the environment's world is being refilled (kept, as
    /// making a world costs a little).
    spare: Option<World>,
}

/// A drawn world made for an environment of a distribution ([`WorldMaker`]).
pub(crate) enum MadeWorld {
    /// The environment's world refilled for the draw: its schedules run it as they are.
    Refilled(Box<World>, Arc<Scenario>),
    /// A new environment for the draw (its plugins add other systems).
    Built(Box<Env>),
}

/// Makes the world of each draw of a distribution for its environment: implemented where
/// environments are built (`schedule`), so the environment names only this.
pub(crate) trait WorldMaker: Send + Sync {
    /// Refills `world`, the environment's world now, for the drawn world `drawn`, or builds a
    /// new environment when the draw's plugins add other systems than the schedules run.
    fn make(&mut self, world: World, drawn: Scenario) -> Result<MadeWorld, EnvError>;
    /// Builds an environment for `world` from scratch.
    fn build(&mut self, world: Scenario) -> Result<Env, EnvError>;
}

/// How an environment of a scenario distribution made the worlds of its resets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WorldRebuilds {
    /// Worlds refilled in place, the schedules kept (the plugins added the same systems).
    pub refilled: u64,
    /// Worlds built from scratch with new schedules (the draw changed which systems run).
    pub built: u64,
}

impl Env {
    pub(crate) fn from_parts(
        world: World,
        tick: Schedule,
        reset: Schedule,
        scenario: Arc<Scenario>,
        plugins: Vec<String>,
    ) -> Self {
        let observation_space = world.resource::<ObservationLayout>().space();
        let action_space = Space::Discrete {
            n: scenario.actions.len(),
        };
        Self {
            world,
            tick,
            reset,
            scenario,
            plugins,
            status: Status::NeedsReset,
            seed: None,
            episode: 0,
            observation_space,
            action_space,
            info: Info::default(),
            reset_failure: None,
            redraw: None,
        }
    }

    /// Makes this environment draw its world from `distribution` at every reset; its current
    /// world is the one of the distribution's seed and episode 0.
    pub(crate) fn set_distribution(
        &mut self,
        distribution: Arc<Scenario>,
        maker: Box<dyn WorldMaker>,
    ) {
        let built_for = (distribution.seed, 0);
        self.redraw = Some(Redraw {
            distribution,
            maker,
            built_for,
            counts: WorldRebuilds::default(),
            spare: None,
        });
    }

    /// How the worlds of this environment's resets were made (all zero for a plain scenario,
    /// whose world is built once).
    pub fn world_rebuilds(&self) -> WorldRebuilds {
        self.redraw.as_ref().map(|r| r.counts).unwrap_or_default()
    }

    /// The scenario distribution this environment draws its worlds from, if it does.
    pub fn distribution(&self) -> Option<&Scenario> {
        self.redraw.as_ref().map(|r| r.distribution.as_ref())
    }

    /// Draws and builds the world of `(seed, episode)` when it is not the one built now.
    fn rebuild_world(&mut self, seed: u64, episode: u64) -> Result<(), String> {
        let Some(redraw) = &mut self.redraw else {
            return Ok(());
        };
        if redraw.built_for == (seed, episode) {
            return Ok(());
        }
        let world = redraw
            .distribution
            .draw_world(seed, episode)
            .map_err(|e| e.to_string())?;
        let stand_in = redraw.spare.take().unwrap_or_default();
        let world_now = std::mem::replace(&mut self.world, stand_in);
        let made = redraw.maker.make(world_now, world);
        let (ecs, scenario, schedules) = match made {
            Ok(MadeWorld::Refilled(ecs, scenario)) => (*ecs, scenario, None),
            Ok(MadeWorld::Built(fresh)) => {
                let fresh = *fresh;
                (fresh.world, fresh.scenario, Some((fresh.tick, fresh.reset)))
            }
            Err(e) => {
                self.restore_world();
                return Err(e.to_string());
            }
        };
        let space = ecs.resource::<ObservationLayout>().space();
        if space != self.observation_space {
            let message = format!(
                "the world drawn for seed {seed}, episode {episode} has another observation \
                 space ({space:?}) than the first ({:?}): list only fields whose size does not \
                 depend on the floor",
                self.observation_space
            );
            self.restore_world();
            return Err(message);
        }
        let stand_in = std::mem::replace(&mut self.world, ecs);
        self.scenario = scenario;
        let redraw = self.redraw.as_mut().expect("checked above");
        redraw.spare = Some(stand_in);
        redraw.built_for = (seed, episode);
        if let Some((tick, reset)) = schedules {
            self.tick = tick;
            self.reset = reset;
            redraw.counts.built += 1;
        } else {
            redraw.counts.refilled += 1;
        }
        Ok(())
    }

    /// Builds the current world again from scratch, after a failed rebuild consumed it (so the
    /// environment stays usable: its next reset tries again).
    fn restore_world(&mut self) {
        let Some(redraw) = self.redraw.as_mut() else {
            return;
        };
        if let Ok(fresh) = redraw.maker.build((*self.scenario).clone()) {
            self.world = fresh.world;
            self.tick = fresh.tick;
            self.reset = fresh.reset;
        }
    }

    /// Starts an episode. With a seed, the episode index restarts at 0; without one, the next
    /// episode of the current seed begins (the scenario's seed before any was given).
    ///
    /// An episode that cannot be set up (people that do not fit on the floor) makes every
    /// `step` fail with [`EnvError::Reset`]; [`Env::try_reset`] reports it at once.
    pub fn reset(&mut self, seed: Option<u64>) -> (&Observation, &Info) {
        match (seed, self.seed) {
            (Some(s), _) => {
                self.seed = Some(s);
                self.episode = 0;
            }
            (None, Some(_)) => self.episode += 1,
            (None, None) => {
                self.seed = Some(self.scenario.seed);
                self.episode = 0;
            }
        }
        self.reset_episode(self.seed.unwrap_or(self.scenario.seed), self.episode)
    }

    /// [`Env::reset`], or the reason the episode could not be set up.
    pub fn try_reset(&mut self, seed: Option<u64>) -> Result<(&Observation, &Info), EnvError> {
        self.reset(seed);
        self.reset_result()
    }

    /// [`Env::reset_episode`], or the reason the episode could not be set up.
    pub fn try_reset_episode(
        &mut self,
        seed: u64,
        episode: u64,
    ) -> Result<(&Observation, &Info), EnvError> {
        self.reset_episode(seed, episode);
        self.reset_result()
    }

    fn reset_result(&self) -> Result<(&Observation, &Info), EnvError> {
        match &self.reset_failure {
            Some(m) => Err(EnvError::Reset(m.clone())),
            None => Ok((self.world.resource::<Observation>(), &self.info)),
        }
    }

    /// Starts episode `episode` of `seed` directly (what replay keys name). See [`Env::reset`]
    /// for an episode that cannot be set up.
    pub fn reset_episode(&mut self, seed: u64, episode: u64) -> (&Observation, &Info) {
        self.seed = Some(seed);
        self.episode = episode;
        if let Err(message) = self.rebuild_world(seed, episode) {
            self.reset_failure = Some(message);
            self.status = Status::Failed;
            self.refresh_info();
            return (self.world.resource::<Observation>(), &self.info);
        }
        self.world.insert_resource(RngStreams::new(seed, episode));
        self.world.insert_resource(PendingAction(None));
        self.world.insert_resource(ResetFailure(None));
        {
            let mut clock = self.world.resource_mut::<SimClock>();
            clock.step = 0;
            clock.time = 0.0;
        }
        self.reset.run(&mut self.world);
        self.reset_failure = self.world.resource_mut::<ResetFailure>().0.take();
        self.status = if self.reset_failure.is_some() {
            Status::Failed
        } else {
            Status::Running
        };
        self.refresh_info();
        (self.world.resource::<Observation>(), &self.info)
    }

    /// Advances one control step with action index `action`.
    pub fn step(&mut self, action: usize) -> Result<Step<'_>, EnvError> {
        match self.status {
            Status::NeedsReset => return Err(EnvError::NotReset),
            Status::Failed => {
                return Err(EnvError::Reset(
                    self.reset_failure.clone().unwrap_or_default(),
                ));
            }
            Status::Done => {
                return Err(EnvError::EpisodeOver(
                    self.info
                        .outcome
                        .map(|o| o.label())
                        .unwrap_or_else(|| "ended".into()),
                ));
            }
            Status::Running => {}
        }
        let n = self.scenario.actions.len();
        if action >= n {
            return Err(EnvError::InvalidAction { action, n });
        }
        self.world.resource_mut::<PendingAction>().0 = Some(action);
        {
            let mut clock = self.world.resource_mut::<SimClock>();
            clock.step += 1;
            clock.time = clock.step as f64 * clock.control_period;
        }
        self.tick.run(&mut self.world);
        self.refresh_info();
        let mission = self.world.resource::<MissionState>();
        let (reward, terminated, truncated) = (
            mission.step_reward,
            mission.terminated(),
            mission.truncated(),
        );
        if terminated || truncated {
            self.status = Status::Done;
        }
        Ok(Step {
            observation: self.world.resource::<Observation>(),
            reward,
            terminated,
            truncated,
            info: &self.info,
        })
    }

    fn refresh_info(&mut self) {
        let clock = *self.world.resource::<SimClock>();
        let mission = self.world.resource::<MissionState>();
        let metrics = self.world.resource::<EpisodeMetrics>();
        self.info = Info {
            step: clock.step,
            time: clock.time,
            outcome: mission.outcome,
            gates_passed: mission.gates_passed(),
            gates_total: self.scenario.gates.len(),
            path_length: metrics.path_length,
            episode_reward: mission.total_reward,
            collision: metrics.collision,
            metrics: metrics.values.clone(),
        };
    }

    /// The current observation.
    pub fn observation(&self) -> &Observation {
        self.world.resource::<Observation>()
    }

    /// The current info.
    pub fn info(&self) -> &Info {
        &self.info
    }

    /// Whether the current episode has ended (or none has started).
    pub fn is_done(&self) -> bool {
        self.status != Status::Running
    }

    /// The observation space: `Dict { image: Box(0, 1, [3, 64, 64]), vector: Box }`.
    pub fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    /// The action space: `Discrete(actions.len())`.
    pub fn action_space(&self) -> &Space {
        &self.action_space
    }

    /// The observation as a space value (for membership checks).
    pub fn observation_value(&self) -> Value {
        let obs = self.observation();
        let mut items = Vec::new();
        if self.observation_space.get("image").is_some() {
            items.push(("image".to_string(), Value::Box(obs.image.clone())));
        }
        items.push(("vector".to_string(), Value::Box(obs.vector.clone())));
        Value::Dict(items)
    }

    /// The scenario of the current world (for a distribution, the world drawn for the current
    /// episode; [`Env::distribution`] is the file).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The scenario, shared.
    pub fn scenario_arc(&self) -> Arc<Scenario> {
        self.scenario.clone()
    }

    /// The static floor map.
    pub fn floor_map(&self) -> &FloorMap {
        self.world.resource::<FloorMap>()
    }

    /// The plugins this environment was built from.
    pub fn plugins(&self) -> &[String] {
        &self.plugins
    }

    /// Seed and episode index of the current episode.
    pub fn episode_id(&self) -> (u64, u64) {
        (self.seed.unwrap_or(self.scenario.seed), self.episode)
    }

    /// The streams of the current episode.
    pub fn streams(&self) -> RngStreams {
        *self.world.resource::<RngStreams>()
    }

    /// The step limit of the current episode (`timing.max_steps`, or what an `Auto` limit
    /// worked out from the episode's route).
    pub fn episode_limit(&self) -> u32 {
        self.world
            .get_resource::<crate::components::EpisodeLimit>()
            .map_or(u32::MAX, |l| l.0)
    }

    /// Ground truth about the robot.
    pub fn truth(&self) -> Truth {
        let mut q = self
            .world
            .try_query_filtered::<(&Pose2, &BodyVelocity), With<Robot>>()
            .expect("the core plugin registers the robot components");
        let (pose, vel) = q
            .single(&self.world)
            .expect("the core plugin spawns one robot");
        Truth {
            pose: *pose,
            velocity: (vel.v, vel.w),
            next_gate: self.world.resource::<MissionState>().next_gate,
        }
    }

    /// Ground truth about the people, in index order.
    pub fn people(&self) -> Vec<PersonTruth> {
        people_truth(&self.world)
    }

    /// The world, for plugins and recorders.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, mutably (for tests and tools that place things by hand). An environment of a
    /// scenario distribution builds a new world when a reset starts another (seed, episode), so
    /// what is placed here lasts until then.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }
}
