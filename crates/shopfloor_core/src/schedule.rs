//! The tick schedule, the reset schedule, the [`Plugin`] trait and the [`SimBuilder`] that
//! assembles an [`Env`] from a scenario and plugins.
//!
//! Each tick runs the [`SimSystems`] sets in this order:
//!
//! 1. [`SimSystems::Decide`]: a policy writes the robot's `ProposedCommand` (the Env API writes
//!    it from the action it was given).
//! 2. [`SimSystems::Arbitrate`]: safety rules may override it, in the [`SafetySystems`] sets
//!    `Detect`, `Amend`, `Decide`, `Override`: a shield may amend the proposal, then each
//!    rule's request lands in the robot's
//!    [`SafetyRequests`](crate::components::SafetyRequests), the most restrictive one becomes its
//!    `CommandOverride`.
//! 3. [`SimSystems::Actuate`]: the proposal or the override is committed as `DriveCommand`
//!    (the diff-drive's wheel limits are applied in the physics step).
//! 4. [`SimSystems::Move`]: pedestrian models choose people's velocities (before them, in
//!    [`PeopleSystems::Flows`], people of `people.flows` leave at their sinks and enter at their
//!    sources).
//! 5. [`SimSystems::Physics`]: rapier sub-steps, poses, contacts become `Collision` messages.
//! 6. [`SimSystems::Mission`]: gate crossings, reward, termination and truncation.
//! 7. [`SimSystems::Perceive`]: sensors read the new state; the observation is assembled.
//! 8. [`SimSystems::Record`]: episode metrics and recorders.
//!
//! An episode starts with the reset schedule's [`ResetSystems`]: `Clear`, `Spawn`, `Populate`, `Init`,
//! then `Perceive` (the same sensor systems, so reset returns a first observation).
//! Both schedules are single-threaded and treat ambiguous system order as a build error, so a
//! run is deterministic by construction.

use std::collections::BTreeSet;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel, SingleThreadedExecutor};
use bevy_ecs::system::ScheduleSystem;

use crate::env::{Env, EnvError, MadeWorld, WorldMaker};
use crate::scenario::Scenario;

/// The phases of one tick, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SimSystems {
    /// A policy proposes a command.
    Decide,
    /// Safety rules may override it ([`SafetySystems`], in order).
    Arbitrate,
    /// The final command is committed (`DriveCommand`).
    Actuate,
    /// Pedestrian models set people's velocities.
    Move,
    /// Rapier steps and contacts.
    Physics,
    /// Gates, reward, termination, truncation.
    Mission,
    /// Sensors and observation assembly.
    Perceive,
    /// Metrics and recorders.
    Record,
}

impl SimSystems {
    /// All sets in tick order.
    pub const ORDER: [SimSystems; 8] = [
        SimSystems::Decide,
        SimSystems::Arbitrate,
        SimSystems::Actuate,
        SimSystems::Move,
        SimSystems::Physics,
        SimSystems::Mission,
        SimSystems::Perceive,
        SimSystems::Record,
    ];
}

/// The phases of safety inside [`SimSystems::Arbitrate`], in order.
///
/// 1. `Detect`: perception for the rules (a person detector's probability, an estimate of where
///    people are).
/// 2. `Amend`: filters that rewrite the proposal itself before the rules judge it (the route
///    shield replaces an action that would hit a wall by a clear one). Two of them writing the
///    same proposal must be ordered by their plugins (the build refuses an ambiguous order).
/// 3. `Decide`: each rule reads the proposal and the perception and, if it wants to, pushes a
///    [`SafetyRequest`](crate::components::SafetyRequest) into the robot's
///    [`SafetyRequests`](crate::components::SafetyRequests). Rules in this set may run in any
///    order: they do not see each other's requests, and the combination does not depend on
///    their order.
/// 4. `Override`: the core combines the requests, the most restrictive winning (see
///    [`SafetyRequests::most_restrictive`](crate::components::SafetyRequests::most_restrictive)),
///    into the robot's `CommandOverride`, which `SimSystems::Actuate` applies.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SafetySystems {
    /// Perception that rules read.
    Detect,
    /// Filters rewrite the proposal.
    Amend,
    /// Rules push their requests.
    Decide,
    /// The requests are combined into the override.
    Override,
}

