//! The suite in the tick: a reset system starts each episode's [`NavAccumulator`] from the
//! start pose, and a `SimSystems::Record` system (after the social metrics) feeds it every
//! control step and writes the metrics into [`EpisodeMetrics`] when the episode ends.

use std::sync::Arc;

use bevy_ecs::prelude::*;

use crate::components::{
    BodyVelocity, EpisodeMetrics, Person, PlanarVelocity, Pose2, Robot, ScenarioConfig, SimClock,
};
use crate::floor_map::FloorMap;
use crate::geometry::Vec2;
use crate::mission::{MissionState, Outcome};
use crate::schedule::{Plugin, ResetSystems, SimBuilder, SimSystems};
use crate::social::{SocialSystems, social_metrics};

use super::episode::{NavAccumulator, NavEnd, NavStep};
use super::proxemics::PersonState;
use super::route::ReferenceRoute;

/// The suite's per-environment state.
#[derive(Debug, Default, Resource)]
pub struct NavMetricsState {
    route: Option<Arc<ReferenceRoute>>,
    accumulator: Option<NavAccumulator>,
    start: Vec2,
    people: Vec<PersonState>,
    written: bool,
}

/// Records the navigation metric suite unless the scenario's `metrics.nav` is false. Added by
/// the core plugin.
#[derive(Debug, Clone, Copy, Default)]
pub struct NavMetricsPlugin;

impl Plugin for NavMetricsPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        if !sim.scenario().metrics.nav {
            return;
        }
        sim.init_resource::<NavMetricsState>()
            .add_reset_systems(ResetSystems::Init, start_episode)
            .add_systems(
                SimSystems::Record,
                record_step
                    .in_set(SocialSystems::Metrics)
                    .after(social_metrics),
            );
    }
}

fn start_episode(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    clock: Res<SimClock>,
    mut state: ResMut<NavMetricsState>,
    robot: Query<&Pose2, With<Robot>>,
) {
    let s = &scenario.0;
    let route = state
        .route
        .get_or_insert_with(|| ReferenceRoute::shared(&map, s))
        .clone();
    state.written = false;
    let Ok(pose) = robot.single() else {
        state.accumulator = None;
        return;
    };
    let people = (s.people.total() > 0).then_some(s.people.total() as usize);
    state.start = pose.position();
    state.accumulator = Some(NavAccumulator::new(
        &s.metrics,
        *pose,
        route.distance_to_gate(0, pose.position()),
        clock.control_period,
        s.robot.footprint_radius,
        people,
    ));
}

#[expect(
    clippy::too_many_arguments,
    reason = "a bevy system: each parameter is one resource or query it uses"
)]
fn record_step(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    clock: Res<SimClock>,
    mission: Res<MissionState>,
    mut state: ResMut<NavMetricsState>,
    mut metrics: ResMut<EpisodeMetrics>,
    robot: Query<(&Pose2, &BodyVelocity), With<Robot>>,
    people: Query<(&Person, &Pose2, &PlanarVelocity), Without<Robot>>,
) {
    let state = &mut *state;
    let (Some(acc), Some(route)) = (state.accumulator.as_mut(), state.route.as_ref()) else {
        return;
    };
    let Ok((pose, vel)) = robot.single() else {
        return;
    };
    if state.written {
        return;
    }
    state.people.clear();
    for (person, p, v) in &people {
        state.people.push(PersonState {
            index: person.index,
            position: p.position(),
            velocity: Vec2::new(v.x, v.y),
            radius: person.radius,
        });
    }
    state.people.sort_by_key(|p| p.index);
    let position = pose.position();
    let due = mission.next_gate;
    acc.step(&NavStep {
        pose: *pose,
        velocity: Vec2::new(pose.theta.cos(), pose.theta.sin()) * vel.v,
        clearance: (map.clearance(position) - scenario.0.robot.footprint_radius).max(0.0),
        due_gate: due,
        route_distance: route.distance_to_gate(due, position),
        people: &state.people,
    });
    let Some(outcome) = mission.outcome else {
        return;
    };
    let success = outcome == Outcome::Success;
    let end = NavEnd {
        success,
        time_s: clock.time,
        path_length: metrics.path_length,
        route_length: if success {
            route.length_from(state.start)
        } else {
            None
        },
    };
    acc.write(&end, &mut metrics);
    state.written = true;
}
