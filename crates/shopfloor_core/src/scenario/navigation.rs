//! Scenario section for route-guided navigation (`crate::navigation`): how the inflated cost
//! grid is built, how routes pass gates, and when the robot's route is replanned. The section
//! is left out of a scenario's canonical RON while it holds the defaults, so scenarios that do
//! not mention it keep their content hash.

use serde::{Deserialize, Serialize};

/// The `navigation` section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavigationConfig {
    /// The global route: cost grid, gate passages, replanning.
    #[serde(default)]
    pub route: RouteConfig,
}

impl NavigationConfig {
    /// Whether every field has its default (then the section is not serialised).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// Which pose the robot's route is planned and followed from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RoutePose {
    /// The pose the observation reads (`observation.pose_source`: the GPS fix, the EKF
    /// estimate, or truth where the scenario asks for it).
    #[default]
    Observed,
    /// The ground-truth pose (an ablation).
    Truth,
}

/// The global route on the static world, as Nav2's planner server and inflation layer build
/// it: an inflated cost grid around the robot's footprint, A* through the due gate's opening
/// and on through the gates after it, replanned when the robot leaves the route or is held up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteConfig {
    /// Cell size of the cost grid, metres (default 0.1; floors over 4 million cells get
    /// coarser cells).
    #[serde(default = "default_resolution")]
    pub resolution: f64,
    /// Clearance kept beyond `robot.footprint_radius`: cells whose centre is closer than the
    /// two together to a solid are lethal, m (default 0.08; at least half a cell diagonal keeps
    /// a route of cell moves collision-free).
    #[serde(default = "default_safety_margin")]
    pub safety_margin: f64,
    /// Distance from solids at which cells stop costing, metres (default 1.2; Nav2's
    /// `inflation_radius`).
    #[serde(default = "default_inflation_radius")]
    pub inflation_radius: f64,
    /// Decay of the cost beyond the lethal radius, per metre (default 3.0; Nav2's
    /// `cost_scaling_factor`).
    #[serde(default = "default_cost_scaling")]
    pub cost_scaling: f64,
    /// Extra cost per metre of a cell at the lethal radius, in metres of route (default 5.0):
    /// how far a route goes round to keep to the middle of an aisle and clear of posts.
    #[serde(default = "default_cost_weight")]
    pub cost_weight: f64,
    /// The straight run into a gate: the approach point lies this far before the opening's
    /// midpoint, metres (default 1.5, shortened where a solid stands closer than the robot's
    /// turning room).
    #[serde(default = "default_run")]
    pub approach_m: f64,
    /// The straight run out of a gate, metres (default 1.5, shortened likewise): room to turn
    /// and line up again when the route comes back through the gate.
    #[serde(default = "default_run")]
    pub exit_m: f64,
    /// Room to turn kept clear beyond the lethal radius where the robot must turn: at the
    /// ends of the runs into and out of gates, and where an episode starts, metres (default
    /// 0.3, the diameter of the default action table's tightest turning circle: a drive that
    /// cannot stand still sweeps it to turn).
    #[serde(default = "default_turn_room")]
    pub turn_room: f64,
    /// When the robot's route is planned anew.
    #[serde(default)]
    pub replan: ReplanConfig,
    /// The pose the robot's route is planned and followed from (default `Observed`, the pose
    /// the observation reads; never truth unless asked).
    #[serde(default)]
    pub pose: RoutePose,
}

fn default_resolution() -> f64 {
    0.1
}
fn default_safety_margin() -> f64 {
    0.08
}
fn default_inflation_radius() -> f64 {
    1.2
}
fn default_cost_scaling() -> f64 {
    3.0
}
fn default_cost_weight() -> f64 {
    5.0
}
fn default_turn_room() -> f64 {
    0.3
}
fn default_run() -> f64 {
    1.5
}

impl Default for RouteConfig {
    fn default() -> Self {
        Self {
            resolution: default_resolution(),
            safety_margin: default_safety_margin(),
            inflation_radius: default_inflation_radius(),
            cost_scaling: default_cost_scaling(),
            cost_weight: default_cost_weight(),
            approach_m: default_run(),
            exit_m: default_run(),
            turn_room: default_turn_room(),
            replan: ReplanConfig::default(),
            pose: RoutePose::default(),
        }
    }
}

/// When the robot's route is planned anew (Nav2's replanning behaviour tree, reduced to its
/// two triggers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplanConfig {
    /// The robot is farther than this from its route, metres (default 1.0).
    #[serde(default = "default_off_route")]
    pub off_route_m: f64,
    /// The robot has not advanced `progress_m` along its route for this long: it is held up
    /// (a standing worker, a crowd), and the route is planned round the people its sensors
    /// track, seconds (default 4.0).
    #[serde(default = "default_blocked")]
    pub blocked_s: f64,
    /// What counts as advancing along the route, metres (default 0.3).
    #[serde(default = "default_progress")]
    pub progress_m: f64,
}

fn default_off_route() -> f64 {
    1.0
}
fn default_blocked() -> f64 {
    4.0
}
fn default_progress() -> f64 {
    0.3
}

impl Default for ReplanConfig {
    fn default() -> Self {
        Self {
            off_route_m: default_off_route(),
            blocked_s: default_blocked(),
            progress_m: default_progress(),
        }
    }
}
