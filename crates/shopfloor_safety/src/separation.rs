//! Speed-and-separation monitoring from the lidar, as safety laser scanners on industrial AMRs do
//! it (ISO 3691-4): two fields ahead of the robot in its direction of travel, as wide as its
//! footprint plus `safety.separation.width_margin_m` on each side and growing with its speed.
//!
//! - **Protective field**: from the footprint's edge to `protective_m + speed * stopping_time_s`.
//!   A lidar hit inside it stops translation (a `SafetyRequest` named `separation.protective`
//!   of `(0, w)`: the footprint is round, so turning in place sweeps nothing new and lets the
//!   policy turn away from what blocks it).
//! - **Warning field**: the next `warning_m`. A hit inside it scales the command, keeping its
//!   curvature, from `min_speed_scale` at the protective edge linearly up to 1 at the far edge
//!   (`separation.warning`).
//!
//! `speed` is the larger of the robot's measured speed and the proposed one: without
//! acceleration limits a command takes effect within the tick, so the field must cover it. A
//! command that does not translate (`v = 0`) is not restricted. With `react_to: Unmapped` (the
//! default) a hit within `map_tolerance_m` of a solid of the static map (a wall, obstacle or gate
//! post) is the map and does not count: the fields then guard against what the map does not
//! know, the people in the bundled worlds, perceived by the lidar and the map alone (no ground
//! truth), and the robot still threads gates whose posts lie beside its path. `Anything` counts
//! every hit, as a scanner without field muting.
//!
//! The rule runs in `SafetySystems::Decide` beside the detector's brake; the core combines the
//! requests, the most restrictive winning (the brake's `(0, 0)` beats a protective stop, which
//! beats a warning slow-down).
//!
//! **Metrics** (per episode, when `safety.separation` is set):
//!
//! | metric | unit | meaning |
//! |---|---|---|
//! | `separation.protective_stops` | count | onsets of a protective stop |
//! | `separation.protective_time_s` | s | control periods with a protective stop |
//! | `separation.warning_time_s` | s | control periods slowed by the warning field |
//!
//! The robot's [`SeparationState`] holds this tick's zone and nearest gap.

use bevy_ecs::prelude::*;
use shopfloor_core::components::{
    BodyVelocity, EpisodeMetrics, Pose2, ProposedCommand, Robot, SafetyRequests, SimClock,
};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::scenario::{SeparationConfig, SeparationTarget};
use shopfloor_core::schedule::{Plugin, ResetSystems, SafetySystems, SimBuilder};
use shopfloor_sensors::LidarScan;
use shopfloor_sensors::lidar::LidarSensor;

/// Metric names.
pub mod metrics {
    /// Onsets of a protective stop.
    pub const PROTECTIVE_STOPS: &str = "separation.protective_stops";
    /// Seconds with a protective stop.
    pub const PROTECTIVE_TIME: &str = "separation.protective_time_s";
    /// Seconds slowed by the warning field.
    pub const WARNING_TIME: &str = "separation.warning_time_s";
}

/// The name of a protective stop's requests in [`SafetyRequests`].
pub const PROTECTIVE_RULE: &str = "separation.protective";
/// The name of a warning slow-down's requests in [`SafetyRequests`].
pub const WARNING_RULE: &str = "separation.warning";

/// Which field the nearest hit lies in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Zone {
    /// Nothing in either field (or the command does not translate).
    #[default]
    Free,
    /// Something in the warning field: slowed down.
    Warning,
    /// Something in the protective field: translation stopped.
    Protective,
}

/// The rule's state on the robot, for recorders and tests.
#[derive(Component, Debug, Clone, Copy, PartialEq, Default)]
pub struct SeparationState {
    /// This tick's zone.
    pub zone: Zone,
    /// Distance from the footprint's edge to the nearest counted hit in the corridor ahead,
    /// metres (infinity when there is none).
    pub gap: f64,
}

/// The far edges of the protective and warning fields beyond the footprint, metres, at `speed`.
pub fn field_lengths(cfg: &SeparationConfig, speed: f64) -> (f64, f64) {
    let protective = cfg.protective_m + speed.abs() * cfg.stopping_time_s;
    (protective, protective + cfg.warning_m)
}

