//! Policies that drive an [`Env`] from outside: the [`Policy`] trait, a
//! uniformly random baseline, and the scripted gate follower (the global route through the
//! gates' openings on the inflated cost grid, followed with the true pose: the reference that
//! proves a scenario is solvable).

use std::sync::Arc;

use rand::RngExt;

use crate::env::{Env, PersonTruth, Truth};
use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, wrap_angle};
use crate::navigation::{Navigator, RouteTracker, WorldNavigator};
use crate::observation::Observation;
use crate::perception::PerceivedPeople;
use crate::rng::{RngStreams, SimRng};
use crate::scenario::Scenario;

/// What a policy may look at besides the observation.
#[derive(Debug, Clone, Copy)]
pub struct PolicyContext<'a> {
    /// Ground truth (only privileged policies such as the scripted follower use it).
    pub truth: Truth,
    /// The static map.
    pub map: &'a FloorMap,
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The episode's random streams.
    pub streams: RngStreams,
    /// The world, read only for [`Self::people`].
    world: &'a bevy_ecs::world::World,
}

impl<'a> PolicyContext<'a> {
    /// What `env` shows a policy now: its ground truth, map, scenario and random streams.
    pub fn from_env(env: &'a Env) -> Self {
        Self {
            truth: env.truth(),
            map: env.floor_map(),
            scenario: env.scenario(),
            streams: env.streams(),
            world: env.world(),
        }
    }

    /// Ground truth about the people (positions, velocities, radii, in index order); only
    /// privileged policies such as `orca` use it.
    pub fn people(&self) -> Vec<PersonTruth> {
        crate::env::people_truth(self.world)
    }

    /// The people the robot's sensors track (no ground truth; see
    /// [`crate::perception`]), or `None` when no tracker runs (the bundled one needs
    /// `sensors.lidar`).
    pub fn perceived_people(&self) -> Option<&'a PerceivedPeople> {
        self.robot_component::<PerceivedPeople>()
    }

    /// The navigator of the world, when the world keeps a route for its robot (a route field
    /// is observed or the reward measures route progress).
    pub fn world_navigator(&self) -> Option<Arc<Navigator>> {
        self.world
            .get_resource::<WorldNavigator>()
            .map(|n| n.0.clone())
    }

    /// A component of the robot entity, read only: what sensors and plugins put on the robot
    /// (a custom policy can read its own plugin's perception this way).
    pub fn robot_component<T: bevy_ecs::component::Component>(&self) -> Option<&'a T> {
        let mut q = self
            .world
            .try_query_filtered::<&T, bevy_ecs::query::With<crate::components::Robot>>()?;
        q.iter(self.world).next()
    }
}

/// Chooses an action index each step.
pub trait Policy: Send {
    /// Name for reports.
    fn name(&self) -> String;
    /// Called after each `Env::reset`.
    fn reset(&mut self, _ctx: &PolicyContext) {}
    /// The action for the current observation.
    fn act(&mut self, observation: &Observation, ctx: &PolicyContext) -> usize;
}

/// Uniformly random actions from the episode's `policy.random` stream.
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    rng: SimRng,
}

impl Default for RandomPolicy {
    fn default() -> Self {
        Self {
            rng: crate::rng::derive_rng(0, 0, "policy.random"),
        }
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> String {
        "random".into()
    }
    fn reset(&mut self, ctx: &PolicyContext) {
        self.rng = ctx.streams.stream("policy.random");
    }
    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        self.rng.random_range(0..ctx.scenario.actions.len())
    }
}

/// The scripted follower's pure-pursuit distance along the route, metres (its default
/// `lookahead`; the route shield aims its turns the same way).
pub const PURSUIT_LOOKAHEAD_M: f64 = 0.5;
/// A route turn sharper than this is pursued as a corner, radians (the default `corner`).
pub const PURSUIT_CORNER_RAD: f64 = 0.6;
/// How long the follower holds an action when vetting it, seconds (the default
/// `check_horizon`, and the route shield's default `horizon_s`).
pub const VET_HORIZON_S: f64 = 0.8;
/// Clearance the follower's vetting keeps beyond the footprint, metres (and the shield's
/// default `margin_m`).
pub const VET_MARGIN_M: f64 = 0.01;
/// A route corner nearer than this no longer holds the pursuit point: the robot is at it,
/// metres.
pub const PURSUIT_REACHED_M: f64 = 0.1;

