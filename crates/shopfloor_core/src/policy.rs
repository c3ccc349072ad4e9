//! Policies that drive an [`Env`](crate::env::Env) from outside: the [`Policy`] trait, a
//! uniformly random baseline, and the scripted gate follower (planned paths through the gate
//! midpoints using the true pose: the reference that proves a scenario is solvable).

use std::sync::Arc;

use rand::RngExt;

use crate::env::{Env, PersonTruth, Truth};
use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, wrap_angle};
use crate::observation::Observation;
use crate::perception::PerceivedPeople;
use crate::planning::{ClearanceGrid, point_segment_distance};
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

/// Per-target planning grids of a scenario: the clearance grid with virtual walls on every
/// other gate's line and beside the target gate's posts, so planned paths never miss a gate.
#[derive(Debug, Clone)]
pub struct GateGrids {
    grids: Vec<ClearanceGrid>,
    /// The map they were computed for: a policy drops grids of another world (a scenario
    /// distribution draws a new one each episode).
    map: FloorMap,
}

impl GateGrids {
    /// Computes the grids (about 10 ms for the factory; share them with `Arc`).
    pub fn new(map: &FloorMap, scenario: &Scenario) -> Self {
        let base = ClearanceGrid::new(map, crate::planning::grid_resolution(map.size));
        let margin = scenario.mission.miss_margin + 0.3;
        let lines: Vec<(Vec2, Vec2, Vec2, Vec2)> = map
            .gates
            .iter()
            .map(|g| {
                let a = g.across();
                (g.left - a * margin, g.left, g.right, g.right + a * margin)
            })
            .collect();
        let grids = (0..map.gates.len())
            .map(|target| {
                let mut walls = Vec::new();
                for (g, &(far_l, l, r, far_r)) in lines.iter().enumerate() {
                    walls.push((far_l, l));
                    walls.push((r, far_r));
                    if g != target {
                        walls.push((l, r));
                    }
                }
                base.with_virtual_walls(&walls)
            })
            .collect();
        Self {
            grids,
            map: map.clone(),
        }
    }

    /// The grid for planning toward gate `gate` (virtual walls on every other gate's line and
    /// beside this gate's posts).
    pub fn grid(&self, gate: usize) -> &ClearanceGrid {
        &self.grids[gate]
    }

    /// Number of grids (one per gate).
    pub fn len(&self) -> usize {
        self.grids.len()
    }

    /// Whether there are no gates.
    pub fn is_empty(&self) -> bool {
        self.grids.is_empty()
    }
}

/// Follows planned paths through each gate's midpoint, using the true pose.
///
/// For the due gate it plans (A*, string-pulled) to a point `approach` metres before the
/// gate's midpoint, then drives straight through to a point `exit` metres after it, steering by
/// pure pursuit: the forward action when the lookahead point is within `turn_threshold` of the
/// heading, else the strongest turn toward it.
#[derive(Debug, Clone)]
pub struct ScriptedPolicy {
    grids: Option<Arc<GateGrids>>,
    path: Vec<Vec2>,
    anchor: Vec2,
    planned_for: Option<usize>,
    /// Distance of the approach point before the gate, metres.
    pub approach: f64,
    /// Distance of the exit point after the gate, metres.
    pub exit: f64,
    /// Lookahead of the pure pursuit, metres.
    pub lookahead: f64,
    /// Heading error above which the policy turns, radians.
    pub turn_threshold: f64,
}

impl Default for ScriptedPolicy {
    fn default() -> Self {
        Self {
            grids: None,
            path: Vec::new(),
            anchor: Vec2::zeros(),
            planned_for: None,
            approach: 1.0,
            exit: 1.0,
            lookahead: 0.5,
            turn_threshold: 0.12,
        }
    }
}

impl ScriptedPolicy {
    /// A follower that shares precomputed grids (for many environments of one scenario).
    pub fn with_grids(grids: Arc<GateGrids>) -> Self {
        Self {
            grids: Some(grids),
            ..Self::default()
        }
    }

    /// Whether the follower holds planning grids of another world than `map`'s.
    pub fn holds_grids_of_another_map(&self, map: &FloorMap) -> bool {
        self.grids.as_ref().is_some_and(|g| g.map != *map)
    }

