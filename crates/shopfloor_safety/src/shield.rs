//! The route shield (`plugins: {"shield": ()}`): a collision monitor on the static map for any
//! policy, learned ones included. Every tick it rolls the proposed action out on the world's
//! inflated cost grid (walls, obstacles, map boxes, gate posts) from the pose the observation
//! reads (the scenario's `observation.pose_source`: the EKF estimate or the GPS fix, not the
//! truth, unless `pose: Truth` asks for it) and, when the footprint would come within `margin_m` of a solid,
//! replaces it with the first clear action of the turn toward the robot's route, forward and
//! the other turn: the vetting the scripted follower applies to its own choice
//! ([`shopfloor_core::navigation::local::vet_action`]). A turn is vetted until the robot would
//! face its route (at most a half turn), so a U-turn after a gate goes round on the side with
//! room; forward and straight commands are vetted for `horizon_s` seconds.
//!
//! It amends the proposal itself, in `SafetySystems::Amend`, after perception and before the rules decide: it sees
//! only the static world, and people stay the other rules' job (the detector's brake,
//! speed-and-separation monitoring, evasion), which then judge the shielded command, so a brake
//! still stops the robot and a warning field slows the turn rather than a forward drive into
//! the wall. A proposal that is not an action of the scenario's table (a policy writing its
//! own command) is left alone.
//!
//! ```ron
//! plugins: {"shield": (horizon_s: 0.8, margin_m: 0.01, pose: Observed)},
//! ```
//!
//! It is as good as the pose it reads: from the EKF estimate (a few centimetres off, as the
//! generalist's scenarios observe) it keeps the robot off the walls; from a raw GPS fix (about
//! 0.3 m off) it still lets some collisions through.
//!
//! **Metrics** (per episode, when the section is present):
//!
//! | metric | unit | meaning |
//! |---|---|---|
//! | `shield.interventions` | count | ticks whose action the shield replaced |

use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};
use shopfloor_core::components::{EpisodeMetrics, Pose2, ProposedCommand, Robot};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::wrap_angle;
use shopfloor_core::mission::MissionState;
use shopfloor_core::navigation::{Navigator, RobotRoute, WorldNavigator, local};
use shopfloor_core::observation::VectorReadings;
use shopfloor_core::policy::{
    PURSUIT_CORNER_RAD, PURSUIT_LOOKAHEAD_M, PURSUIT_REACHED_M, VET_HORIZON_S, VET_MARGIN_M,
};
use shopfloor_core::scenario::{Issue, RoutePose, Scenario, range_issue};
use shopfloor_core::schedule::{Plugin, SafetySystems, SimBuilder};
use shopfloor_core::sections::ScenarioSection;

/// The name of the shield's scenario section.
pub const SHIELD_RULE: &str = "shield";
/// Metric: ticks whose action the shield replaced.
pub const INTERVENTIONS: &str = "shield.interventions";

/// The `plugins.shield` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldSettings {
    /// How long a forward or straight action is held when vetting it, seconds (default 0.8;
    /// a turn is held until the robot faces its route).
    #[serde(default = "default_horizon")]
    pub horizon_s: f64,
    /// Clearance kept beyond the footprint, metres (default 0.01).
    #[serde(default = "default_margin")]
    pub margin_m: f64,
    /// The pose it vets from: `Observed` (default; the observation's `pose_source`, or the
    /// truth in a world that observes no vector) or `Truth` (an ablation, or a robot with
    /// perfect localisation).
    #[serde(default)]
    pub pose: RoutePose,
}

fn default_horizon() -> f64 {
    VET_HORIZON_S
}

fn default_margin() -> f64 {
    VET_MARGIN_M
}

impl Default for ShieldSettings {
    fn default() -> Self {
        Self {
            horizon_s: default_horizon(),
            margin_m: default_margin(),
            pose: RoutePose::default(),
        }
    }
}

impl ScenarioSection for ShieldSettings {
    const NAME: &'static str = SHIELD_RULE;

    fn validate(&self) -> Vec<Issue> {
        [
            range_issue("horizon_s", self.horizon_s, 0.05, 10.0),
            range_issue("margin_m", self.margin_m, 0.0, 1.0),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

/// The shield's settings and the cost grid it vets on, per world.
#[derive(Resource)]
struct ShieldRuntime {
    settings: ShieldSettings,
    navigator: Arc<Navigator>,
    scenario: Arc<Scenario>,
}

/// Adds the route shield when the scenario has a `plugins.shield` section (nothing otherwise).
#[derive(Debug, Clone, Copy, Default)]
pub struct ShieldPlugin;

impl Plugin for ShieldPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let Some(settings) = sim.optional_section::<ShieldSettings>() else {
            return;
        };
        let scenario = sim.scenario_arc();
        let navigator = match sim.world().get_resource::<WorldNavigator>() {
            Some(n) => Ok(n.0.clone()),
            None => Navigator::new(sim.world().resource::<FloorMap>(), &scenario).map(Arc::new),
        };
        let navigator = match navigator {
            Ok(n) => n,
            Err(e) => {
                sim.fail(format!(
                    "plugins.shield: {}",
                    shopfloor_core::navigation::describe_passage_error(&e)
                ));
                return;
            }
        };
        sim.insert_resource(ShieldRuntime {
            settings,
            navigator,
            scenario,
        })
        .declare_metric(INTERVENTIONS)
        .add_safety_systems(SafetySystems::Amend, shield);
    }

    fn name(&self) -> &str {
        "shield"
    }
}

/// `SafetySystems::Amend`: vets the proposal, and replaces it when it is not clear.
fn shield(
    rt: Res<ShieldRuntime>,
    map: Res<FloorMap>,
    mission: Res<MissionState>,
    readings: Option<Res<VectorReadings>>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut robots: Query<(&Pose2, &mut ProposedCommand, Option<&RobotRoute>), With<Robot>>,
) {
    let s = &rt.scenario;
    for (truth, mut proposed, route) in &mut robots {
        let Some(wanted) = proposed.action.filter(|&a| a < s.actions.len()) else {
            continue;
        };
        let pose = match (rt.settings.pose, &readings) {
            (RoutePose::Observed, Some(r)) => r.pose,
            _ => *truth,
        };
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            continue;
        }
        let err = toward_route(&map, &mission, route, pose);
        let r = s.robot.footprint_radius + rt.settings.margin_m;
        let grid = rt.navigator.grid();
        let chosen = local::vet_action(grid, s, pose, err, wanted, rt.settings.horizon_s, r);
        if chosen != wanted {
            let a = &s.actions[chosen];
            *proposed = ProposedCommand {
                action: Some(chosen),
                v: a.v,
                w: a.w,
            };
            metrics.add(INTERVENTIONS, 1.0);
        }
    }
}

/// The bearing of where the robot should head, relative to its heading: the route's pursuit
/// point while a route is followed, else the due gate's middle (0 once every gate is passed).
fn toward_route(
    map: &FloorMap,
    mission: &MissionState,
    route: Option<&RobotRoute>,
    pose: Pose2,
) -> f64 {
    let Some(gate) = map.gates.get(mission.next_gate) else {
        return 0.0;
    };
    let target = route
        .and_then(|r| r.tracker.as_ref())
        .map_or(gate.mid, |t| {
            t.pursuit_point(PURSUIT_LOOKAHEAD_M, PURSUIT_CORNER_RAD, PURSUIT_REACHED_M)
        });
    let d = target - pose.position();
    wrap_angle(d.y.atan2(d.x) - pose.theta)
}