/// Follows the robot's global route through the gates (the inflated cost grid's A* route of
/// [`crate::navigation`], through each gate's opening in its forward direction), planned and
/// followed from the true pose: the privileged reference that proves a world drivable.
///
/// It steers by pure pursuit of the route's point `lookahead` metres ahead (or of the first
/// corner before it where the route turns by more than `corner` radians, so it does not cut
/// corners): the forward action when that point is within `turn_threshold` of the heading, else
/// the strongest turn toward it. The chosen action is vetted on the cost grid: held for
/// `check_horizon` seconds it must keep the footprint clear of every solid; otherwise the
/// clear action that turns most toward the point is taken (the one that keeps farthest from
/// solids when none is clear). The route is replanned as the robot's is ([`RouteTracker`]):
/// when the robot strays more than `navigation.route.replan.off_route_m` from it or is held up.
#[derive(Debug, Clone)]
pub struct ScriptedPolicy {
    navigator: Option<Arc<Navigator>>,
    tracker: Option<RouteTracker>,
    steps: u64,
    /// Distance of the pursued point along the route, metres.
    pub lookahead: f64,
    /// Heading error above which the policy turns, radians.
    pub turn_threshold: f64,
    /// A turn of the route sharper than this is pursued as a corner, radians.
    pub corner: f64,
    /// How long an action is held when vetting it, seconds.
    pub check_horizon: f64,
}

impl Default for ScriptedPolicy {
    fn default() -> Self {
        Self {
            navigator: None,
            tracker: None,
            steps: 0,
            lookahead: PURSUIT_LOOKAHEAD_M,
            turn_threshold: 0.12,
            corner: PURSUIT_CORNER_RAD,
            check_horizon: VET_HORIZON_S,
        }
    }
}

impl ScriptedPolicy {
    /// A follower that shares a precomputed navigator (for many environments of one world).
    pub fn with_navigator(navigator: Arc<Navigator>) -> Self {
        Self {
            navigator: Some(navigator),
            ..Self::default()
        }
    }

    /// Whether the follower holds a navigator of another world than `map`'s.
    pub fn holds_navigator_of_another_map(&self, map: &FloorMap) -> bool {
        self.navigator.as_ref().is_some_and(|n| n.map() != map)
    }

    /// The navigator of the context's world: the one held, the world's own (when it keeps a
    /// route for its robot), or a new one; `None` when the world's gates cannot be routed.
    fn navigator(&mut self, ctx: &PolicyContext) -> Option<Arc<Navigator>> {
        if let Some(n) = &self.navigator
            && n.is_for(ctx.map, ctx.scenario)
        {
            return Some(n.clone());
        }
        let n = ctx
            .world_navigator()
            .filter(|n| n.is_for(ctx.map, ctx.scenario))
            .or_else(|| Navigator::new(ctx.map, ctx.scenario).ok().map(Arc::new))?;
        self.navigator = Some(n.clone());
        Some(n)
    }

    /// The pure-pursuit target on the route to the due gate (planned at the episode's first
    /// call, followed and replanned after); `None` once every gate is passed. Other
    /// route-following policies (`orca`, `dwa`) steer toward it too.
    pub fn route_target(&mut self, ctx: &PolicyContext) -> Option<Vec2> {
        let gate = ctx.truth.next_gate;
        if gate >= ctx.map.gates.len() {
            return None;
        }
        let pos = ctx.truth.pose.position();
        let time = self.steps as f64 * ctx.scenario.timing.control_period;
        self.steps += 1;
        let Some(nav) = self.navigator(ctx) else {
            return Some(ctx.map.gates[gate].mid);
        };
        match &mut self.tracker {
            Some(t) => {
                t.update(&nav, pos, gate, time, &[]);
            }
            None => self.tracker = Some(RouteTracker::start(&nav, pos, gate, time)),
        }
        self.tracker
            .as_ref()
            .map(|t| t.pursuit_point(self.lookahead, self.corner, PURSUIT_REACHED_M))
    }