/// People entering and leaving the floor (`people.flows`, see
/// [`crate::people::flows`]): one set in each schedule, between two of the core's.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PeopleSystems {
    /// Reset, after [`ResetSystems::Clear`] and before [`ResetSystems::Spawn`]: every flow's
    /// person leaves the floor and the flows' clocks restart.
    Park,
    /// Tick, after [`SimSystems::Actuate`] and before [`SimSystems::Move`]: people at their
    /// sinks leave, due arrivals enter.
    Flows,
    /// Reset, after [`ResetSystems::Populate`] and before [`ResetSystems::Init`]: each flow's
    /// `initial` people are put on the floor along its route (the robot and the other people
    /// are placed by then).
    Enter,
}

/// The phases of an episode reset, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ResetSystems {
    /// Forget the last episode's state.
    Clear,
    /// Place the robot.
    Spawn,
    /// Place people and other movable things (the robot's pose is known).
    Populate,
    /// Initialise sensors, filters and the mission from the new poses.
    Init,
    /// Take the first readings and assemble the first observation.
    Perceive,
}

/// Label of the tick schedule.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct TickSchedule;

/// Label of the reset schedule.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct ResetSchedule;

/// A piece of simulation: resources first, then systems in the [`SimSystems`] sets.
/// Mirrors Bevy's `Plugin` so Bevy users feel at home; an environment is built from a list
/// of plugins by [`SimBuilder`].
pub trait Plugin: Send + Sync + 'static {
    /// Adds resources and systems.
    fn build(&self, sim: &mut SimBuilder);
    /// A name for logs and errors.
    fn name(&self) -> &str {
        std::any::type_name::<Self>()
    }
}

/// Where an `add_*systems` call put its systems.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Tick(SimSystems),
    Safety(SafetySystems),
    Reset(ResetSystems),
    Perceive,
    Flows,
}

/// The systems a build added, in order: each call's phase and the Rust type of what it added
/// (a function's or closure's path), plus the observation layout's slots (its fill systems
/// capture them). A scenario distribution's environment keeps its schedules for a new world
/// whose build gives the same signature, so a plugin must derive any data its systems capture
/// from sections a distribution does not draw (sensors, observation, people's model), and read
/// the layout (floor, machines, gates, people's places) through resources and queries.
#[derive(Debug, Clone, PartialEq, Default)]
struct SystemsSignature {
    added: Vec<(Phase, &'static str)>,
    fields: Vec<crate::observation::FieldSlot>,
}

/// A builder's tick and reset schedules.
struct Schedules {
    tick: Schedule,
    reset: Schedule,
}

impl Schedules {
    fn new() -> Self {
        let mut tick = new_schedule(TickSchedule);
        // The tick's sets run in `SimSystems::ORDER`, each before the next (a chain).
        for pair in SimSystems::ORDER.windows(2) {
            tick.configure_sets(pair[0].before(pair[1]));
        }
        tick.configure_sets(
            (
                SafetySystems::Detect,
                SafetySystems::Amend,
                SafetySystems::Decide,
                SafetySystems::Override,
            )
                .chain()
                .in_set(SimSystems::Arbitrate),
        );
        // Rules only push requests whose combination is order-independent, so they need no
        // order among themselves.
        tick.configure_sets(SafetySystems::Decide.ambiguous_with(SafetySystems::Decide));
        tick.configure_sets(
            PeopleSystems::Flows
                .after(SimSystems::Actuate)
                .before(SimSystems::Move),
        );
        let mut reset = new_schedule(ResetSchedule);
        reset.configure_sets(
            (
                ResetSystems::Clear,
                ResetSystems::Spawn,
                ResetSystems::Populate,
                ResetSystems::Init,
                ResetSystems::Perceive,
            )
                .chain(),
        );
        reset.configure_sets(
            PeopleSystems::Park
                .after(ResetSystems::Clear)
                .before(ResetSystems::Spawn),
        );
        reset.configure_sets(
            PeopleSystems::Enter
                .after(ResetSystems::Populate)
                .before(ResetSystems::Init),
        );
        Self { tick, reset }
    }
}

/// What [`SimBuilder::finish_refill`] gives back: the refilled world, or the builder's parts
/// when its systems differ from the schedules kept.
enum Refill {
    /// The world, built for the new scenario; the kept schedules run it.
    Kept(Box<World>, Arc<Scenario>),
    /// The new world's systems differ: build it from scratch.
    Differs(Arc<Scenario>),
}

fn new_schedule(label: impl ScheduleLabel) -> Schedule {
    let mut s = Schedule::new(label);
    s.set_executor(SingleThreadedExecutor::new());
    s.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: LogLevel::Error,
        ..Default::default()
    });
    s
}

