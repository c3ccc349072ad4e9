//! The `social_force` robot policy (the crowd-navigation field's social-force baseline, as
//! robot_sf and CrowdNav's `socialforce` policy have it): the scripted follower's global route
//! (`ScriptedPolicy::route_target`, on the inflated cost grid, which keeps it off the walls),
//! with the robot driven as a social-force particle among the people (Helbing & Molnár 1995),
//! mapped onto the scenario's discrete action table. `social_force:perceived`
//! ([`SocialForcePolicy::perceived`]) reads the people the lidar tracks instead of the truth.
//!
//! Each step, with `v` the robot's velocity along its heading:
//!
//! 1. driving force `(v0 e - v) / tau`, `e` toward the route's pure-pursuit point, `v0` the
//!    action table's top speed;
//! 2. for every person within `range` (centre to centre), the repulsion
//!    `a exp((r_robot + r_person - d) / b) w n`, `n` the unit vector from the person to the
//!    robot, `w = lambda + (1 - lambda) (1 + cos phi) / 2` the anisotropy (`phi` between the
//!    robot's heading and the direction to the person: people ahead push harder);
//! 3. the new velocity `v + dt f`, its speed capped at `v0`, becomes the action of the table
//!    nearest to its unicycle command ([`crate::orca::policy::nearest_action`]).
//!
//! Defaults: `tau` 0.5 s, `a` 2.1 m/s², `b` 0.3 m, `lambda` 0.35, `range` 3 m (Helbing &
//! Molnár's and PySocialForce's orders of magnitude for a pedestrian-sized agent).

use crate::orca::PeopleSource;
use crate::orca::policy::nearest_action;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::observation::Observation;
use shopfloor_core::policy::{Policy, PolicyContext, ScriptedPolicy, steering_actions};

/// The route follower driven by social forces (see the module docs).
#[derive(Debug, Clone)]
pub struct SocialForcePolicy {
    route: ScriptedPolicy,
    people: PeopleSource,
    /// Relaxation time of the driving force, seconds.
    pub tau: f64,
    /// Strength of a person's repulsion, m/s².
    pub a: f64,
    /// Range of a person's repulsion, metres.
    pub b: f64,
    /// Weight of people behind the robot (1: as strong as ahead).
    pub lambda: f64,
    /// People farther than this (centre to centre) exert nothing, metres.
    pub range: f64,
    /// Time to turn through the heading error when choosing the action, seconds.
    pub turn_time: f64,
}

impl Default for SocialForcePolicy {
    fn default() -> Self {
        Self {
            route: ScriptedPolicy::default(),
            people: PeopleSource::Truth,
            tau: 0.5,
            a: 2.1,
            b: 0.3,
            lambda: 0.35,
            range: 3.0,
            turn_time: 0.25,
        }
    }
}

impl SocialForcePolicy {
    /// The same policy reading people from the robot's tracker (`social_force:perceived`).
    pub fn perceived(self) -> Self {
        Self {
            people: PeopleSource::Perceived,
            ..self
        }
    }

    /// The people as the policy sees them: position and body radius.
    fn people(&self, ctx: &PolicyContext) -> Vec<(Vec2, f64)> {
        match self.people {
            PeopleSource::Truth => ctx
                .people()
                .into_iter()
                .map(|p| (p.position, p.radius))
                .collect(),
            PeopleSource::Perceived => ctx
                .perceived_people()
                .map(|seen| {
                    seen.tracks
                        .iter()
                        .map(|t| (t.position, seen.person_radius))
                        .collect()
                })
                .unwrap_or_default(),
        }
    }

    /// The velocity the forces give the robot this step, toward `target`.
    pub fn velocity(&self, ctx: &PolicyContext, target: Vec2) -> Vec2 {
        let pose = ctx.truth.pose;
        let v0 = ctx
            .scenario
            .actions
            .iter()
            .map(|a| a.v)
            .fold(0.0, f64::max)
            .max(1e-3);
        let robot = Particle {
            position: pose.position(),
            heading: pose.theta,
            speed: ctx.truth.velocity.0,
            radius: ctx.scenario.robot.footprint_radius,
        };
        let dt = ctx.scenario.timing.control_period;
        self.step(&robot, v0, target, &self.people(ctx), dt)
    }

