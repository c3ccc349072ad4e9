//! The ECS vocabulary: components of the robot, people and static solids, and the resources
//! every plugin shares (scenario, clock, commands, collisions, episode metrics).

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::floor_map::SolidKind;
use crate::scenario::Scenario;

/// A planar pose: position in metres, heading in radians counter-clockwise from +x.
#[derive(Debug, Clone, Copy, PartialEq, Default, Component, Serialize, Deserialize)]
pub struct Pose2 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians in `(-pi, pi]`.
    pub theta: f64,
}

impl Pose2 {
    /// Position as a vector.
    pub fn position(&self) -> crate::geometry::Vec2 {
        crate::geometry::Vec2::new(self.x, self.y)
    }
}

/// Marks the robot entity.
#[derive(Debug, Clone, Copy, Default, Component)]
pub struct Robot;

/// The robot's body velocity after limits: linear m/s and angular rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Component)]
pub struct BodyVelocity {
    /// Linear velocity along the heading, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
}

/// Wheel state of a differential-drive robot, integrated by the physics step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Component)]
pub struct Wheels {
    /// Left wheel rotation since the episode began, radians.
    pub left_angle: f64,
    /// Right wheel rotation since the episode began, radians.
    pub right_angle: f64,
    /// Left wheel rate over the last sub-step, rad/s.
    pub left_rate: f64,
    /// Right wheel rate over the last sub-step, rad/s.
    pub right_rate: f64,
}

/// The command a policy proposes for this tick (written in `SimSystems::Decide`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Component)]
pub struct ProposedCommand {
    /// Index into the scenario's action table, when the command came from one.
    pub action: Option<usize>,
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
}

/// The final command after arbitration (written in `SimSystems::Actuate`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Component)]
pub struct DriveCommand {
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
    /// Whether an arbiter overrode the proposed command this tick.
    pub overridden: bool,
}

/// A command imposed this tick instead of the proposed one: the most restrictive of the
/// safety rules' [`SafetyRequests`] (written in `SafetySystems::Override`, consumed in
/// `SimSystems::Actuate`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Component)]
pub struct CommandOverride(pub Option<(f64, f64)>);

/// One safety rule's wish for this tick: drive `(v, w)` instead of the proposed command.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyRequest {
    /// The rule's name (for logs and tests).
    pub rule: String,
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
    /// An escape from a collision that standing still would not avoid (a person walking into
    /// the robot): it outranks stops and slow-downs, see [`SafetyRequests::most_restrictive`].
    pub evasive: bool,
}

/// The safety rules' requests of this tick, on the robot. Rules push in
/// `SafetySystems::Decide`; the core combines them in `SafetySystems::Override` and clears the
/// list.
#[derive(Debug, Clone, Default, PartialEq, Component)]
pub struct SafetyRequests(pub Vec<SafetyRequest>);

impl SafetyRequests {
    /// Adds a rule's request.
    pub fn push(&mut self, rule: impl Into<String>, v: f64, w: f64) {
        self.0.push(SafetyRequest {
            rule: rule.into(),
            v,
            w,
            evasive: false,
        });
    }

    /// Adds a rule's evasive manoeuvre: a command that escapes a collision which stopping
    /// would not avoid.
    pub fn push_evasive(&mut self, rule: impl Into<String>, v: f64, w: f64) {
        self.0.push(SafetyRequest {
            rule: rule.into(),
            v,
            w,
            evasive: true,
        });
    }

    /// The most restrictive request: the slowest, by `|v|`, then `|w|` (a stop wins over
    /// every other command), then by `v`, `w` and the rule's name, so the choice never depends
    /// on the order the rules ran in. An evasive request outranks the others: a rule that
    /// finds a person about to walk into the robot claims that a stop is not the safe command
    /// (the slowest evasive one wins among several). `None` without requests.
    pub fn most_restrictive(&self) -> Option<&SafetyRequest> {
        self.0.iter().min_by(|a, b| {
            b.evasive
                .cmp(&a.evasive)
                .then(a.v.abs().total_cmp(&b.v.abs()))
                .then(a.w.abs().total_cmp(&b.w.abs()))
                .then(a.v.total_cmp(&b.v))
                .then(a.w.total_cmp(&b.w))
                .then(a.rule.cmp(&b.rule))
        })
    }
}