/// How far ahead of a round footprint of `radius` the point `(x, y)` of the robot frame (`x`
/// along the direction of travel) lies, when it is inside the corridor of half-width
/// `half_width`; `None` beside or behind it.
pub fn gap_ahead(x: f64, y: f64, radius: f64, half_width: f64) -> Option<f64> {
    if y.abs() > half_width || x <= 0.0 {
        return None;
    }
    let edge = (radius * radius - y * y).max(0.0).sqrt();
    Some((x - edge).max(0.0))
}

/// What the fields make of the nearest gap: the zone and the command it allows instead of the
/// proposed `(v, w)` (`None` when the proposed one stands).
pub fn decide(
    cfg: &SeparationConfig,
    gap: f64,
    speed: f64,
    v: f64,
    w: f64,
) -> (Zone, Option<(f64, f64)>) {
    if v == 0.0 {
        return (Zone::Free, None);
    }
    let (protective, warning) = field_lengths(cfg, speed);
    if gap <= protective {
        return (Zone::Protective, Some((0.0, w)));
    }
    if gap <= warning && warning > protective {
        let t = (gap - protective) / (warning - protective);
        let scale = cfg.min_speed_scale + (1.0 - cfg.min_speed_scale) * t;
        return (Zone::Warning, Some((v * scale, w * scale)));
    }
    (Zone::Free, None)
}

/// The rule's settings in a world.
#[derive(Resource, Debug, Clone)]
struct SeparationRuntime {
    cfg: SeparationConfig,
    radius: f64,
}

/// Adds the separation rule when the scenario's `safety.separation` is set (nothing otherwise).
/// Needs the lidar: add it after `shopfloor_sensors::SensorsPlugin`.
#[derive(Debug, Clone, Copy, Default)]
pub struct SeparationPlugin;

impl Plugin for SeparationPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        let Some(cfg) = s.safety.separation.clone() else {
            return;
        };
        let robot = crate::tracking::robot_with_lidar(sim.world_mut());
        let world = sim.world_mut();
        let Some(robot) = robot else {
            sim.fail(
                "safety.separation: the robot has no lidar; set sensors.lidar and add \
                 shopfloor_sensors::SensorsPlugin before SeparationPlugin",
            );
            return;
        };
        world.entity_mut(robot).insert(SeparationState::default());
        sim.insert_resource(SeparationRuntime {
            cfg,
            radius: s.robot.footprint_radius,
        })
        .declare_metric(metrics::PROTECTIVE_STOPS)
        .declare_metric(metrics::PROTECTIVE_TIME)
        .declare_metric(metrics::WARNING_TIME)
        .add_reset_systems(ResetSystems::Init, reset_separation)
        .add_safety_systems(SafetySystems::Decide, separation);
    }

    fn name(&self) -> &str {
        "separation"
    }
}

/// `ResetSystems::Init`: the fields clear (the monitor's metrics are declared, so they start at
/// 0 without a reset).
fn reset_separation(mut q: Query<&mut SeparationState, With<Robot>>) {
    for mut s in &mut q {
        *s = SeparationState::default();
    }
}

/// The nearest gap in the corridor ahead (in the direction `sign` of travel) over the scan's
/// hits, leaving out those the map explains when the rule reacts to unmapped things only.
fn nearest_gap(
    rt: &SeparationRuntime,
    map: &FloorMap,
    pose: Pose2,
    sensor: &LidarSensor,
    scan: &LidarScan,
    sign: f64,
    reach: f64,
) -> f64 {
    let lidar = sensor.0.lidar();
    let origin = lidar.origin(pose);
    let (sin, cos) = pose.theta.sin_cos();
    let half_width = rt.radius + rt.cfg.width_margin_m;
    let mut nearest = f64::INFINITY;
    let beams = scan
        .ranges
        .iter()
        .zip(&scan.hits)
        .zip(lidar.beam_directions(pose));
    for ((&range, &hit), d) in beams {
        if !hit {
            continue;
        }
        let world = Vec2::new(
            origin[0] + f64::from(range) * d[0],
            origin[1] + f64::from(range) * d[1],
        );
        let (dx, dy) = (world.x - pose.x, world.y - pose.y);
        let (x, y) = (cos * dx + sin * dy, -sin * dx + cos * dy);
        let Some(gap) = gap_ahead(sign * x, y, rt.radius, half_width) else {
            continue;
        };
        if gap >= nearest || gap > reach {
            continue;
        }
        if rt.cfg.react_to == SeparationTarget::Unmapped
            && map.clearance(world) <= rt.cfg.map_tolerance_m
        {
            continue;
        }
        nearest = gap;
    }
    nearest
}

