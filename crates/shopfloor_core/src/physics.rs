//! The rapier3d bridge: the floor map as fixed colliders, the robot and people as colliders
//! moved kinematically every sub-step, collision detection through rapier's narrow phase
//! (intersection events of the robot's sensor collider), and contacts turned into
//! [`Collision`] messages classified by what was hit.
//!
//! The robot is driven by exact differential-drive kinematics rather than by forces: its
//! collider is a sensor, so rapier reports the first instant of overlap exactly (no contact
//! prediction distance) and a collision ends the episode.

use std::sync::Mutex;

use bevy_ecs::prelude::*;
use rapier3d::prelude::*;

use crate::components::{
    BodyVelocity, Collision, CollisionKind, ContactSide, DriveCommand, EpisodeMetrics, Person,
    PlanarVelocity, Pose2, Robot, ScenarioConfig, SimClock, TickPath, Wheels,
};
use crate::diff_drive::{DiffDrive, integrate_arc};
use crate::floor_map::{FloorMap, SolidKind};
use crate::geometry::{Footprint, Vec2};

/// Collision group of the static solids.
pub const GROUP_STATIC: Group = Group::GROUP_1;
/// Collision group of the robot.
pub const GROUP_ROBOT: Group = Group::GROUP_2;
/// Collision group of people.
pub const GROUP_PEOPLE: Group = Group::GROUP_3;

/// The gap people keep from static solids, metres: rapier's queries run in `f32`, and this
/// margin keeps a person that stops against a wall clear of it in the exact `f64` floor geometry
/// too (`FloorMap::first_overlap`).
pub const PERSON_SKIN: f64 = 1e-3;

/// Collects rapier's collision events during a sub-step.
#[derive(Default)]
struct EventSink(Mutex<Vec<CollisionEvent>>);

