//! Ground-truth safety and social metrics of an episode, recorded into [`EpisodeMetrics`] after
//! every tick: how close the robot came to people (surface-to-surface gap), how often and how
//! long it was inside their intimate and personal space (Hall's proxemic zones), the smallest
//! time-to-collision under constant velocities, and its collisions by kind, by side and, for
//! people, by who drove into whom.
//!
//! | metric | unit | meaning |
//! |---|---|---|
//! | `people.min_distance` | m | smallest gap between the robot's and any person's body (centre distance minus both radii; 0 at contact) |
//! | `people.intimate_intrusions` | count | entries of a person into the robot's intimate space (gap < [`INTIMATE_DISTANCE`]), per person |
//! | `people.intimate_time_s` | s | time with at least one person inside the intimate space |
//! | `people.personal_intrusions` | count | entries into personal space (gap < [`PERSONAL_DISTANCE`]), per person |
//! | `people.personal_time_s` | s | time with at least one person inside the personal space |
//! | `people.min_ttc_s` | s | smallest time-to-collision with any person under constant velocities, capped at [`TTC_CAP_S`] |
//! | `collision.<kind>` | count | collisions with a `wall`, `obstacle`, `post` or `person` |
//! | `collision.side.<side>` | count | collisions on the robot's `front`, `side` or `rear` (any kind) |
//! | `collision.person.robot_at_fault` | count | the robot drove into a person (front contact, robot closing faster) |
//! | `collision.person.person_at_fault` | count | a person walked into the robot (side or rear contact, or the person closing faster) |
//!
//! `people.*` metrics exist only when the scenario has people. Distances and velocities are
//! sampled at the end of each control step (the physics step stops at the first contact, so
//! a collision is seen at its instant); times are whole control periods. Interventions, false
//! brakes and braking time belong to the safety arbiter and are recorded by it.

use bevy_ecs::prelude::*;

use crate::components::{
    BodyVelocity, Collision, CollisionKind, ContactSide, EpisodeMetrics, Person, PlanarVelocity,
    Pose2, Robot, ScenarioConfig, SimClock,
};
use crate::geometry::Vec2;
use crate::schedule::{Plugin, ResetSystems, SimBuilder, SimSystems};

/// Upper bound of the intimate zone (Hall 1966), gap in metres.
pub const INTIMATE_DISTANCE: f64 = 0.45;
/// Upper bound of the personal zone (Hall 1966), gap in metres.
pub const PERSONAL_DISTANCE: f64 = 1.2;
/// Time-to-collision reported when no collision is ahead, seconds.
pub const TTC_CAP_S: f64 = 10.0;

/// The system set of the metrics, inside [`SimSystems::Record`]. Other `Record` systems that
/// touch [`EpisodeMetrics`] order themselves against it (the core rotates collision messages
/// after it).
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SocialSystems {
    /// [`social_metrics`].
    Metrics,
}

/// Who caused a robot-person contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// The robot drove into the person.
    Robot,
    /// The person walked into the robot.
    Person,
}

impl Fault {
    /// Robot-hits-person when the contact is on the robot's front and the robot closed the gap
    /// faster than the person did; person-hits-robot otherwise (side and rear contacts, or a
    /// person walking into a slower robot's front).
    pub fn of(c: &Collision) -> Self {
        if c.side == ContactSide::Front
            && c.robot_closing_speed > 0.0
            && c.robot_closing_speed > c.other_closing_speed
        {
            Fault::Robot
        } else {
            Fault::Person
        }
    }
}

