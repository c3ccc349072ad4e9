//! The scenario schema: serde types for every section of a scenario RON file.
//!
//! Units: metres, seconds, radians per second for rates; angles in files are degrees and are
//! named `*_deg`. The floor is the rectangle `[0, size.0] x [0, size.1]`, z points up, headings
//! are measured counter-clockwise from +x. Every struct denies unknown fields, so a typo is an
//! error that names the field; fields that may be left out have documented defaults.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{
    Generator, MapConfig, MetricsConfig, NavigationConfig, ObservationSpec, PeopleConfig,
    PluginSection, SafetyConfig, SensorsConfig, Variation,
};

/// A point or vector on the floor plane, `(x, y)` in metres.
pub type Xy = (f64, f64);

/// A colour as `(r, g, b)` with each channel in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rgb(pub f32, pub f32, pub f32);

impl Rgb {
    /// The colour as an array.
    pub fn to_array(self) -> [f32; 3] {
        [self.0, self.1, self.2]
    }
    /// The colour as 8-bit channels.
    pub fn to_u8(self) -> [u8; 3] {
        let c = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        [c(self.0), c(self.1), c(self.2)]
    }
}

/// A whole world: floor, walls, obstacles, the ordered gates, the robot, timing, reward,
/// sensors, observation spec, people and safety.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name shown in reports.
    #[serde(default = "default_name")]
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Version of this scenario's dynamics and reward; bump it when they change.
    #[serde(default = "default_version")]
    pub version: u32,
    /// Base seed of episodes run from this scenario when no seed is given.
    #[serde(default)]
    pub seed: u64,
    /// The floor rectangle (required unless a `generator` draws it).
    #[serde(default)]
    pub floor: Floor,
    /// Wall segments.
    #[serde(default)]
    pub walls: Vec<Wall>,
    /// Machines, racks, pallets: boxes and cylinders standing on the floor.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// A ROS map_server map (YAML + PGM/PNG) whose occupied cells become static solids beside
    /// the walls and obstacles; left out of the RON when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<MapConfig>,
    /// The workstations, in the order the robot must pass them (drawn by a `generator`).
    #[serde(default)]
    pub gates: Vec<Gate>,
    /// The robot's body and where it starts.
    #[serde(default)]
    pub robot: RobotConfig,
    /// The discrete action table: index `i` of the action space drives `actions[i]`.
    #[serde(default = "default_actions")]
    pub actions: Vec<ActionSpec>,
    /// Control period, physics sub-steps, episode limit.
    #[serde(default)]
    pub timing: Timing,
    /// Gate rules.
    #[serde(default)]
    pub mission: MissionConfig,
    /// Reward scales (paper Eq. 4).
    #[serde(default)]
    pub reward: RewardConfig,
    /// GPS, IMU, encoders, camera and pose estimator.
    #[serde(default)]
    pub sensors: SensorsConfig,
    /// What the policy observes.
    #[serde(default)]
    pub observation: ObservationSpec,
    /// People walking on the floor.
    #[serde(default)]
    pub people: PeopleConfig,
    /// The safety arbiter.
    #[serde(default)]
    pub safety: SafetyConfig,
    /// The navigation metric suite; left out of the canonical RON while it holds the defaults.
    #[serde(default, skip_serializing_if = "MetricsConfig::is_default")]
    pub metrics: MetricsConfig,
    /// Route-guided navigation: the inflated cost grid, gate passages and replanning of the
    /// robot's global route (`shopfloor_core::navigation`); left out of the canonical RON while
    /// it holds the defaults.
    #[serde(default, skip_serializing_if = "NavigationConfig::is_default")]
    pub navigation: NavigationConfig,
    /// Jitter drawn anew each episode on the world above, which makes the file a distribution
    /// of worlds (`shopfloor_core::scenario::distribution`); left out of the RON when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variation: Option<Variation>,
    /// A procedural floor drawn anew each episode in place of the file's floor size, walls,
    /// obstacles, gates and start (`shopfloor_core::scenario::generator`); left out of the RON
    /// when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<Generator>,
    /// Plugins' own sections by name, each typed and checked by the plugin that reads it when
    /// the environment is built (`plugins: {"proximity": (noise_std: 0.05)}`, see
    /// `shopfloor_core::sections`); left out of the RON when empty.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub plugins: BTreeMap<String, PluginSection>,
}

