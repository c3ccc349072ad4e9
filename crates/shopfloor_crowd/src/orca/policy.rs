//! The `orca` robot policy: the scripted follower's global route through the gates
//! (`ScriptedPolicy::route_target`, on the inflated cost grid), with ORCA between the robot and the people and static
//! obstacles, mapped onto the scenario's discrete action table.
//!
//! `orca` is a ground-truth policy, like `scripted`: it reads the true pose and, through
//! `PolicyContext::people`, every person's true position and velocity. `orca:perceived`
//! ([`OrcaPolicy::perceived`]) is the same planner reading the people the robot's sensors
//! track instead (`PolicyContext::perceived_people`, the lidar tracker of the bundled plugins:
//! positions and velocities estimated from the scans, people hidden from the lidar unknown, a
//! track's velocity zero until it has been seen twice); it still localises with the true pose,
//! as the scripted route does. Each step:
//!
//! 1. preferred velocity: toward the route's pure-pursuit point at the table's top speed;
//! 2. ORCA: the robot is the one responsive agent (radius `footprint_radius + margin`, speed
//!    limit the table's top speed, current velocity `v` along its heading); people are
//!    agents that keep their velocity (the robot takes the whole avoidance, since people of
//!    the built-in models do not avoid it); the floor's solids are obstacles;
//! 3. unicycle command: with `e` the angle from the heading to the ORCA velocity `u`,
//!    `v* = |u| max(cos e, 0)` and `w* = clamp(e / turn_time, -w_max, w_max)`;
//! 4. action: the entry `(v, w)` of the table nearest to `(v*, w*)`, each axis divided by the
//!    table's largest `|v|` and `|w|` (ties to the lower index).

use std::sync::Arc;

use super::obstacles::Obstacles;
use super::solver::{Agent, OrcaParams, OrcaSolver};
use shopfloor_core::geometry::{Vec2, wrap_angle};
use shopfloor_core::navigation::Navigator;
use shopfloor_core::observation::Observation;
use shopfloor_core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor_core::scenario::Scenario;

/// Where the policy learns about people.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PeopleSource {
    /// Every person's true position and velocity (`orca`).
    #[default]
    Truth,
    /// The tracks of the robot's people tracker (`orca:perceived`).
    Perceived,
}

/// The route follower with ORCA avoidance (see the module docs).
#[derive(Debug, Clone)]
pub struct OrcaPolicy {
    route: ScriptedPolicy,
    people: PeopleSource,
    obstacles: Option<Arc<Obstacles>>,
    solver: OrcaSolver,
    /// Time to turn through the heading error, seconds (sets `w*`).
    pub turn_time: f64,
    /// Extra radius the robot keeps from people and solids, metres.
    pub margin: f64,
}

impl Default for OrcaPolicy {
    fn default() -> Self {
        Self {
            route: ScriptedPolicy::default(),
            people: PeopleSource::Truth,
            obstacles: None,
            solver: OrcaSolver::new(Self::default_params()),
            turn_time: 0.25,
            margin: 0.05,
        }
    }
}

impl OrcaPolicy {
    /// The ORCA parameters of the policy: 10 m, 10 neighbours, 3 s for people, 2 s for
    /// solids (shorter than the pedestrians' 5 s: the robot drives close past gate posts).
    pub fn default_params() -> OrcaParams {
        OrcaParams {
            time_horizon: 3.0,
            time_horizon_obst: 2.0,
            ..OrcaParams::default()
        }
    }

    /// A policy sharing a precomputed navigator (when the scenario's gates can be routed) and
    /// obstacles (for many environments of one scenario; see [`Self::obstacles_for`]).
    pub fn with_shared(navigator: Option<Arc<Navigator>>, obstacles: Arc<Obstacles>) -> Self {
        Self {
            route: navigator.map_or_else(ScriptedPolicy::default, ScriptedPolicy::with_navigator),
            obstacles: Some(obstacles),
            ..Self::default()
        }
    }

    /// The same planner reading people from the robot's tracker (`orca:perceived`).
    pub fn perceived(self) -> Self {
        Self {
            people: PeopleSource::Perceived,
            ..self
        }
    }

    /// Where the policy learns about people.
    pub fn people_source(&self) -> PeopleSource {
        self.people
    }

    /// The static obstacles of a scenario as the policy sees them.
    pub fn obstacles_for(
        map: &shopfloor_core::floor_map::FloorMap,
        scenario: &Scenario,
    ) -> Obstacles {
        let p = Self::default_params();
        let reach =
            p.time_horizon_obst * top_speed(scenario) + scenario.robot.footprint_radius + 0.5;
        Obstacles::from_floor_map(map, scenario.floor.perimeter.is_none(), reach)
    }