/// Time until two discs moving at constant velocities touch: `rel_pos` and `rel_vel` are the
/// second body's position and velocity relative to the first, `reach` the sum of the radii.
/// 0 when they already overlap, `None` when they never touch.
pub fn time_to_collision(rel_pos: Vec2, rel_vel: Vec2, reach: f64) -> Option<f64> {
    let c = rel_pos.norm_squared() - reach * reach;
    if c <= 0.0 {
        return Some(0.0);
    }
    let a = rel_vel.norm_squared();
    let b = 2.0 * rel_pos.dot(&rel_vel);
    if a <= 0.0 || b >= 0.0 {
        return None;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    Some((-b - disc.sqrt()) / (2.0 * a))
}

/// Per-episode bookkeeping of the metrics: which people are inside which zone now.
#[derive(Debug, Clone, Default, Resource)]
pub struct SocialMetricsState {
    /// Person `i` is inside the intimate zone.
    pub intimate: Vec<bool>,
    /// Person `i` is inside the personal zone.
    pub personal: Vec<bool>,
    /// Last tick's `intimate` and `personal` (buffers kept between ticks).
    was_intimate: Vec<bool>,
    was_personal: Vec<bool>,
}

/// Records the ground-truth safety and social metrics. Added by the core plugin.
#[derive(Debug, Clone, Copy, Default)]
pub struct SocialMetricsPlugin;

impl Plugin for SocialMetricsPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        sim.init_resource::<SocialMetricsState>()
            .add_reset_systems(ResetSystems::Clear, clear_state)
            .add_systems(
                SimSystems::Record,
                social_metrics.in_set(SocialSystems::Metrics),
            );
    }
}

fn clear_state(scenario: Res<ScenarioConfig>, mut state: ResMut<SocialMetricsState>) {
    let n = scenario.0.people.total() as usize;
    state.intimate = vec![false; n];
    state.personal = vec![false; n];
}

/// Counts one collision into the metrics.
pub fn record_collision(metrics: &mut EpisodeMetrics, c: &Collision) {
    metrics.add(&format!("collision.{}", c.kind.name()), 1.0);
    let side = match c.side {
        ContactSide::Front => "front",
        ContactSide::Side => "side",
        ContactSide::Rear => "rear",
    };
    metrics.add(&format!("collision.side.{side}"), 1.0);
    if c.kind == CollisionKind::Person {
        let name = match Fault::of(c) {
            Fault::Robot => "collision.person.robot_at_fault",
            Fault::Person => "collision.person.person_at_fault",
        };
        metrics.add(name, 1.0);
    }
}

