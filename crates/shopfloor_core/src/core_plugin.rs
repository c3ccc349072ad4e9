//! The core plugin: the shared resources, the robot and static entities, and the systems of the
//! world itself (action to command, command commit, physics, mission, message upkeep).

use bevy_ecs::message::Messages;
use bevy_ecs::prelude::*;
use rand::RngExt;

use crate::components::*;
use crate::floor_map::FloorMap;
use crate::geometry::{Vec2, v2, wrap_angle};
use crate::mission::{MissionState, mission_system};
use crate::physics::{Physics, physics_step};
use crate::rng::RngStreams;
use crate::scenario::{Scenario, Start};
use crate::schedule::{Plugin, ResetSystems, SafetySystems, SimBuilder, SimSystems};

/// Resources, entities and systems every environment has. Added by [`SimBuilder::new`].
///
/// Tick systems:
/// 1. [`SimSystems::Decide`]: the Env API's action becomes the robot's `ProposedCommand`.
/// 2. [`SafetySystems::Override`]: the most restrictive of the safety rules' requests becomes
///    the robot's `CommandOverride`.
/// 3. [`SimSystems::Actuate`]: the proposal, or the `CommandOverride`, becomes `DriveCommand`.
/// 4. [`SimSystems::Physics`]: the physics step, [`physics_step`].
/// 5. [`SimSystems::Mission`]: gates, reward and the episode's end, [`mission_system`].
/// 6. [`SimSystems::Record`]: collision messages are rotated (after the safety and social
///    metrics of [`SocialMetricsPlugin`](crate::social::SocialMetricsPlugin) read them).
///
/// It also adds the [`PeoplePlugin`](crate::people::PeoplePlugin), the
/// [`SocialMetricsPlugin`](crate::social::SocialMetricsPlugin), the
/// [`NavMetricsPlugin`](crate::nav_metrics::NavMetricsPlugin) and the
/// [`NavigationPlugin`](crate::navigation::NavigationPlugin).
#[derive(Debug, Clone, Copy, Default)]
pub struct CorePlugin;

impl Plugin for CorePlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let scenario = sim.scenario_arc();
        let map = FloorMap::from_scenario(&scenario);
        let people: Vec<(f64, f64)> = (0..scenario.people.total())
            .map(|_| (scenario.people.radius, scenario.people.height))
            .collect();
        let physics = Physics::new(
            &map,
            scenario.robot.footprint_radius,
            scenario.robot.height,
            &people,
        );
        let start = initial_pose(&scenario);
        sim.insert_resource(MissionState::new(&map, start.position()))
            .insert_resource(physics)
            .insert_resource(SimClock {
                step: 0,
                time: 0.0,
                control_period: scenario.timing.control_period,
                substeps: scenario.timing.physics_substeps,
            })
            .insert_resource(RngStreams::new(scenario.seed, 0))
            .insert_resource(ScenarioConfig(scenario.clone()))
            .insert_resource(EpisodeLimit(
                scenario.timing.max_steps.fixed().unwrap_or(u32::MAX),
            ))
            .init_resource::<EpisodeMetrics>()
            .init_resource::<PendingAction>()
            .init_resource::<ResetFailure>()
            .add_message::<Collision>();

        let world = sim.world_mut();
        for (i, solid) in map.solids.iter().enumerate() {
            world.spawn(StaticSolid {
                index: i,
                kind: solid.kind,
            });
        }
        for i in 0..map.gates.len() {
            world.spawn(Workstation { index: i });
        }
        world.spawn((
            Robot,
            start,
            BodyVelocity::default(),
            Wheels::default(),
            ProposedCommand::default(),
            CommandOverride::default(),
            SafetyRequests::default(),
            DriveCommand::default(),
            TickPath::default(),
        ));
        world.insert_resource(map);

        sim.add_reset_systems(ResetSystems::Clear, clear_episode)
            .add_reset_systems(ResetSystems::Spawn, spawn_robot)
            .add_reset_systems(ResetSystems::Init, (sync_physics, init_mission).chain())
            .add_systems(SimSystems::Decide, apply_pending_action)
            .add_safety_systems(SafetySystems::Override, combine_safety_requests)
            .add_systems(SimSystems::Actuate, commit_command)
            .add_systems(SimSystems::Physics, physics_step)
            .add_systems(SimSystems::Mission, mission_system)
            .add_systems(
                SimSystems::Record,
                rotate_messages.after(crate::social::SocialSystems::Metrics),
            );
        sim.add_plugin(crate::people::PeoplePlugin)
            .add_plugin(crate::social::SocialMetricsPlugin)
            .add_plugin(crate::nav_metrics::NavMetricsPlugin)
            .add_plugin(crate::navigation::NavigationPlugin);
    }
}

/// The start pose without randomness (a fixed pose, or the centre of the spawn region).
fn initial_pose(s: &Scenario) -> Pose2 {
    match &s.robot.start {
        Start::Pose {
            position,
            heading_deg,
        } => Pose2 {
            x: position.0,
            y: position.1,
            theta: wrap_angle(heading_deg.to_radians()),
        },
        Start::Region {
            min,
            max,
            heading_deg,
        } => Pose2 {
            x: (min.0 + max.0) * 0.5,
            y: (min.1 + max.1) * 0.5,
            theta: wrap_angle(((heading_deg.0 + heading_deg.1) * 0.5).to_radians()),
        },
    }
}