/// Assembles a world, its tick and reset schedules, and an [`Env`] around them.
pub struct SimBuilder {
    world: World,
    /// `None` while refilling a world whose schedules are kept: systems are only noted in
    /// `signature`.
    schedules: Option<Schedules>,
    signature: SystemsSignature,
    /// While refilling a world: the resource types `init_resource` has replaced so far.
    refilled: std::collections::HashSet<std::any::TypeId>,
    scenario: Arc<Scenario>,
    pedestrian_models: BTreeSet<String>,
    /// The scenario's plugin sections read so far (`crate::sections`).
    pub(crate) sections_read: BTreeSet<String>,
    plugins: Vec<String>,
    errors: Vec<String>,
    /// The plugins added so far, kept to rebuild the world of each episode of a distribution.
    recipe: PluginSet,
    /// A plugin was added by reference, so `recipe` cannot rebuild the world.
    recipe_incomplete: bool,
    /// How many plugins' `build` are running now: only top-level plugins enter the recipe (a
    /// plugin that adds others adds them again when the recipe rebuilds).
    depth: usize,
    /// The scenario distribution the world was drawn from, if it was.
    distribution: Option<Arc<Scenario>>,
}

impl SimBuilder {
    /// A builder for a (validated) scenario with the core plugin already added.
    ///
    /// For a scenario distribution ([`Scenario::is_distribution`]) the builder works on the
    /// world drawn for the scenario's seed and episode 0, and the environment it builds draws
    /// and rebuilds the world at every reset (with the plugins added here, which must then be
    /// added by value or shared: [`SimBuilder::add_plugin`], [`SimBuilder::add_shared_plugin`]).
    pub fn new(scenario: Scenario) -> Self {
        if !scenario.is_distribution() {
            return Self::for_world(scenario);
        }
        let distribution = Arc::new(scenario);
        let mut b = match distribution.draw_world(distribution.seed, 0) {
            Ok(world) => Self::for_world(world),
            Err(e) => {
                let mut b = Self::for_world((*distribution).clone());
                b.fail(e.to_string());
                b
            }
        };
        b.distribution = Some(distribution);
        b
    }

    /// A builder for one plain world (no distribution), with the core plugin added.
    pub(crate) fn for_world(scenario: Scenario) -> Self {
        Self::with_world(World::new(), scenario, Some(Schedules::new()))
    }

    /// A builder that refills `world`, the world of another draw of the same distribution,
    /// for `scenario`: its entities are despawned (its resources stay, to be overwritten by the
    /// plugins as an episode's reset overwrites them), and systems are only noted, since the
    /// environment keeps its schedules when [`SimBuilder::finish_refill`] finds the same.
    fn refill(mut world: World, scenario: Scenario) -> Self {
        let stale: Vec<Entity> = world
            .query_filtered::<Entity, Without<bevy_ecs::resource::IsResource>>()
            .iter(&world)
            .collect();
        for entity in stale {
            world.despawn(entity);
        }
        // The registry plugins add their fields to while building: it starts empty.
        world.remove_resource::<crate::observation::ObservationFields>();
        // So are the declared metrics: each draw's plugins declare their own.
        world.remove_resource::<crate::components::DeclaredMetrics>();
        Self::with_world(world, scenario, None)
    }

    fn with_world(world: World, scenario: Scenario, schedules: Option<Schedules>) -> Self {
        let mut b = Self {
            world,
            schedules,
            signature: SystemsSignature::default(),
            refilled: Default::default(),
            scenario: Arc::new(scenario),
            pedestrian_models: BTreeSet::new(),
            sections_read: BTreeSet::new(),
            plugins: Vec::new(),
            errors: Vec::new(),
            recipe: PluginSet::new(),
            recipe_incomplete: false,
            depth: 0,
            distribution: None,
        };
        // The core plugin is added by every builder, so the recipe leaves it out.
        b.plugins.push(crate::CorePlugin.name().to_string());
        b.depth += 1;
        crate::CorePlugin.build(&mut b);
        b.depth -= 1;
        b
    }

    /// The scenario being built.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The scenario, shared.
    pub fn scenario_arc(&self) -> Arc<Scenario> {
        self.scenario.clone()
    }

    /// Notes a change made on the builder itself, outside any plugin's `build`: a scenario
    /// distribution's rebuild, which replays the plugins, would lose it.
    fn touched_outside_plugins(&mut self) {
        if self.depth == 0 {
            self.recipe_incomplete = true;
        }
    }

