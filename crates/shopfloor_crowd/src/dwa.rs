//! The `dwa` baseline: a Nav2-style classical stack built from the same pieces as the other
//! route followers. The global route is the scripted follower's (the inflated cost grid's A*
//! route through the gates, planned and followed from the true pose); the local controller is
//! a dynamic-window planner in the manner of Nav2's DWB: it rolls out the velocity window (here
//! the scenario's action table, the only commands an `Env` takes: every action for
//! [`DwaPolicy::first`] seconds, then every action again for [`DwaPolicy::second`], so
//! `n * n` trajectories) and scores each with DWB's critics:
//!
//! - obstacles: a trajectory whose footprint comes within `footprint_radius + margin` of a solid
//!   (on the cost grid) or of a person (moving at their velocity) is dropped; the others pay
//!   the highest inflated cost they cross, and a closeness cost to people;
//! - path distance: the distance of the trajectory's end from the route;
//! - goal distance: the route length left from the end's place along the route to the point
//!   [`DwaPolicy::horizon`] metres ahead of the robot;
//! - path align: the end heading against the route's direction there.
//!
//! The first action of the cheapest trajectory is taken (when every trajectory is dropped, the
//! one that keeps farthest from solids and people). `dwa` reads every person's true position and
//! velocity (`PolicyContext::people`); `dwa:perceived` ([`DwaPolicy::perceived`]) the people the
//! robot's lidar tracker perceives, like `orca:perceived`.

use crate::orca::PeopleSource;
use shopfloor_core::components::Pose2;
use shopfloor_core::geometry::{Vec2, wrap_angle};
use shopfloor_core::navigation::local::{clearance_bound, rollout};
use shopfloor_core::observation::Observation;
use shopfloor_core::policy::{Policy, PolicyContext, ScriptedPolicy, steering_actions};

/// The DWA route follower (see the module docs).
#[derive(Debug, Clone)]
pub struct DwaPolicy {
    route: ScriptedPolicy,
    people: PeopleSource,
    /// Seconds the first action of a trajectory is held.
    pub first: f64,
    /// Seconds the second action is held after it.
    pub second: f64,
    /// How far ahead along the route the goal critic measures, metres.
    pub horizon: f64,
    /// Clearance kept beyond the footprint from solids and people, metres.
    pub margin: f64,
    /// Critic weights: path distance, goal distance, path align, inflated cost, people.
    pub weights: [f64; 5],
}

impl Default for DwaPolicy {
    fn default() -> Self {
        Self {
            route: ScriptedPolicy::default(),
            people: PeopleSource::Truth,
            first: 0.5,
            second: 1.0,
            horizon: 2.0,
            margin: 0.05,
            weights: [1.0, 1.0, 0.3, 0.5, 2.0],
        }
    }
}

/// A person as the planner sees them: position, velocity, radius.
type Mover = (Vec2, Vec2, f64);

impl DwaPolicy {
    /// The same planner reading people from the robot's tracker (`dwa:perceived`).
    pub fn perceived(self) -> Self {
        Self {
            people: PeopleSource::Perceived,
            ..self
        }
    }

    /// A planner sharing a route follower set up elsewhere (its navigator).
    pub fn with_route(route: ScriptedPolicy) -> Self {
        Self {
            route,
            ..Self::default()
        }
    }

    fn movers(&self, ctx: &PolicyContext) -> Vec<Mover> {
        match self.people {
            PeopleSource::Truth => ctx
                .people()
                .iter()
                .map(|p| (p.position, p.velocity, p.radius))
                .collect(),
            PeopleSource::Perceived => ctx.perceived_people().map_or_else(Vec::new, |pp| {
                pp.tracks
                    .iter()
                    .map(|t| (t.position, t.velocity, pp.person_radius))
                    .collect()
            }),
        }
    }
}

/// What one trajectory costs, or why it is dropped.
struct Scored {
    first: usize,
    /// `None` when the trajectory is dropped.
    cost: Option<f64>,
    /// The least clearance from solids and people beyond the footprint (for a fallback).
    clearance: f64,
}

impl Policy for DwaPolicy {
    fn name(&self) -> String {
        match self.people {
            PeopleSource::Truth => "dwa".into(),
            PeopleSource::Perceived => "dwa:perceived".into(),
        }
    }