    /// One step of the model for `robot` toward `target` at top speed `v0` among `people`
    /// (position, radius): the new velocity (module docs, steps 1-3).
    pub fn step(
        &self,
        robot: &Particle,
        v0: f64,
        target: Vec2,
        people: &[(Vec2, f64)],
        dt: f64,
    ) -> Vec2 {
        let heading = Vec2::new(robot.heading.cos(), robot.heading.sin());
        let v = heading * robot.speed;
        let e = (target - robot.position)
            .try_normalize(1e-9)
            .unwrap_or(heading);
        let mut f = (e * v0 - v) / self.tau;
        for &(p, r) in people {
            let away = robot.position - p;
            let d = away.norm();
            if d > self.range || d < 1e-9 {
                continue;
            }
            let n = away / d;
            let cos_phi = heading.dot(&(-n));
            let w = self.lambda + (1.0 - self.lambda) * (1.0 + cos_phi) / 2.0;
            f += n * (self.a * ((robot.radius + r - d) / self.b).exp() * w);
        }
        let u = v + f * dt;
        let speed = u.norm();
        if speed > v0 { u * (v0 / speed) } else { u }
    }
}

/// The robot as the model moves it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Particle {
    /// Position, metres.
    pub position: Vec2,
    /// Heading, radians.
    pub heading: f64,
    /// Speed along the heading, m/s.
    pub speed: f64,
    /// Footprint radius, metres.
    pub radius: f64,
}

impl Policy for SocialForcePolicy {
    fn name(&self) -> String {
        match self.people {
            PeopleSource::Truth => "social_force".into(),
            PeopleSource::Perceived => "social_force:perceived".into(),
        }
    }

    fn reset(&mut self, ctx: &PolicyContext) {
        self.route.reset(ctx);
    }

    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        let Some(target) = self.route.route_target(ctx) else {
            return steering_actions(ctx.scenario).0;
        };
        let u = self.velocity(ctx, target);
        nearest_action(ctx.scenario, ctx.truth.pose.theta, u, self.turn_time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_people_it_completes_the_factory_mission() {
        crate::test_support::assert_completes_factory(&mut SocialForcePolicy::default(), 2);
    }

    #[test]
    fn people_ahead_slow_and_deflect_the_robot_and_people_behind_push_less() {
        let p = SocialForcePolicy::default();
        let robot = Particle {
            position: Vec2::zeros(),
            heading: 0.0,
            speed: 0.5,
            radius: 0.26,
        };
        let goal = Vec2::new(10.0, 0.0);
        let free = p.step(&robot, 0.5, goal, &[], 0.1);
        assert!((free - Vec2::new(0.5, 0.0)).norm() < 1e-9, "{free:?}");
        // Straight ahead: slower; ahead and a little left: deflected right.
        let ahead = p.step(&robot, 0.5, goal, &[(Vec2::new(0.9, 0.0), 0.25)], 0.1);
        assert!(ahead.x < 0.45 && ahead.y.abs() < 1e-9, "{ahead:?}");
        let left = p.step(&robot, 0.5, goal, &[(Vec2::new(0.9, 0.3), 0.25)], 0.1);
        assert!(left.y < -0.01, "{left:?}");
        // The same person behind pushes less than ahead (anisotropy; slow, so no speed cap).
        let slow = Particle {
            speed: 0.1,
            ..robot
        };
        let base = p.step(&slow, 0.5, goal, &[], 0.1);
        let front = p.step(&slow, 0.5, goal, &[(Vec2::new(0.9, 0.0), 0.25)], 0.1);
        let behind = p.step(&slow, 0.5, goal, &[(Vec2::new(-0.9, 0.0), 0.25)], 0.1);
        let push = |u: Vec2| (u - base).norm();
        assert!(
            push(behind) > 0.0 && push(behind) < push(front),
            "{behind:?} {front:?}"
        );
        // Beyond range, nothing.
        let far = p.step(&robot, 0.5, goal, &[(Vec2::new(3.5, 0.0), 0.25)], 0.1);
        assert_eq!(far, free);
    }
}