    /// Adds a plugin (runs its `build` now).
    pub fn add_plugin(&mut self, plugin: impl Plugin) -> &mut Self {
        self.add_shared_plugin(Arc::new(plugin))
    }

    /// Adds a shared plugin (runs its `build` now).
    pub fn add_shared_plugin(&mut self, plugin: Arc<dyn Plugin>) -> &mut Self {
        self.plugins.push(plugin.name().to_string());
        self.depth += 1;
        plugin.build(self);
        self.depth -= 1;
        if self.depth == 0 {
            self.recipe.push(plugin);
        }
        self
    }

    /// Adds a plugin by reference. The builder cannot keep it, so an environment of a scenario
    /// distribution built this way fails: use [`SimBuilder::add_shared_plugin`] there. (So does
    /// one whose builder got systems, resources or fields outside any plugin's `build`.)
    pub fn add_boxed_plugin(&mut self, plugin: &dyn Plugin) -> &mut Self {
        self.plugins.push(plugin.name().to_string());
        self.depth += 1;
        plugin.build(self);
        self.depth -= 1;
        self.recipe_incomplete |= self.depth == 0;
        self
    }

    /// Names of the plugins added so far, in order.
    pub fn plugins(&self) -> &[String] {
        &self.plugins
    }

    /// Adds systems to a tick set.
    pub fn add_systems<M>(
        &mut self,
        set: SimSystems,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        self.touched_outside_plugins();
        self.signature
            .added
            .push((Phase::Tick(set), std::any::type_name_of_val(&systems)));
        if let Some(s) = &mut self.schedules {
            s.tick.add_systems(systems.in_set(set));
        }
        self
    }

    /// Adds systems to a safety phase (inside `SimSystems::Arbitrate`): a safety rule adds its
    /// decision system to `SafetySystems::Decide`.
    pub fn add_safety_systems<M>(
        &mut self,
        set: SafetySystems,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        self.touched_outside_plugins();
        self.signature
            .added
            .push((Phase::Safety(set), std::any::type_name_of_val(&systems)));
        if let Some(s) = &mut self.schedules {
            s.tick.add_systems(systems.in_set(set));
        }
        self
    }

    /// Adds systems to a reset phase.
    pub fn add_reset_systems<M>(
        &mut self,
        set: ResetSystems,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        self.touched_outside_plugins();
        self.signature
            .added
            .push((Phase::Reset(set), std::any::type_name_of_val(&systems)));
        if let Some(s) = &mut self.schedules {
            s.reset.add_systems(systems.in_set(set));
        }
        self
    }

    /// Adds the flows' systems: `tick` to [`PeopleSystems::Flows`], `reset` to
    /// [`PeopleSystems::Park`].
    pub(crate) fn add_flow_systems<M, N, O>(
        &mut self,
        tick: impl IntoScheduleConfigs<ScheduleSystem, M>,
        reset: impl IntoScheduleConfigs<ScheduleSystem, N>,
        enter: impl IntoScheduleConfigs<ScheduleSystem, O>,
    ) -> &mut Self {
        self.touched_outside_plugins();
        self.signature
            .added
            .push((Phase::Flows, std::any::type_name_of_val(&tick)));
        if let Some(s) = &mut self.schedules {
            s.tick.add_systems(tick.in_set(PeopleSystems::Flows));
            s.reset.add_systems(reset.in_set(PeopleSystems::Park));
            s.reset.add_systems(enter.in_set(PeopleSystems::Enter));
        }
        self
    }

    /// Adds sensor systems to both `SimSystems::Perceive` and `ResetSystems::Perceive`
    /// (`make` is called twice, once per schedule).
    pub fn add_perceive_systems<M, S: IntoScheduleConfigs<ScheduleSystem, M>>(
        &mut self,
        make: impl Fn() -> S,
    ) -> &mut Self {
        self.touched_outside_plugins();
        self.signature
            .added
            .push((Phase::Perceive, std::any::type_name_of_val(&make)));
        if let Some(s) = &mut self.schedules {
            s.tick.add_systems(make().in_set(SimSystems::Perceive));
            s.reset.add_systems(make().in_set(ResetSystems::Perceive));
        }
        self
    }

    /// Inserts a resource.
    pub fn insert_resource<R: Resource>(&mut self, r: R) -> &mut Self {
        self.touched_outside_plugins();
        self.world.insert_resource(r);
        self
    }