fn default_name() -> String {
    "unnamed".into()
}
fn default_version() -> u32 {
    1
}

/// The floor rectangle `[origin.0, origin.0 + size.0] x [origin.1, origin.1 + size.1]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Floor {
    /// Extent along x and y, metres (required unless a `generator` draws it or a `map` gives
    /// it: a scenario with a map that leaves the size out has the map's rectangle as its floor).
    #[serde(default)]
    pub size: Xy,
    /// The floor's lower-left corner, metres (default `(0, 0)`; a floor taken from a map has
    /// the map's origin, so positions are written in the map's own frame, as RViz shows them).
    /// Left out of the canonical RON at `(0, 0)`.
    #[serde(default, skip_serializing_if = "is_origin")]
    pub origin: Xy,
    /// Floor colour seen by the camera.
    #[serde(default = "default_floor_colour")]
    pub colour: Rgb,
    /// When set, walls of this thickness and height are added along the four edges,
    /// on the outside of the floor rectangle.
    #[serde(default)]
    pub perimeter: Option<Perimeter>,
}

fn is_origin(p: &Xy) -> bool {
    *p == (0.0, 0.0)
}

impl Floor {
    /// The lower-left and upper-right corners, metres.
    pub fn bounds(&self) -> (Xy, Xy) {
        let (o, s) = (self.origin, self.size);
        (o, (o.0 + s.0, o.1 + s.1))
    }
}

impl Default for Floor {
    /// No floor: a size of zero, which validation refuses unless a generator draws the size.
    fn default() -> Self {
        Self {
            size: (0.0, 0.0),
            origin: (0.0, 0.0),
            colour: default_floor_colour(),
            perimeter: None,
        }
    }
}

fn default_floor_colour() -> Rgb {
    Rgb(0.55, 0.55, 0.52)
}

/// Walls added around the floor's edges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perimeter {
    /// Wall thickness, metres.
    #[serde(default = "default_wall_thickness")]
    pub thickness: f64,
    /// Wall height, metres.
    #[serde(default = "default_wall_height")]
    pub height: f64,
    /// Wall colour.
    #[serde(default = "default_wall_colour")]
    pub colour: Rgb,
}

impl Default for Perimeter {
    fn default() -> Self {
        Self {
            thickness: default_wall_thickness(),
            height: default_wall_height(),
            colour: default_wall_colour(),
        }
    }
}

/// A straight wall between two points, centred on the segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// One end of the wall's centre line.
    pub from: Xy,
    /// The other end.
    pub to: Xy,
    /// Thickness, metres (default 0.2).
    #[serde(default = "default_wall_thickness")]
    pub thickness: f64,
    /// Height, metres (default 2.5).
    #[serde(default = "default_wall_height")]
    pub height: f64,
    /// Colour (default light grey).
    #[serde(default = "default_wall_colour")]
    pub colour: Rgb,
}

pub(crate) fn default_wall_thickness() -> f64 {
    0.2
}
pub(crate) fn default_wall_height() -> f64 {
    2.5
}
pub(crate) fn default_wall_colour() -> Rgb {
    Rgb(0.82, 0.82, 0.78)
}

/// A footprint of an obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    /// A box with its centre, full size along its own axes and a rotation about z.
    Box {
        /// Centre, metres.
        center: Xy,
        /// Full extent along the box's own x and y axes, metres.
        size: Xy,
        /// Rotation about z, degrees (default 0).
        #[serde(default)]
        yaw_deg: f64,
    },
    /// An upright cylinder.
    Cylinder {
        /// Centre, metres.
        center: Xy,
        /// Radius, metres.
        radius: f64,
    },
}

/// A machine, rack or pallet standing on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Optional name for reports.
    #[serde(default)]
    pub name: String,
    /// Footprint.
    pub shape: Shape,
    /// Height, metres.
    pub height: f64,
    /// Colour.
    #[serde(default = "default_obstacle_colour")]
    pub colour: Rgb,
}