/// Robot poses over the current tick: the pose before it and after each physics sub-step.
/// The mission reads it to find gate crossings exactly.
#[derive(Debug, Clone, Default, Component)]
pub struct TickPath {
    /// Poses in order; the first is the pose at the start of the tick.
    pub poses: Vec<Pose2>,
}

/// A person walking on the floor.
#[derive(Debug, Clone, Copy, PartialEq, Component)]
pub struct Person {
    /// Index among the scenario's people.
    pub index: usize,
    /// Body radius, metres.
    pub radius: f64,
    /// Body height, metres.
    pub height: f64,
}

/// A planar velocity in the world frame, m/s (used by people).
#[derive(Debug, Clone, Copy, PartialEq, Default, Component)]
pub struct PlanarVelocity {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
}

/// A static solid entity (wall, obstacle or post); its geometry is `FloorMap::solids[index]`.
#[derive(Debug, Clone, Copy, PartialEq, Component)]
pub struct StaticSolid {
    /// Index into `FloorMap::solids`.
    pub index: usize,
    /// What it is.
    pub kind: SolidKind,
}

/// A workstation gate entity.
#[derive(Debug, Clone, Copy, PartialEq, Component)]
pub struct Workstation {
    /// Position in the mission order.
    pub index: usize,
}

/// The scenario this world was built from.
#[derive(Debug, Clone, Resource)]
pub struct ScenarioConfig(pub Arc<Scenario>);

/// Simulation time: control steps since reset and the fixed step lengths.
#[derive(Debug, Clone, Copy, PartialEq, Resource)]
pub struct SimClock {
    /// Control steps taken in this episode.
    pub step: u32,
    /// Seconds of simulated time in this episode.
    pub time: f64,
    /// Seconds per control step.
    pub control_period: f64,
    /// Physics sub-steps per control step.
    pub substeps: u32,
}

impl SimClock {
    /// Seconds per physics sub-step.
    pub fn substep_dt(&self) -> f64 {
        self.control_period / self.substeps as f64
    }
}

/// The action the Env API was asked to take this tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Resource)]
pub struct PendingAction(pub Option<usize>);

/// The step limit of the current episode: `timing.max_steps`, or the one an `Auto` limit
/// worked out from the episode's planned route at its reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Resource)]
pub struct EpisodeLimit(pub u32);

/// Why the current reset could not set up its episode (people that do not fit, ...): a reset
/// system that cannot do its job writes the message here, naming the scenario field, instead
/// of leaving a world that breaks its own rules. The Env then refuses to step (every `step`
/// returns [`EnvError::Reset`](crate::env::EnvError::Reset)) and `Env::try_reset` returns it.
#[derive(Debug, Clone, PartialEq, Default, Resource)]
pub struct ResetFailure(pub Option<String>);

/// Which way the robot was facing the thing it hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ContactSide {
    /// Within 60 degrees of the heading.
    Front,
    /// Between 60 and 120 degrees.
    Side,
    /// Beyond 120 degrees.
    Rear,
}

/// What the robot collided with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum CollisionKind {
    /// A wall.
    Wall,
    /// An obstacle.
    Obstacle,
    /// A gate post.
    Post,
    /// A person.
    Person,
}

impl CollisionKind {
    /// The kind of a collision with a solid.
    pub fn of(kind: SolidKind) -> Option<Self> {
        match kind {
            SolidKind::Wall(_) | SolidKind::Map(_) => Some(CollisionKind::Wall),
            SolidKind::Obstacle(_) => Some(CollisionKind::Obstacle),
            SolidKind::Post { .. } => Some(CollisionKind::Post),
            SolidKind::Person(_) => Some(CollisionKind::Person),
            SolidKind::Robot => None,
        }
    }