type RobotItems<'a> = (
    &'a Pose2,
    &'a BodyVelocity,
    &'a ProposedCommand,
    &'a LidarSensor,
    &'a LidarScan,
    &'a mut SafetyRequests,
    &'a mut SeparationState,
);

/// `SafetySystems::Decide`: the fields' request and the metrics.
fn separation(
    rt: Res<SeparationRuntime>,
    map: Res<FloorMap>,
    clock: Res<SimClock>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut q: Query<RobotItems, With<Robot>>,
) {
    for (pose, body, proposed, sensor, scan, mut requests, mut state) in &mut q {
        let speed = body.v.abs().max(proposed.v.abs());
        let (_, reach) = field_lengths(&rt.cfg, speed);
        let gap = if proposed.v == 0.0 {
            f64::INFINITY
        } else {
            nearest_gap(&rt, &map, *pose, sensor, scan, proposed.v.signum(), reach)
        };
        let (zone, command) = decide(&rt.cfg, gap, speed, proposed.v, proposed.w);
        match (zone, command) {
            (Zone::Protective, Some((v, w))) => {
                requests.push(PROTECTIVE_RULE, v, w);
                metrics.add(metrics::PROTECTIVE_TIME, clock.control_period);
                if state.zone != Zone::Protective {
                    metrics.add(metrics::PROTECTIVE_STOPS, 1.0);
                }
            }
            (Zone::Warning, Some((v, w))) => {
                requests.push(WARNING_RULE, v, w);
                metrics.add(metrics::WARNING_TIME, clock.control_period);
            }
            _ => {}
        }
        *state = SeparationState { zone, gap };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_grow_with_speed() {
        let cfg = SeparationConfig::default();
        assert_eq!(field_lengths(&cfg, 0.0), (0.3, 1.3));
        let (p, w) = field_lengths(&cfg, -0.8);
        assert!((p - 0.7).abs() < 1e-12 && (w - 1.7).abs() < 1e-12);
    }

    #[test]
    fn the_corridor_follows_the_round_footprint() {
        // Straight ahead: the gap is measured from the front of the disc.
        assert_eq!(gap_ahead(1.0, 0.0, 0.25, 0.35), Some(0.75));
        // Beside the disc but inside the margin: measured from the robot's centre line.
        assert_eq!(gap_ahead(0.5, 0.3, 0.25, 0.35), Some(0.5));
        // Outside the corridor, or behind.
        assert_eq!(gap_ahead(0.5, 0.36, 0.25, 0.35), None);
        assert_eq!(gap_ahead(-0.5, 0.0, 0.25, 0.35), None);
        // Touching counts as no gap at all.
        assert_eq!(gap_ahead(0.2, 0.0, 0.25, 0.35), Some(0.0));
    }

    #[test]
    fn zones_stop_slow_or_leave_the_command() {
        let cfg = SeparationConfig::default();
        // At 0.4 m/s: protective to 0.5 m, warning to 1.5 m.
        assert_eq!(
            decide(&cfg, 0.4, 0.4, 0.4, 0.2),
            (Zone::Protective, Some((0.0, 0.2)))
        );
        let (zone, cmd) = decide(&cfg, 1.0, 0.4, 0.4, 0.2);
        let (v, w) = cmd.unwrap();
        assert_eq!(zone, Zone::Warning);
        // Half-way through the warning field: scale 0.2 + 0.8 * 0.5 = 0.6, curvature kept.
        assert!((v - 0.24).abs() < 1e-12 && (w - 0.12).abs() < 1e-12);
        assert_eq!(decide(&cfg, 1.6, 0.4, 0.4, 0.2), (Zone::Free, None));
        // Turning in place is never restricted.
        assert_eq!(decide(&cfg, 0.0, 0.0, 0.0, 1.0), (Zone::Free, None));
        // Reversing is restricted like driving forward (the caller measures the gap behind).
        assert_eq!(
            decide(&cfg, 0.1, 0.3, -0.3, 0.0),
            (Zone::Protective, Some((0.0, 0.0)))
        );
    }

    #[test]
    fn a_warning_field_of_zero_length_only_stops() {
        let cfg = SeparationConfig {
            warning_m: 0.0,
            ..SeparationConfig::default()
        };
        assert_eq!(decide(&cfg, 0.31, 0.0, 0.5, 0.0), (Zone::Free, None));
        assert_eq!(decide(&cfg, 0.3, 0.0, 0.5, 0.0).0, Zone::Protective);
    }
}