fn default_obstacle_colour() -> Rgb {
    Rgb(0.25, 0.35, 0.6)
}

/// A workstation: two posts the robot must pass between, in the gate's forward direction.
///
/// The posts are listed left first, as seen by a robot driving through the gate, so the
/// forward direction is the segment `posts[0] -> posts[1]` turned 90 degrees counter-clockwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gate {
    /// Name for reports.
    #[serde(default)]
    pub name: String,
    /// Left and right post centres.
    pub posts: (Xy, Xy),
    /// Post radius, metres (default 0.1).
    #[serde(default = "default_post_radius")]
    pub post_radius: f64,
    /// Post height, metres (default 1.0).
    #[serde(default = "default_post_height")]
    pub post_height: f64,
    /// Post colour.
    pub colour: Rgb,
}

fn default_post_radius() -> f64 {
    0.1
}
fn default_post_height() -> f64 {
    1.0
}

/// Where the robot starts an episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Start {
    /// A fixed pose.
    Pose {
        /// Position, metres.
        position: Xy,
        /// Heading, degrees counter-clockwise from +x.
        heading_deg: f64,
    },
    /// A pose drawn uniformly from a rectangle and a heading range (free space only).
    Region {
        /// Lower corner, metres.
        min: Xy,
        /// Upper corner, metres.
        max: Xy,
        /// Heading range, degrees.
        heading_deg: (f64, f64),
    },
}

/// The robot: a differential-drive base (Pioneer 3-DX defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Start pose or spawn region.
    #[serde(default = "default_start")]
    pub start: Start,
    /// Wheel radius, metres (0.0975).
    #[serde(default = "default_wheel_radius")]
    pub wheel_radius: f64,
    /// Distance between the wheels, metres (0.33).
    #[serde(default = "default_axle_length")]
    pub axle_length: f64,
    /// Top speed of each wheel's rim, m/s (1.2); commands beyond it are scaled down,
    /// keeping the curvature.
    #[serde(default = "default_max_speed")]
    pub max_speed: f64,
    /// Radius of the round footprint used for collisions, metres (0.26).
    #[serde(default = "default_footprint_radius")]
    pub footprint_radius: f64,
    /// Body height, metres (0.3).
    #[serde(default = "default_robot_height")]
    pub height: f64,
    /// Linear acceleration limit, m/s^2; `None` follows commands at once.
    #[serde(default)]
    pub max_linear_accel: Option<f64>,
    /// Angular acceleration limit, rad/s^2; `None` follows commands at once.
    #[serde(default)]
    pub max_angular_accel: Option<f64>,
    /// Colour of the body.
    #[serde(default = "default_robot_colour")]
    pub colour: Rgb,
}

fn default_start() -> Start {
    Start::Pose {
        position: (1.0, 1.0),
        heading_deg: 0.0,
    }
}
fn default_wheel_radius() -> f64 {
    0.0975
}
fn default_axle_length() -> f64 {
    0.33
}
fn default_max_speed() -> f64 {
    1.2
}
fn default_footprint_radius() -> f64 {
    0.26
}
fn default_robot_height() -> f64 {
    0.3
}
fn default_robot_colour() -> Rgb {
    Rgb(0.8, 0.15, 0.1)
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            start: default_start(),
            wheel_radius: default_wheel_radius(),
            axle_length: default_axle_length(),
            max_speed: default_max_speed(),
            footprint_radius: default_footprint_radius(),
            height: default_robot_height(),
            max_linear_accel: None,
            max_angular_accel: None,
            colour: default_robot_colour(),
        }
    }
}

/// One entry of the discrete action table: a body velocity command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpec {
    /// Name for logs.
    #[serde(default)]
    pub name: String,
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s (positive turns left).
    pub w: f64,
}