    /// The ORCA velocity for the robot now, toward `target`.
    fn orca_velocity(&mut self, ctx: &PolicyContext, target: Vec2) -> Vec2 {
        let obstacles = self
            .obstacles
            .get_or_insert_with(|| Arc::new(Self::obstacles_for(ctx.map, ctx.scenario)))
            .clone();
        let pose = ctx.truth.pose;
        let pos = pose.position();
        let heading = Vec2::new(pose.theta.cos(), pose.theta.sin());
        let speed = top_speed(ctx.scenario);
        let preferred = (target - pos).try_normalize(1e-9).unwrap_or(heading) * speed;
        let mut agents = vec![Agent {
            position: pos,
            velocity: heading * ctx.truth.velocity.0,
            preferred,
            radius: ctx.scenario.robot.footprint_radius + self.margin,
            max_speed: speed,
            responsive: true,
        }];
        let person = |position: Vec2, velocity: Vec2, radius: f64| Agent {
            position,
            velocity,
            preferred: velocity,
            radius,
            max_speed: velocity.norm(),
            responsive: false,
        };
        match self.people {
            PeopleSource::Truth => agents.extend(
                ctx.people()
                    .into_iter()
                    .map(|p| person(p.position, p.velocity, p.radius)),
            ),
            PeopleSource::Perceived => {
                if let Some(seen) = ctx.perceived_people() {
                    agents.extend(
                        seen.tracks
                            .iter()
                            .map(|t| person(t.position, t.velocity, seen.person_radius)),
                    );
                }
            }
        }
        let dt = ctx.scenario.timing.control_period;
        self.solver.velocity_of(0, &agents, &obstacles, dt)
    }
}

/// The largest forward speed of the action table (at least a little above 0).
fn top_speed(s: &Scenario) -> f64 {
    s.actions.iter().map(|a| a.v).fold(0.0, f64::max).max(1e-3)
}

/// The action of `s`'s table nearest to the unicycle command for the 2-D velocity `u` at
/// heading `theta` (module docs, steps 3 and 4).
pub fn nearest_action(s: &Scenario, theta: f64, u: Vec2, turn_time: f64) -> usize {
    let v_scale = s
        .actions
        .iter()
        .map(|a| a.v.abs())
        .fold(0.0, f64::max)
        .max(1e-9);
    let w_scale = s
        .actions
        .iter()
        .map(|a| a.w.abs())
        .fold(0.0, f64::max)
        .max(1e-9);
    let speed = u.norm();
    let err = if speed > 1e-9 {
        wrap_angle(u.y.atan2(u.x) - theta)
    } else {
        0.0
    };
    let v_star = speed * err.cos().max(0.0);
    let w_star = (err / turn_time).clamp(-w_scale, w_scale);
    let cost = |i: usize| {
        let a = &s.actions[i];
        ((a.v - v_star) / v_scale).powi(2) + ((a.w - w_star) / w_scale).powi(2)
    };
    (0..s.actions.len())
        .min_by(|&i, &j| cost(i).total_cmp(&cost(j)).then(i.cmp(&j)))
        .unwrap_or(0)
}

impl Policy for OrcaPolicy {
    fn name(&self) -> String {
        match self.people {
            PeopleSource::Truth => "orca".into(),
            PeopleSource::Perceived => "orca:perceived".into(),
        }
    }

    fn reset(&mut self, ctx: &PolicyContext) {
        if self.route.holds_navigator_of_another_map(ctx.map) {
            // Another world (a scenario distribution's): its obstacles are rebuilt lazily.
            self.obstacles = None;
        }
        self.route.reset(ctx);
    }

    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        let Some(target) = self.route.route_target(ctx) else {
            return shopfloor_core::policy::steering_actions(ctx.scenario).0;
        };
        let u = self.orca_velocity(ctx, target);
        nearest_action(ctx.scenario, ctx.truth.pose.theta, u, self.turn_time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_action_follows_the_velocity_direction() {
        let s = Scenario::bundled("factory").unwrap();
        // Actions: 0 forward (0.5, 0), 1 left (0.15, 1), 2 right (0.15, -1).
        let ahead = Vec2::new(0.5, 0.0);
        assert_eq!(nearest_action(&s, 0.0, ahead, 0.25), 0);
        let left = Vec2::new(0.3, 0.4);
        assert_eq!(nearest_action(&s, 0.0, left, 0.25), 1);
        assert_eq!(nearest_action(&s, 0.0, Vec2::new(0.3, -0.4), 0.25), 2);
        // Behind: turn (either way), never drive on.
        assert_ne!(nearest_action(&s, 0.0, Vec2::new(-0.5, 0.01), 0.25), 0);
    }

    #[test]
    fn without_people_it_completes_the_factory_mission() {
        crate::test_support::assert_completes_factory(&mut OrcaPolicy::default(), 3);
    }
}