    fn plan(&mut self, ctx: &PolicyContext, gate: usize) {
        let grids = self
            .grids
            .get_or_insert_with(|| Arc::new(GateGrids::new(ctx.map, ctx.scenario)))
            .clone();
        let g = &ctx.map.gates[gate];
        let pos = ctx.truth.pose.position();
        let approach = g.mid - g.forward * self.approach;
        let exit = g.mid + g.forward * self.exit;
        let r = ctx.scenario.robot.footprint_radius + 0.08;
        // Already lined up in front of the gate: drive straight through.
        let ahead = (pos - g.mid).dot(&g.forward);
        let lateral = (pos - g.mid).dot(&g.across()).abs();
        // Just through the previous gate: leave it straight ahead to its exit point before
        // turning, so a sharp turn toward the next gate does not swing into its posts.
        let leaving = gate
            .checked_sub(1)
            .map(|k| &ctx.map.gates[k])
            .and_then(|prev| {
                let past = (pos - prev.mid).dot(&prev.forward);
                let side = (pos - prev.mid).dot(&prev.across()).abs();
                (past >= 0.0 && past < self.exit - 0.1 && side < prev.opening * 0.5)
                    .then(|| prev.mid + prev.forward * self.exit)
            });
        let from = leaving.unwrap_or(pos);
        self.path = if ahead > -self.approach - 0.2 && ahead < 0.0 && lateral < 0.25 {
            vec![exit]
        } else {
            let mut p = grids.grids[gate]
                .plan(from, approach, r, 0.35)
                .unwrap_or_else(|| vec![approach]);
            p.push(exit);
            if let Some(out) = leaving {
                p.insert(0, out);
            }
            p
        };
        self.anchor = pos;
        self.planned_for = Some(gate);
    }

    /// The pure-pursuit target on the planned route to the due gate (re-planning when the
    /// gate changed or the robot left the path); `None` once every gate is passed. Other
    /// route-following policies (`orca`) steer toward it too.
    pub fn route_target(&mut self, ctx: &PolicyContext) -> Option<Vec2> {
        let gate = ctx.truth.next_gate;
        if gate >= ctx.map.gates.len() {
            return None;
        }
        let pos = ctx.truth.pose.position();
        if self.planned_for != Some(gate) || self.path.is_empty() || self.off_path(pos) {
            self.plan(ctx, gate);
        }
        Some(self.lookahead_point(pos))
    }

    /// The pure-pursuit target on the current path.
    fn lookahead_point(&mut self, pos: Vec2) -> Vec2 {
        // Drop waypoints already reached.
        while self.path.len() > 1 && (self.path[0] - pos).norm() < self.lookahead {
            self.anchor = self.path.remove(0);
        }
        self.path[0]
    }

    fn off_path(&self, pos: Vec2) -> bool {
        let Some(&next) = self.path.first() else {
            return true;
        };
        point_segment_distance(pos, self.anchor, next) > 0.8
    }
}

/// Indices of the forward, strongest-left and strongest-right actions of a table.
pub fn steering_actions(s: &Scenario) -> (usize, usize, usize) {
    let a = &s.actions;
    let by = |f: &dyn Fn(usize) -> f64| {
        (0..a.len())
            .max_by(|&i, &j| f(i).total_cmp(&f(j)).then(j.cmp(&i)))
            .unwrap_or(0)
    };
    let forward = by(&|i| a[i].v - 10.0 * a[i].w.abs());
    let left = by(&|i| a[i].w);
    let right = by(&|i| -a[i].w);
    (forward, left, right)
}

impl Policy for ScriptedPolicy {
    fn name(&self) -> String {
        "scripted".into()
    }

    fn reset(&mut self, ctx: &PolicyContext) {
        self.path.clear();
        self.planned_for = None;
        if self.holds_grids_of_another_map(ctx.map) {
            self.grids = None;
        }
    }

    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        let (forward, left, right) = steering_actions(ctx.scenario);
        let Some(target) = self.route_target(ctx) else {
            return forward;
        };
        let pose = ctx.truth.pose;
        let pos = pose.position();
        let d = target - pos;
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