/// The paper's three actions: forward, turn left, turn right.
pub fn default_actions() -> Vec<ActionSpec> {
    vec![
        ActionSpec {
            name: "forward".into(),
            v: 0.5,
            w: 0.0,
        },
        ActionSpec {
            name: "left".into(),
            v: 0.15,
            w: 1.0,
        },
        ActionSpec {
            name: "right".into(),
            v: 0.15,
            w: -1.0,
        },
    ]
}

/// Time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Seconds per control step (one `Env::step`), default 0.1.
    #[serde(default = "default_control_period")]
    pub control_period: f64,
    /// Physics sub-steps per control step, default 2.
    #[serde(default = "default_substeps")]
    pub physics_substeps: u32,
    /// Episode limit in control steps; reaching it truncates the episode (default 1500).
    /// `Auto(slack: 2.0)` makes each episode's limit follow from its planned route instead:
    /// long routes do not time out by construction ([`StepLimit::Auto`]).
    #[serde(default = "default_max_steps")]
    pub max_steps: StepLimit,
}

/// An episode's step limit: a fixed count, or one that follows from the route.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "StepLimitText", into = "StepLimitText")]
pub enum StepLimit {
    /// This many control steps (`max_steps: 1500`).
    Steps(u32),
    /// `max(min_steps, ceil(slack * L / (speed * control_period)))` steps, with `L` the length
    /// of the episode's planned route from the robot's start through every gate
    /// (`shopfloor_core::navigation`): `max_steps: Auto(slack: 2.0)`, or `Auto` for the defaults.
    Auto(AutoLimit),
}

/// The parameters of [`StepLimit::Auto`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AutoLimit {
    /// Time allowed over the time the route takes at `speed` (default 2.0).
    #[serde(default = "default_slack")]
    pub slack: f64,
    /// The least limit, steps (default 500).
    #[serde(default = "default_min_steps")]
    pub min_steps: u32,
    /// The speed the route is timed at, m/s (default the fastest action's linear speed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
}

fn default_slack() -> f64 {
    2.0
}
fn default_min_steps() -> u32 {
    500
}

impl Default for AutoLimit {
    fn default() -> Self {
        Self {
            slack: default_slack(),
            min_steps: default_min_steps(),
            speed: None,
        }
    }
}

impl StepLimit {
    /// The fixed count, or `None` for a limit that follows from the route.
    pub fn fixed(&self) -> Option<u32> {
        match *self {
            StepLimit::Steps(n) => Some(n),
            StepLimit::Auto(_) => None,
        }
    }

    /// The limit of an episode whose planned route is `route_length` metres long.
    pub fn for_route(&self, route_length: f64, scenario: &Scenario) -> u32 {
        match *self {
            StepLimit::Steps(n) => n,
            StepLimit::Auto(a) => {
                let fastest = scenario.actions.iter().map(|a| a.v).fold(0.0, f64::max);
                let speed = a.speed.unwrap_or(fastest).max(1e-6);
                let steps = a.slack * route_length / (speed * scenario.timing.control_period);
                (steps.ceil().min(u32::MAX as f64) as u32).max(a.min_steps)
            }
        }
    }
}

impl From<u32> for StepLimit {
    fn from(n: u32) -> Self {
        StepLimit::Steps(n)
    }
}

impl PartialEq<u32> for StepLimit {
    fn eq(&self, other: &u32) -> bool {
        *self == StepLimit::Steps(*other)
    }
}