/// `SimSystems::Record`: updates the metrics from this tick's poses, velocities and collisions.
pub fn social_metrics(
    scenario: Res<ScenarioConfig>,
    clock: Res<SimClock>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut state: ResMut<SocialMetricsState>,
    mut collisions: MessageReader<Collision>,
    robot: Query<(&Pose2, &BodyVelocity), With<Robot>>,
    people: Query<(&Person, &Pose2, &PlanarVelocity), Without<Robot>>,
) {
    // Every counter exists from the first step on, so reports have the same columns.
    for kind in CollisionKind::ALL {
        metrics.add(&format!("collision.{}", kind.name()), 0.0);
    }
    for name in [
        "collision.side.front",
        "collision.side.side",
        "collision.side.rear",
        "collision.person.robot_at_fault",
        "collision.person.person_at_fault",
    ] {
        metrics.add(name, 0.0);
    }
    for c in collisions.read() {
        record_collision(&mut metrics, c);
    }

    if scenario.0.people.total() == 0 {
        return;
    }
    let Ok((pose, vel)) = robot.single() else {
        return;
    };
    let robot_radius = scenario.0.robot.footprint_radius;
    let robot_vel = Vec2::new(pose.theta.cos(), pose.theta.sin()) * vel.v;
    let n = scenario.0.people.total() as usize;
    if state.intimate.len() != n {
        state.intimate = vec![false; n];
        state.personal = vec![false; n];
    }
    let mut min_gap = f64::INFINITY;
    let mut min_ttc = TTC_CAP_S;
    let (mut any_intimate, mut any_personal) = (false, false);
    let (mut intimate_entries, mut personal_entries) = (0.0, 0.0);
    // Last tick's zones; a person not on the floor now (a flow's person who left) is in none,
    // so the next one to use its index enters afresh.
    let state = &mut *state;
    std::mem::swap(&mut state.intimate, &mut state.was_intimate);
    std::mem::swap(&mut state.personal, &mut state.was_personal);
    state.intimate.clear();
    state.intimate.resize(n, false);
    state.personal.clear();
    state.personal.resize(n, false);
    let (was_intimate, was_personal) = (&state.was_intimate, &state.was_personal);
    for (person, ppose, pvel) in &people {
        let rel = ppose.position() - pose.position();
        let reach = robot_radius + person.radius;
        let gap = (rel.norm() - reach).max(0.0);
        min_gap = min_gap.min(gap);
        let rel_vel = Vec2::new(pvel.x, pvel.y) - robot_vel;
        if let Some(t) = time_to_collision(rel, rel_vel, reach) {
            min_ttc = min_ttc.min(t);
        }
        let i = person.index;
        let intimate = gap < INTIMATE_DISTANCE;
        let personal = gap < PERSONAL_DISTANCE;
        if intimate && !was_intimate[i] {
            intimate_entries += 1.0;
        }
        if personal && !was_personal[i] {
            personal_entries += 1.0;
        }
        state.intimate[i] = intimate;
        state.personal[i] = personal;
        any_intimate |= intimate;
        any_personal |= personal;
    }
    let dt = clock.control_period;
    metrics.min("people.min_distance", min_gap);
    metrics.min("people.min_ttc_s", min_ttc);
    metrics.add("people.intimate_intrusions", intimate_entries);
    metrics.add("people.personal_intrusions", personal_entries);
    metrics.add(
        "people.intimate_time_s",
        if any_intimate { dt } else { 0.0 },
    );
    metrics.add(
        "people.personal_time_s",
        if any_personal { dt } else { 0.0 },
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collision(side: ContactSide, robot: f64, other: f64) -> Collision {
        Collision {
            kind: CollisionKind::Person,
            other: None,
            side,
            robot_closing_speed: robot,
            other_closing_speed: other,
            time: 1.0,
        }
    }

    #[test]
    fn ttc_of_a_head_on_approach() {
        // 5 m apart centre to centre, radii sum 0.5, closing at 1.5 m/s: (5 - 0.5) / 1.5 s.
        let t = time_to_collision(Vec2::new(5.0, 0.0), Vec2::new(-1.5, 0.0), 0.5).unwrap();
        assert!((t - 3.0).abs() < 1e-12, "{t}");
        // Moving apart, or passing wide: never.
        assert_eq!(
            time_to_collision(Vec2::new(5.0, 0.0), Vec2::new(1.0, 0.0), 0.5),
            None
        );
        assert_eq!(
            time_to_collision(Vec2::new(5.0, 1.0), Vec2::new(-1.0, 0.0), 0.5),
            None
        );
        // Passing with an offset smaller than the reach: touches before the closest approach.
        let t = time_to_collision(Vec2::new(5.0, 0.3), Vec2::new(-1.0, 0.0), 0.5).unwrap();
        assert!((t - (5.0 - 0.4)).abs() < 1e-12, "{t}");
        assert_eq!(
            time_to_collision(Vec2::new(0.2, 0.0), Vec2::zeros(), 0.5),
            Some(0.0)
        );
    }

    #[test]
    fn fault_follows_side_and_closing_speeds() {
        assert_eq!(
            Fault::of(&collision(ContactSide::Front, 0.5, 0.0)),
            Fault::Robot
        );
        assert_eq!(
            Fault::of(&collision(ContactSide::Front, 0.3, 1.0)),
            Fault::Person
        );
        assert_eq!(
            Fault::of(&collision(ContactSide::Side, 0.5, 0.0)),
            Fault::Person
        );
        assert_eq!(
            Fault::of(&collision(ContactSide::Rear, 0.0, 1.0)),
            Fault::Person
        );
        let mut m = EpisodeMetrics::default();
        record_collision(&mut m, &collision(ContactSide::Rear, 0.0, 1.0));
        assert_eq!(m.values["collision.person"], 1.0);
        assert_eq!(m.values["collision.side.rear"], 1.0);
        assert_eq!(m.values["collision.person.person_at_fault"], 1.0);
        assert!(!m.values.contains_key("collision.person.robot_at_fault"));
    }
}