/// Draws the robot's start pose for an episode from the `spawn` stream: uniform over the
/// region's spots that leave the robot room to turn (its footprint plus
/// `navigation.route.turn_room` clear of every solid: a drive that cannot stand still needs it
/// to get away from a solid it faces), or over the spots where its footprint fits when the
/// region has none of those.
pub fn sample_start(s: &Scenario, map: &FloorMap, streams: &RngStreams) -> Pose2 {
    match &s.robot.start {
        Start::Pose { .. } => initial_pose(s),
        Start::Region {
            min,
            max,
            heading_deg,
        } => {
            let r = s.robot.footprint_radius;
            let roomy = r + s.navigation.route.turn_room;
            let draw = |rng: &mut crate::rng::SimRng, lo: f64, hi: f64| {
                if hi > lo {
                    rng.random_range(lo..hi)
                } else {
                    lo
                }
            };
            for (radius, tries) in [(roomy, 200), (r, 10_000)] {
                let mut rng = streams.stream("spawn");
                for _ in 0..tries {
                    let p = Vec2::new(draw(&mut rng, min.0, max.0), draw(&mut rng, min.1, max.1));
                    let h = draw(&mut rng, heading_deg.0, heading_deg.1);
                    if map.is_free(p, radius) {
                        return Pose2 {
                            x: p.x,
                            y: p.y,
                            theta: wrap_angle(h.to_radians()),
                        };
                    }
                }
            }
            // Validation guarantees free space; a deterministic fallback keeps this total.
            let c = (v2(*min) + v2(*max)) * 0.5;
            Pose2 {
                x: c.x,
                y: c.y,
                theta: wrap_angle(heading_deg.0.to_radians()),
            }
        }
    }
}

/// The robot state an episode starts afresh.
type EpisodeState<'a> = (
    &'a mut BodyVelocity,
    &'a mut Wheels,
    &'a mut ProposedCommand,
    &'a mut CommandOverride,
    &'a mut SafetyRequests,
    &'a mut DriveCommand,
    &'a mut TickPath,
);

fn clear_episode(
    scenario: Res<ScenarioConfig>,
    mut limit: ResMut<EpisodeLimit>,
    mut metrics: ResMut<EpisodeMetrics>,
    declared: Option<Res<DeclaredMetrics>>,
    mut messages: ResMut<Messages<Collision>>,
    mut robot: Query<EpisodeState, With<Robot>>,
) {
    // An `Auto` limit is worked out from the route in `ResetSystems::Init`.
    limit.0 = scenario.0.timing.max_steps.fixed().unwrap_or(u32::MAX);
    *metrics = EpisodeMetrics::default();
    for name in declared.iter().flat_map(|d| d.0.iter()) {
        metrics.set(name, 0.0);
    }
    messages.clear();
    for (mut v, mut w, mut p, mut o, mut r, mut c, mut path) in &mut robot {
        *v = BodyVelocity::default();
        *w = Wheels::default();
        *p = ProposedCommand::default();
        *o = CommandOverride::default();
        r.0.clear();
        *c = DriveCommand::default();
        path.poses.clear();
    }
}

fn spawn_robot(
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    streams: Res<RngStreams>,
    mut robot: Query<&mut Pose2, With<Robot>>,
) {
    let start = sample_start(&scenario.0, &map, &streams);
    for mut pose in &mut robot {
        *pose = start;
    }
}

/// Moves every collider to its entity's pose and refreshes the broad phase.
fn sync_physics(
    mut physics: ResMut<Physics>,
    robot: Query<&Pose2, With<Robot>>,
    people: Query<(&Person, &Pose2), Without<Robot>>,
) {
    for pose in &robot {
        physics.set_robot_pose(*pose);
    }
    for (person, pose) in &people {
        physics.set_person_position(person.index, pose.position());
    }
    physics.refresh();
}

fn init_mission(
    map: Res<FloorMap>,
    mut mission: ResMut<MissionState>,
    mut robot: Query<(&Pose2, &mut TickPath), With<Robot>>,
) {
    if let Ok((pose, mut path)) = robot.single_mut() {
        *mission = MissionState::new(&map, pose.position());
        path.poses.clear();
        path.poses.push(*pose);
    }
}

fn apply_pending_action(
    scenario: Res<ScenarioConfig>,
    pending: Res<PendingAction>,
    mut robot: Query<&mut ProposedCommand, With<Robot>>,
) {
    let Some(a) = pending.0 else { return };
    let Some(spec) = scenario.0.actions.get(a) else {
        return;
    };
    for mut cmd in &mut robot {
        *cmd = ProposedCommand {
            action: Some(a),
            v: spec.v,
            w: spec.w,
        };
    }
}

fn combine_safety_requests(
    mut robot: Query<(&mut SafetyRequests, &mut CommandOverride), With<Robot>>,
) {
    for (mut requests, mut over) in &mut robot {
        if let Some(r) = requests.most_restrictive() {
            over.0 = Some((r.v, r.w));
        }
        requests.0.clear();
    }
}

fn commit_command(
    mut robot: Query<(&ProposedCommand, &mut CommandOverride, &mut DriveCommand), With<Robot>>,
) {
    for (proposed, mut over, mut cmd) in &mut robot {
        *cmd = match over.0.take() {
            Some((v, w)) => DriveCommand {
                v,
                w,
                overridden: true,
            },
            None => DriveCommand {
                v: proposed.v,
                w: proposed.w,
                overridden: false,
            },
        };
    }
}

fn rotate_messages(mut messages: ResMut<Messages<Collision>>) {
    messages.update();
}