impl EventHandler for EventSink {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        self.0.lock().expect("event sink poisoned").push(event);
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// The rapier world and the handles of the moving colliders.
#[derive(Resource)]
pub struct Physics {
    /// Bodies, colliders, broad and narrow phase.
    pub world: PhysicsWorld,
    /// The robot's sensor collider.
    pub robot: ColliderHandle,
    /// Robot body height, metres.
    pub robot_height: f64,
    /// Person colliders by person index.
    pub people: Vec<ColliderHandle>,
    /// Person body heights by index.
    pub people_height: Vec<f64>,
    events: EventSink,
}

/// Where person `index`'s collider waits while the person is not on the floor: 2 km below
/// and left of the origin, in a row 3 m apart, beyond every sensor's reach.
pub fn parking_spot(index: usize) -> Vec2 {
    Vec2::new(-2000.0 - 3.0 * index as f64, -2000.0)
}

/// The rotation that stands parry's y-axis cylinders upright (z up).
pub fn upright() -> Rotation {
    Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

/// The pose of an upright prism of height `h` whose footprint centre is `c`, rotated by `yaw`.
pub fn prism_pose(c: Vec2, h: f64, yaw: f64) -> Pose {
    Pose::from_parts(
        Vector::new(c.x as f32, c.y as f32, (h * 0.5) as f32),
        Rotation::from_rotation_z(yaw as f32),
    )
}

/// A rapier collider for a footprint extruded to height `h` (z up).
pub fn prism_collider(fp: &Footprint, h: f64) -> ColliderBuilder {
    match *fp {
        Footprint::Circle { center, radius } => {
            ColliderBuilder::cylinder((h * 0.5) as f32, radius as f32).position(Pose::from_parts(
                Vector::new(center.x as f32, center.y as f32, (h * 0.5) as f32),
                upright(),
            ))
        }
        Footprint::Rect { center, half, yaw } => {
            ColliderBuilder::cuboid(half.x as f32, half.y as f32, (h * 0.5) as f32)
                .position(prism_pose(center, h, yaw))
        }
    }
}

impl Physics {
    /// Builds the rapier world for a floor map, a robot body and `people` person bodies.
    pub fn new(
        map: &FloorMap,
        robot_radius: f64,
        robot_height: f64,
        people: &[(f64, f64)],
    ) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        for solid in &map.solids {
            world.insert_collider(
                prism_collider(&solid.footprint, solid.height)
                    .user_data(solid.kind.to_user_data())
                    .collision_groups(InteractionGroups::new(
                        GROUP_STATIC,
                        Group::ALL,
                        InteractionTestMode::And,
                    )),
                None,
            );
        }
        let robot = world.insert_collider(
            ColliderBuilder::cylinder((robot_height * 0.5) as f32, robot_radius as f32)
                .sensor(true)
                .user_data(SolidKind::Robot.to_user_data())
                .active_events(ActiveEvents::COLLISION_EVENTS)
                .active_collision_types(ActiveCollisionTypes::all())
                .collision_groups(InteractionGroups::new(
                    GROUP_ROBOT,
                    GROUP_STATIC | GROUP_PEOPLE,
                    InteractionTestMode::And,
                ))
                .position(Pose::from_parts(
                    Vector::new(-1000.0, -1000.0, (robot_height * 0.5) as f32),
                    upright(),
                )),
            None,
        );
        let mut handles = Vec::new();
        let mut heights = Vec::new();
        for (i, &(radius, height)) in people.iter().enumerate() {
            handles.push(
                world.insert_collider(
                    ColliderBuilder::cylinder((height * 0.5) as f32, radius as f32)
                        .user_data(SolidKind::Person(i).to_user_data())
                        .active_collision_types(ActiveCollisionTypes::all())
                        .collision_groups(InteractionGroups::new(
                            GROUP_PEOPLE,
                            GROUP_ROBOT,
                            InteractionTestMode::And,
                        ))
                        .position(Pose::from_parts(
                            Vector::new(
                                parking_spot(i).x as f32,
                                parking_spot(i).y as f32,
                                (height * 0.5) as f32,
                            ),
                            upright(),
                        )),
                    None,
                ),
            );
            heights.push(height);
        }
        let mut physics = Self {
            world,
            robot,
            robot_height,
            people: handles,
            people_height: heights,
            events: EventSink::default(),
        };
        physics.refresh();
        physics
    }

    /// Updates the broad phase (and narrow phase) after colliders moved, without keeping events.
    pub fn refresh(&mut self) {
        self.world.detect_collisions(&(), &());
    }

    /// Moves the robot's collider to a pose.
    pub fn set_robot_pose(&mut self, pose: Pose2) {
        let h = self.robot_height;
        if let Some(c) = self.world.colliders.get_mut(self.robot) {
            c.set_position(Pose::from_parts(
                Vector::new(pose.x as f32, pose.y as f32, (h * 0.5) as f32),
                upright(),
            ));
        }
    }

    /// Moves person `index`'s collider to its parking spot, far from any floor, where it
    /// waits while the person is off the floor (a flow's person between visits).
    pub fn park_person(&mut self, index: usize) {
        self.set_person_position(index, parking_spot(index));
    }

    /// Moves person `index`'s collider to a position.
    pub fn set_person_position(&mut self, index: usize, p: Vec2) {
        let h = self.people_height[index];
        if let Some(c) = self.world.colliders.get_mut(self.people[index]) {
            c.set_position(Pose::from_parts(
                Vector::new(p.x as f32, p.y as f32, (h * 0.5) as f32),
                upright(),
            ));
        }
    }

    /// Whether a disc of radius `r` at `p` overlaps any static solid (walls, obstacles, posts).
    pub fn blocked_by_static(&self, p: Vec2, r: f64) -> bool {
        let shape = Cylinder::new(0.5, r as f32);
        let pose = Pose::from_parts(Vector::new(p.x as f32, p.y as f32, 0.5), upright());
        let filter = QueryFilter::default().groups(InteractionGroups::new(
            GROUP_PEOPLE,
            GROUP_STATIC,
            InteractionTestMode::And,
        ));
        let qp = self.world.query_pipeline_with_filter(filter);
        qp.intersect_shape(pose, &shape).next().is_some()
    }

    /// Runs collision detection for the colliders' current positions and returns the kinds
    /// of everything the robot started overlapping, in a deterministic order.
    pub fn detect_robot_contacts(&mut self) -> Vec<SolidKind> {
        self.world.detect_collisions(&(), &self.events);
        let mut events = self.events.0.lock().expect("event sink poisoned");
        let mut hits = Vec::new();
        for ev in events.drain(..) {
            if let CollisionEvent::Started(a, b, _) = ev {
                let other = if a == self.robot {
                    b
                } else if b == self.robot {
                    a
                } else {
                    continue;
                };
                if let Some(kind) = self
                    .world
                    .colliders
                    .get(other)
                    .and_then(|c| SolidKind::from_user_data(c.user_data))
                {
                    hits.push(kind);
                }
            }
        }
        hits.sort();
        hits.dedup();
        hits
    }
}

fn side_of(robot: Pose2, toward: Vec2) -> ContactSide {
    let d = toward - robot.position();
    let bearing = crate::geometry::wrap_angle(d.y.atan2(d.x) - robot.theta).abs();
    if bearing <= 60f64.to_radians() {
        ContactSide::Front
    } else if bearing <= 120f64.to_radians() {
        ContactSide::Side
    } else {
        ContactSide::Rear
    }
}

/// The robot's components that a sub-step updates.
struct RobotBody<'a> {
    pose: &'a mut Pose2,
    vel: &'a mut BodyVelocity,
    wheels: &'a mut Wheels,
    path: &'a mut TickPath,
}

/// The people, in index order, with their poses and velocities.
type Walkers<'w> = [(&'w Person, Mut<'w, Pose2>, Mut<'w, PlanarVelocity>)];