    /// Initialises a resource from its `Default`/`FromWorld` (a value already there stays).
    ///
    /// When a distribution's world is refilled for a new draw, the first `init_resource` of a
    /// type in the build replaces the last world's value, so the resource starts as in a world
    /// built afresh (state a plugin caches per world, such as a planned route, is not carried
    /// over).
    pub fn init_resource<R: Resource + FromWorld>(&mut self) -> &mut Self {
        self.touched_outside_plugins();
        if self.schedules.is_none() && self.refilled.insert(std::any::TypeId::of::<R>()) {
            let value = R::from_world(&mut self.world);
            self.world.insert_resource(value);
        } else {
            self.world.init_resource::<R>();
        }
        self
    }

    /// Makes room for messages of type `M` (bevy's `Messages<M>`, which systems read with
    /// `MessageReader`). A refilled world keeps its queue, emptied, so the readers' cursors stay
    /// in step with it.
    pub fn add_message<M: bevy_ecs::message::Message>(&mut self) -> &mut Self {
        self.touched_outside_plugins();
        match self.world.get_resource_mut::<Messages<M>>() {
            Some(mut queue) => queue.clear(),
            None => {
                self.world.init_resource::<Messages<M>>();
            }
        }
        self
    }

    /// The world being built.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world being built, mutably.
    pub fn world_mut(&mut self) -> &mut World {
        self.touched_outside_plugins();
        &mut self.world
    }

    /// Declares the per-episode metric `name`: every episode of this world starts with it at 0
    /// (the core's reset sets it right after clearing the metrics), so a plugin's counters need
    /// no reset system. Two reset systems that both wrote `EpisodeMetrics` would need an order
    /// (the reset schedule refuses an ambiguous one); declared metrics need none. A world whose
    /// plugins do not declare it has no such metric until a system adds to it.
    pub fn declare_metric(&mut self, name: &str) -> &mut Self {
        self.touched_outside_plugins();
        self.world
            .get_resource_or_insert_with(crate::components::DeclaredMetrics::default)
            .0
            .insert(name.to_string());
        self
    }

    /// Declares that a plugin implements the pedestrian model `name`.
    pub fn register_pedestrian_model(&mut self, name: &str) -> &mut Self {
        self.pedestrian_models.insert(name.to_string());
        self
    }

    /// The pedestrian models registered so far.
    pub fn pedestrian_models(&self) -> &BTreeSet<String> {
        &self.pedestrian_models
    }

    /// Records a configuration problem a plugin found while building (an unknown model
    /// parameter, a value out of range): [`SimBuilder::build`] then fails with every message
    /// recorded, in order. `Plugin::build` cannot return an error, so this is how it reports one.
    pub fn fail(&mut self, message: impl Into<String>) -> &mut Self {
        self.errors.push(message.into());
        self
    }

    /// Checks the assembly and builds the environment.
    pub fn build(self) -> Result<Env, EnvError> {
        self.build_with_signature().map(|(env, _)| env)
    }

    /// Builds the environment and says which systems it runs.
    fn build_with_signature(mut self) -> Result<(Env, SystemsSignature), EnvError> {
        if self.distribution.is_some() && self.recipe_incomplete {
            return Err(EnvError::Build(
                "a scenario distribution rebuilds its world every episode from its plugins: add \
                 plugins by value or shared (add_plugin, add_shared_plugin), not by reference, \
                 and add systems, resources and fields inside a plugin's build, not on the \
                 builder itself"
                    .into(),
            ));
        }
        self.finish_assembly()?;
        let Some(Schedules {
            mut tick,
            mut reset,
        }) = self.schedules.take()
        else {
            return Err(EnvError::Build(
                "internal: a refilling builder has no schedules to build".into(),
            ));
        };
        for (schedule, name) in [(&mut tick, "tick"), (&mut reset, "reset")] {
            schedule.initialize(&mut self.world).map_err(|e| {
                EnvError::Build(format!(
                    "{name} schedule: {}",
                    e.to_string(schedule.graph(), &self.world)
                ))
            })?;
        }
        let mut env = Env::from_parts(self.world, tick, reset, self.scenario, self.plugins);
        if let Some(distribution) = self.distribution {
            let maker = PluginWorlds {
                plugins: self.recipe,
                signature: self.signature.clone(),
            };
            env.set_distribution(distribution, Box::new(maker));
        }
        Ok((env, self.signature))
    }