    /// Lower-case name used in CSV columns.
    pub fn name(self) -> &'static str {
        match self {
            CollisionKind::Wall => "wall",
            CollisionKind::Obstacle => "obstacle",
            CollisionKind::Post => "post",
            CollisionKind::Person => "person",
        }
    }

    /// All kinds, in column order.
    pub const ALL: [CollisionKind; 4] = [
        CollisionKind::Wall,
        CollisionKind::Obstacle,
        CollisionKind::Post,
        CollisionKind::Person,
    ];
}

/// A contact between the robot and something, found by the physics step.
#[derive(Debug, Clone, Copy, PartialEq, Message, Serialize, Deserialize)]
pub struct Collision {
    /// What was hit.
    pub kind: CollisionKind,
    /// The exact solid or person.
    #[serde(skip)]
    pub other: Option<SolidKind>,
    /// Which side of the robot the contact is on.
    pub side: ContactSide,
    /// Robot speed toward the other body at contact, m/s (positive: the robot drove into it).
    pub robot_closing_speed: f64,
    /// The other body's speed toward the robot at contact, m/s (people only).
    pub other_closing_speed: f64,
    /// Simulation time of the contact, s.
    pub time: f64,
}

/// Named per-episode metrics contributed by plugins (localisation error, safety counters, ...).
/// Ordered by name, so reports are deterministic.
#[derive(Debug, Clone, Default, PartialEq, Resource)]
pub struct EpisodeMetrics {
    /// Robot path length so far, metres.
    pub path_length: f64,
    /// The first collision of the episode, if any.
    pub collision: Option<Collision>,
    /// Plugin metrics by name.
    pub values: BTreeMap<String, f64>,
}

/// The per-episode metrics the world's plugins declared ([`SimBuilder::declare_metric`](crate::schedule::SimBuilder::declare_metric)):
/// every episode starts with each at 0, set by the core's reset right after it clears the
/// metrics, so a plugin's counters need no reset system of its own.
#[derive(Debug, Clone, Default, PartialEq, Resource)]
pub struct DeclaredMetrics(pub BTreeSet<String>);

impl EpisodeMetrics {
    /// Sets a named metric.
    pub fn set(&mut self, name: &str, value: f64) {
        self.values.insert(name.to_string(), value);
    }
    /// Adds to a named metric (starting from 0).
    pub fn add(&mut self, name: &str, value: f64) {
        *self.values.entry(name.to_string()).or_insert(0.0) += value;
    }
    /// Keeps the minimum of a named metric.
    pub fn min(&mut self, name: &str, value: f64) {
        let e = self.values.entry(name.to_string()).or_insert(value);
        if value < *e {
            *e = value;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_most_restrictive_request_does_not_depend_on_order() {
        let reqs = [
            ("a", 0.2, 0.1),
            ("b", -0.2, 0.0),
            ("c", 0.0, 0.5),
            ("d", 0.0, -0.1),
        ];
        let mut forward = SafetyRequests::default();
        let mut backward = SafetyRequests::default();
        for r in reqs {
            forward.push(r.0, r.1, r.2);
        }
        for r in reqs.iter().rev() {
            backward.push(r.0, r.1, r.2);
        }
        let f = forward.most_restrictive().unwrap();
        assert_eq!(f, backward.most_restrictive().unwrap());
        assert_eq!((f.rule.as_str(), f.v, f.w), ("d", 0.0, -0.1));
        assert!(SafetyRequests::default().most_restrictive().is_none());
        forward.push_evasive("escape", -0.3, 0.0);
        forward.push_evasive("faster escape", -0.5, 0.0);
        let e = forward.most_restrictive().unwrap();
        assert_eq!((e.rule.as_str(), e.evasive), ("escape", true));
    }
}