    /// The action toward `target` by pure pursuit, vetted on the cost grid (see the type's
    /// docs). A turn is vetted over the time it takes to face the target (up to a half turn),
    /// so a U-turn goes round on the side with room.
    fn steer(&self, ctx: &PolicyContext, target: Vec2) -> usize {
        let (forward, left, right) = steering_actions(ctx.scenario);
        let pose = ctx.truth.pose;
        let d = target - pose.position();
        let err = wrap_angle(d.y.atan2(d.x) - pose.theta);
        let wanted = if err.abs() <= self.turn_threshold {
            forward
        } else if err > 0.0 {
            left
        } else {
            right
        };
        let Some(nav) = &self.navigator else {
            return wanted;
        };
        let r = ctx.scenario.robot.footprint_radius + VET_MARGIN_M;
        crate::navigation::local::vet_action(
            nav.grid(),
            ctx.scenario,
            pose,
            err,
            wanted,
            self.check_horizon,
            r,
        )
    }

    /// The navigator the follower holds, once it planned a route.
    pub fn navigator_held(&self) -> Option<&Navigator> {
        self.navigator.as_deref()
    }

    /// The route being followed, once planned.
    pub fn tracker(&self) -> Option<&RouteTracker> {
        self.tracker.as_ref()
    }
}

pub use crate::navigation::local::steering_actions;

impl Policy for ScriptedPolicy {
    fn name(&self) -> String {
        "scripted".into()
    }

    fn reset(&mut self, ctx: &PolicyContext) {
        self.tracker = None;
        self.steps = 0;
        if self.holds_navigator_of_another_map(ctx.map) {
            self.navigator = None;
        }
    }

    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        match self.route_target(ctx) {
            Some(target) => self.steer(ctx, target),
            None => steering_actions(ctx.scenario).0,
        }
    }
}

/// The goal-seeking baseline (robot_sf's and the crowd-navigation field's "goal" policy):
/// heads straight for the due gate, through its middle to a point
/// [`GoalSeekingPolicy::beyond`] past it along its forward axis, with no route, no map and
/// no eye for people; it turns when the heading error exceeds `turn_threshold`.
#[derive(Debug, Clone)]
pub struct GoalSeekingPolicy {
    /// Heading error above which the policy turns, radians.
    pub turn_threshold: f64,
    /// How far past the gate's middle it aims once the gate is close, metres.
    pub beyond: f64,
}

impl Default for GoalSeekingPolicy {
    fn default() -> Self {
        Self {
            turn_threshold: 0.12,
            beyond: 0.6,
        }
    }
}

impl Policy for GoalSeekingPolicy {
    fn name(&self) -> String {
        "goal".into()
    }

    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        let (forward, left, right) = steering_actions(ctx.scenario);
        let Some(gate) = ctx.map.gates.get(ctx.truth.next_gate) else {
            return forward;
        };
        let pose = ctx.truth.pose;
        // Aim at the gate's middle from afar, and through it once within a metre of its line,
        // so the robot crosses in the gate's direction rather than stopping on it.
        let before = (gate.mid - pose.position()).dot(&gate.forward);
        let target = if before > 1.0 {
            gate.mid - gate.forward * 0.3
        } else {
            gate.mid + gate.forward * self.beyond
        };
        let d = target - pose.position();
        let err = wrap_angle(d.y.atan2(d.x) - pose.theta);
        if err.abs() <= self.turn_threshold {
            forward
        } else if err > 0.0 {
            left
        } else {
            right
        }
    }
}