    /// Ends a refilling build: the world, when its systems are the ones of `kept`.
    fn finish_refill(mut self, kept: &SystemsSignature) -> Result<Refill, EnvError> {
        self.finish_assembly()?;
        Ok(if self.signature == *kept {
            Refill::Kept(Box::new(self.world), self.scenario)
        } else {
            Refill::Differs(self.scenario)
        })
    }

    /// The checks every build makes once the plugins are in, then the observation's layout
    /// (and its fill systems).
    fn finish_assembly(&mut self) -> Result<(), EnvError> {
        if let Some(unread) = self.unread_sections() {
            self.errors.push(unread);
        }
        if !self.errors.is_empty() {
            return Err(EnvError::Build(self.errors.join("; ")));
        }
        let people = &self.scenario.people;
        if people.total() > 0 && !self.pedestrian_models.contains(&people.model) {
            return Err(EnvError::Build(format!(
                "people.model: unknown pedestrian model `{}` (registered: {}); \
                 add the plugin that provides it",
                people.model,
                self.pedestrian_models
                    .iter()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        crate::observation::finish_observation(self).map_err(EnvError::Build)?;
        self.signature.fields = self
            .world
            .resource::<crate::observation::ObservationLayout>()
            .fields
            .clone();
        Ok(())
    }
}

/// An ordered list of plugins that builds environments for any scenario: the way callers tell
/// trainers, evaluators and bindings which plugins make up a world.
#[derive(Clone, Default)]
pub struct PluginSet {
    plugins: Vec<Arc<dyn Plugin>>,
}

impl PluginSet {
    /// An empty set (the core plugin is always added by [`SimBuilder::new`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a plugin.
    pub fn with(mut self, plugin: impl Plugin) -> Self {
        self.plugins.push(Arc::new(plugin));
        self
    }

    /// Appends a shared plugin.
    pub fn push(&mut self, plugin: Arc<dyn Plugin>) {
        self.plugins.push(plugin);
    }

    /// Names of the plugins, in order.
    pub fn names(&self) -> Vec<String> {
        self.plugins.iter().map(|p| p.name().to_string()).collect()
    }

    /// Builds an environment for a scenario with these plugins.
    pub fn build(&self, scenario: Scenario) -> Result<Env, EnvError> {
        let mut b = SimBuilder::new(scenario);
        for p in &self.plugins {
            b.add_shared_plugin(p.clone());
        }
        b.build()
    }

    /// Builds an environment for one plain world (what a distribution's environment does at
    /// a reset when the new world's systems differ), and says which systems it runs.
    fn build_world(&self, world: Scenario) -> Result<(Env, SystemsSignature), EnvError> {
        let mut b = SimBuilder::for_world(world);
        for p in &self.plugins {
            b.add_shared_plugin(p.clone());
        }
        b.build_with_signature()
    }

    /// Refills `ecs`, the world of another draw, for `world` (what a distribution's environment
    /// does at each reset): [`Refill::Kept`] when the plugins add the systems of `kept`.
    fn refill_world(
        &self,
        ecs: World,
        world: Scenario,
        kept: &SystemsSignature,
    ) -> Result<Refill, EnvError> {
        let mut b = SimBuilder::refill(ecs, world);
        for p in &self.plugins {
            b.add_shared_plugin(p.clone());
        }
        b.finish_refill(kept)
    }
}

/// Makes the worlds of a distribution's environment with its plugins, keeping the schedules
/// while the draws' plugins add the same systems.
struct PluginWorlds {
    plugins: PluginSet,
    /// The systems the environment's schedules run now.
    signature: SystemsSignature,
}

impl WorldMaker for PluginWorlds {
    fn make(&mut self, world: World, drawn: Scenario) -> Result<MadeWorld, EnvError> {
        match self.plugins.refill_world(world, drawn, &self.signature)? {
            Refill::Kept(world, scenario) => Ok(MadeWorld::Refilled(world, scenario)),
            Refill::Differs(scenario) => {
                let (env, signature) = self.plugins.build_world(Arc::unwrap_or_clone(scenario))?;
                self.signature = signature;
                Ok(MadeWorld::Built(Box::new(env)))
            }
        }
    }

    fn build(&mut self, world: Scenario) -> Result<Env, EnvError> {
        let (env, signature) = self.plugins.build_world(world)?;
        self.signature = signature;
        Ok(env)
    }
}

impl std::fmt::Debug for PluginSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}
