//! The plugin that keeps a route on the robot: the world's [`WorldNavigator`] (cost grid and
//! passages, built with the world), the robot's [`RobotRoute`] (planned at the first
//! observation of an episode from the pose the observation reads, followed and replanned in
//! every `Perceive` phase, in [`NavigationSystems::Route`]), and the route observation fields.
//! It is added by the core; a world gets its route only when something reads it (a route field
//! in `observation.vector`, or `reward.progress: Route`).

use std::sync::Arc;

use bevy_ecs::prelude::*;

use super::fields::route_fields;
use super::state::{NavigationSystems, RobotRoute, WorldNavigator};
use super::tracker::{Navigator, RouteTracker};
use crate::components::{EpisodeLimit, Pose2, Robot, ScenarioConfig, SimClock};
use crate::floor_map::FloorMap;
use crate::mission::MissionState;
use crate::observation::{ObservationSystems, VectorReadings};
use crate::perception::PerceivedPeople;
use crate::scenario::{ProgressMeasure, RoutePose, Scenario};
use crate::schedule::{Plugin, ResetSystems, SimBuilder};

/// Whether a scenario reads the robot's route (or times its episodes by it).
pub fn needs_route(s: &Scenario) -> bool {
    follows_route(s) || s.timing.max_steps.fixed().is_none()
}

/// Whether a world reads the robot's route as it drives (route fields or route progress
/// rewards); an `Auto` step limit alone needs only the route's length at each reset, so its
/// worlds plan no route while they step.
pub fn follows_route(s: &Scenario) -> bool {
    s.reward.progress == ProgressMeasure::Route
        || s.observation
            .vector
            .iter()
            .any(|f| super::fields::ROUTE_FIELDS.contains(f))
}

/// Registers the route fields, and for a world that reads the route builds its navigator and
/// adds the route systems.
#[derive(Debug, Clone, Copy, Default)]
pub struct NavigationPlugin;

impl Plugin for NavigationPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        for field in route_fields() {
            sim.register_observation_field(field);
        }
        let scenario = sim.scenario_arc();
        if !needs_route(&scenario) {
            return;
        }
        let navigator = {
            let map = sim.world().resource::<FloorMap>();
            Navigator::new(map, &scenario)
        };
        let navigator = match navigator {
            Ok(n) => n,
            Err(e) => {
                sim.fail(format!("navigation: {}", super::describe_passage_error(&e)));
                return;
            }
        };
        sim.insert_resource(WorldNavigator(Arc::new(navigator)));
        sim.add_reset_systems(ResetSystems::Init, (forget_route, route_limit));
        if !follows_route(&scenario) {
            return;
        }
        let world = sim.world_mut();
        let mut robots = world.query_filtered::<Entity, With<Robot>>();
        let robots: Vec<Entity> = robots.iter(world).collect();
        for robot in robots {
            world.entity_mut(robot).insert(RobotRoute::default());
        }
        sim.add_perceive_systems(|| {
            follow_route
                .in_set(NavigationSystems::Route)
                .after(ObservationSystems::Readings)
        });
    }
}

/// An `Auto` step limit from the length of the episode's route from the robot's start (its
/// true pose: the limit is part of the episode, not of what the robot perceives).
fn route_limit(
    navigator: Res<WorldNavigator>,
    scenario: Res<ScenarioConfig>,
    mut limit: ResMut<EpisodeLimit>,
    robots: Query<&Pose2, With<Robot>>,
) {
    let s = &scenario.0;
    if s.timing.max_steps.fixed().is_some() {
        return;
    }
    let Some(start) = robots.iter().next() else {
        return;
    };
    let length = navigator.0.route_length(start.position());
    limit.0 = s.timing.max_steps.for_route(length, s);
}

fn forget_route(mut routes: Query<&mut RobotRoute>) {
    for mut r in &mut routes {
        r.tracker = None;
    }
}

#[allow(clippy::too_many_arguments)]
fn follow_route(
    navigator: Res<WorldNavigator>,
    scenario: Res<ScenarioConfig>,
    readings: Res<VectorReadings>,
    mission: Res<MissionState>,
    clock: Res<SimClock>,
    mut robots: Query<(&Pose2, &mut RobotRoute, Option<&PerceivedPeople>), With<Robot>>,
) {
    let nav = &navigator.0;
    for (truth, mut route, people) in &mut robots {
        let pose = match scenario.0.navigation.route.pose {
            RoutePose::Observed => readings.pose,
            RoutePose::Truth => *truth,
        };
        let p = pose.position();
        if !p.x.is_finite() || !p.y.is_finite() {
            continue;
        }
        match &mut route.tracker {
            None => {
                route.tracker = Some(RouteTracker::start(nav, p, mission.next_gate, clock.time));
            }
            Some(t) => {
                let discs: Vec<_> = people
                    .map(|pp| {
                        pp.tracks
                            .iter()
                            .map(|t| (t.position, pp.person_radius))
                            .collect()
                    })
                    .unwrap_or_default();
                t.update(nav, p, mission.next_gate, clock.time, &discs);
            }
        }
    }
}