    fn reset(&mut self, ctx: &PolicyContext) {
        self.route.reset(ctx);
    }

    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        let forward = steering_actions(ctx.scenario).0;
        if self.route.route_target(ctx).is_none() {
            return forward;
        }
        let (Some(tracker), Some(nav)) = (self.route.tracker(), self.route.navigator_held()) else {
            return forward;
        };
        let grid = nav.grid();
        let route = tracker.route();
        let s = &ctx.scenario;
        let dt = s.timing.control_period;
        let pose = ctx.truth.pose;
        let r = s.robot.footprint_radius + self.margin;
        let movers = self.movers(ctx);
        let goal_s = tracker.s() + self.horizon;
        let (n1, n2) = (
            (self.first / dt).round().max(1.0) as usize,
            (self.second / dt).round().max(1.0) as usize,
        );
        let mut scored = Vec::with_capacity(s.actions.len() * s.actions.len());
        for (i, a) in s.actions.iter().enumerate() {
            let head = rollout(pose, a.v, a.w, dt, n1);
            let mid = *head.last().expect("a rollout has a pose");
            for b in &s.actions {
                let tail = rollout(mid, b.v, b.w, dt, n2);
                let poses: Vec<Pose2> = head.iter().chain(&tail).copied().collect();
                scored.push(self.score(
                    i,
                    &poses,
                    dt,
                    r,
                    grid,
                    route,
                    goal_s,
                    tracker.s(),
                    &movers,
                ));
            }
        }
        let best = scored
            .iter()
            .filter_map(|t| t.cost.map(|c| (c, t.first)))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
            .map(|(_, first)| first);
        best.unwrap_or_else(|| {
            scored
                .iter()
                .max_by(|a, b| {
                    a.clearance
                        .total_cmp(&b.clearance)
                        .then(b.first.cmp(&a.first))
                })
                .map_or(forward, |t| t.first)
        })
    }
}

impl DwaPolicy {
    #[allow(clippy::too_many_arguments)]
    fn score(
        &self,
        first: usize,
        poses: &[Pose2],
        dt: f64,
        r: f64,
        grid: &shopfloor_core::navigation::CostGrid,
        route: &shopfloor_core::navigation::Route,
        goal_s: f64,
        s_now: f64,
        movers: &[Mover],
    ) -> Scored {
        let mut clearance = f64::INFINITY;
        let mut worst_cost = 0u8;
        let mut people_cost = 0.0f64;
        for (k, p) in poses.iter().enumerate() {
            let q = p.position();
            clearance = clearance.min(clearance_bound(grid, q) - r);
            if let Some(c) = grid.cell(q) {
                worst_cost = worst_cost.max(grid.cost(c));
            }
            let t = (k + 1) as f64 * dt;
            for &(m, v, rm) in movers {
                let gap = (q - (m + v * t)).norm() - rm - r;
                clearance = clearance.min(gap);
                people_cost = people_cost.max((-gap.max(0.0) / 0.5).exp());
            }
        }
        if clearance < 0.0 {
            return Scored {
                first,
                cost: None,
                clearance,
            };
        }
        let end = *poses.last().expect("a trajectory has poses");
        let (s_end, path_distance) = route.project(end.position(), s_now - 1.0, goal_s + 1.0);
        let goal_distance = (goal_s - s_end).max(0.0);
        let dir = route.direction_at(s_end);
        let align = wrap_angle(dir.y.atan2(dir.x) - end.theta).abs() / std::f64::consts::PI;
        let w = &self.weights;
        let cost = w[0] * path_distance
            + w[1] * goal_distance
            + w[2] * align
            + w[3] * worst_cost as f64 / 254.0
            + w[4] * people_cost;
        Scored {
            first,
            cost: Some(cost),
            clearance,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_people_it_completes_the_factory_mission() {
        let mut policy = DwaPolicy::default();
        crate::test_support::assert_completes_factory(&mut policy, 3);
        assert_eq!(policy.name(), "dwa");
        assert_eq!(DwaPolicy::default().perceived().name(), "dwa:perceived");
    }
}