/// How scenario files write a [`StepLimit`]: a number, `Auto(...)` or a bare `Auto`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(
    untagged,
    expecting = "a step count such as 1500, Auto, or Auto(slack: 2.0, min_steps: 500, speed: 0.5) with any of its fields"
)]
enum StepLimitText {
    Steps(u32),
    Auto(AutoWith),
    AutoDefaults(AutoBare),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
enum AutoWith {
    Auto {
        #[serde(default = "default_slack")]
        slack: f64,
        #[serde(default = "default_min_steps")]
        min_steps: u32,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        speed: Option<f64>,
    },
}

#[derive(Debug, Clone, Serialize, Deserialize)]
enum AutoBare {
    Auto,
}

impl From<StepLimitText> for StepLimit {
    fn from(t: StepLimitText) -> Self {
        match t {
            StepLimitText::Steps(n) => StepLimit::Steps(n),
            StepLimitText::Auto(AutoWith::Auto {
                slack,
                min_steps,
                speed,
            }) => StepLimit::Auto(AutoLimit {
                slack,
                min_steps,
                speed,
            }),
            StepLimitText::AutoDefaults(AutoBare::Auto) => StepLimit::Auto(AutoLimit::default()),
        }
    }
}

impl From<StepLimit> for StepLimitText {
    fn from(l: StepLimit) -> Self {
        match l {
            StepLimit::Steps(n) => StepLimitText::Steps(n),
            StepLimit::Auto(a) => StepLimitText::Auto(AutoWith::Auto {
                slack: a.slack,
                min_steps: a.min_steps,
                speed: a.speed,
            }),
        }
    }
}

fn default_control_period() -> f64 {
    0.1
}
fn default_substeps() -> u32 {
    2
}
fn default_max_steps() -> StepLimit {
    StepLimit::Steps(1500)
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            control_period: default_control_period(),
            physics_substeps: default_substeps(),
            max_steps: default_max_steps(),
        }
    }
}

/// Gate rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionConfig {
    /// How far beyond each post the gate's line counts for a miss, metres (default 1.5):
    /// crossing the line forward within this margin but outside the posts is a miss.
    #[serde(default = "default_miss_margin")]
    pub miss_margin: f64,
}

fn default_miss_margin() -> f64 {
    1.5
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            miss_margin: default_miss_margin(),
        }
    }
}

/// How the progress term of the reward measures the distance to the due gate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ProgressMeasure {
    /// The straight-line distance to the gate's midpoint (paper Eq. 4).
    #[default]
    Straight,
    /// The distance along the robot's route (`navigation.route`) to the gate's midpoint: going
    /// round a rack that stands between the robot and its gate is progress.
    Route,
}

impl ProgressMeasure {
    fn is_straight(&self) -> bool {
        *self == ProgressMeasure::Straight
    }
}

/// Reward scales of paper Eq. 4, plus optional shaping terms that default to zero.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    /// Multiplies the progress term `dist_{k-1} - dist_k` (default 1).
    #[serde(default = "one")]
    pub progress_scale: f64,
    /// How `dist` is measured (default `Straight`, the paper's; skipped when straight, so
    /// scenarios that do not mention it keep their content hash).
    #[serde(default, skip_serializing_if = "ProgressMeasure::is_straight")]
    pub progress: ProgressMeasure,
    /// Reward on a collision (default -1).
    #[serde(default = "minus_one")]
    pub collision: f64,
    /// Reward for passing a gate in order (default +1).
    #[serde(default = "one")]
    pub gate: f64,
    /// Reward on a missed or out-of-order gate (default -1).
    #[serde(default = "minus_one")]
    pub miss: f64,
    /// Extra reward when the last gate is passed (default 0).
    #[serde(default)]
    pub success: f64,
    /// Reward added every step (default 0; a negative value is a time penalty).
    #[serde(default)]
    pub step: f64,
    /// Reward added every step on which a person is within `personal_space_m` of the robot's
    /// body (surface to surface; default 0, off, so paper Eq. 4 stays the reward; a negative
    /// value, e.g. -0.05, is a personal-space intrusion penalty). Skipped when 0, so scenarios
    /// without it serialise and hash as before it existed.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub person_intrusion: f64,
    /// The personal space `person_intrusion` guards, metres between the robot's and a person's
    /// body (default 0.5; skipped when 0.5).
    #[serde(default = "half", skip_serializing_if = "is_half")]
    pub personal_space_m: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
fn half() -> f64 {
    0.5
}
fn is_half(v: &f64) -> bool {
    *v == 0.5
}

fn one() -> f64 {
    1.0
}
fn minus_one() -> f64 {
    -1.0
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            progress_scale: 1.0,
            progress: ProgressMeasure::Straight,
            collision: -1.0,
            gate: 1.0,
            miss: -1.0,
            success: 0.0,
            step: 0.0,
            person_intrusion: 0.0,
            personal_space_m: half(),
        }
    }
}