/// `SimSystems::Physics`: integrates the robot (exact arcs, wheel limits, acceleration) and
/// people over the sub-steps, moves their colliders, detects contacts and writes
/// [`Collision`] messages. The robot stops at the first contact.
#[expect(
    clippy::too_many_arguments,
    reason = "a bevy system: each parameter is one resource, query or message writer it uses"
)]
pub fn physics_step(
    mut physics: ResMut<Physics>,
    clock: Res<SimClock>,
    scenario: Res<ScenarioConfig>,
    map: Res<FloorMap>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut robots: Query<
        (
            &mut Pose2,
            &mut BodyVelocity,
            &mut Wheels,
            &DriveCommand,
            &mut TickPath,
        ),
        With<Robot>,
    >,
    mut people: Query<(&Person, &mut Pose2, &mut PlanarVelocity), Without<Robot>>,
    mut writer: MessageWriter<Collision>,
) {
    let drive = DiffDrive::from_config(&scenario.0.robot);
    let dt = clock.substep_dt();
    let Ok((mut pose, mut vel, mut wheels, command, mut path)) = robots.single_mut() else {
        return;
    };
    path.poses.clear();
    path.poses.push(*pose);
    let target = drive.limit(command.v, command.w);
    // People in index order, so results never depend on entity storage order.
    let mut walkers: Vec<_> = people.iter_mut().collect();
    walkers.sort_by_key(|(p, _, _)| p.index);
    for k in 0..clock.substeps {
        let body = RobotBody {
            pose: &mut pose,
            vel: &mut vel,
            wheels: &mut wheels,
            path: &mut path,
        };
        let next = drive_robot(&drive, target, dt, body, &mut metrics);
        physics.set_robot_pose(next);

        move_people(&mut walkers, &map, &mut physics, dt);

        let hits = physics.detect_robot_contacts();
        if let Some(&other) = hits.first() {
            let time = clock.time - clock.control_period + dt * (k + 1) as f64;
            let c = collision_with(other, *pose, vel.v, &walkers, &map, time);
            if metrics.collision.is_none() {
                metrics.collision = Some(c);
            }
            writer.write(c);
            vel.v = 0.0;
            vel.w = 0.0;
            break;
        }
    }
}

/// One sub-step of `dt` for the robot: ramps its velocity toward `target`, integrates the
/// arc and the wheels, adds to the path length and the tick's path. Returns the new pose.
#[inline]
fn drive_robot(
    drive: &DiffDrive,
    target: (f64, f64),
    dt: f64,
    body: RobotBody<'_>,
    metrics: &mut EpisodeMetrics,
) -> Pose2 {
    let RobotBody {
        pose,
        vel,
        wheels,
        path,
    } = body;
    let (v, w) = drive.ramp((vel.v, vel.w), target, dt);
    vel.v = v;
    vel.w = w;
    let next = integrate_arc(*pose, v, w, dt);
    let (wl, wr) = drive.wheel_rates(v, w);
    wheels.left_rate = wl;
    wheels.right_rate = wr;
    wheels.left_angle += wl * dt;
    wheels.right_angle += wr * dt;
    metrics.path_length += (next.position() - pose.position()).norm();
    *pose = next;
    path.poses.push(next);
    next
}

/// One sub-step of `dt` for the people: each moves by its velocity, with its collider, or
/// stops where the move would leave the floor or come within the skin of a static solid.
#[inline]
fn move_people(walkers: &mut Walkers<'_>, map: &FloorMap, physics: &mut Physics, dt: f64) {
    for (person, ppose, pvel) in walkers.iter_mut() {
        let to = Vec2::new(ppose.x + pvel.x * dt, ppose.y + pvel.y * dt);
        if !map.contains_disc(to, person.radius)
            || physics.blocked_by_static(to, person.radius + PERSON_SKIN)
        {
            pvel.x = 0.0;
            pvel.y = 0.0;
        } else {
            ppose.x = to.x;
            ppose.y = to.y;
            physics.set_person_position(person.index, to);
        }
    }
}

/// The collision of the robot at `pose`, driving at `speed`, with `other` (the first of the
/// sub-step's contacts) at simulation time `time`.
fn collision_with(
    other: SolidKind,
    pose: Pose2,
    speed: f64,
    walkers: &Walkers<'_>,
    map: &FloorMap,
    time: f64,
) -> Collision {
    let kind = CollisionKind::of(other).expect("the robot never hits itself");
    let (toward, other_vel) = match other {
        SolidKind::Person(i) => {
            let (_, pp, pv) = walkers
                .iter()
                .find(|(p, _, _)| p.index == i)
                .expect("every person collider has an entity");
            (pp.position(), Vec2::new(pv.x, pv.y))
        }
        _ => {
            let fp = map
                .solids
                .iter()
                .find(|s| s.kind == other)
                .map(|s| s.footprint.closest_point(pose.position()));
            (fp.unwrap_or(pose.position()), Vec2::zeros())
        }
    };
    let u = (toward - pose.position())
        .try_normalize(1e-12)
        .unwrap_or(Vec2::new(pose.theta.cos(), pose.theta.sin()));
    let robot_vel = Vec2::new(pose.theta.cos(), pose.theta.sin()) * speed;
    Collision {
        kind,
        other: Some(other),
        side: side_of(pose, toward),
        robot_closing_speed: robot_vel.dot(&u),
        other_closing_speed: 0.0 - other_vel.dot(&u),
        time,
    }
}
