//! The evasive rule (`safety.evasion`): a person walking into the robot is not avoided by a
//! stop, so this rule moves out of the way.
//!
//! Every tick it tracks the people the lidar sees ([`crate::tracking`]: hits the static map does
//! not explain, no ground truth). A track is a **threat** when it has been seen twice, walks at
//! `min_person_speed` or more, is closing in, and, with the robot standing still, will pass
//! within `margin_m` of the footprint in the next `horizon_s`. Then the rule rolls out each
//! command of a small set ([`ESCAPES`], scaled to the robot's top speed, [`FAST_ESCAPES`] too
//! when `escape_speed` asks for them, and the proposed one):
//! the robot holds it for the horizon and then stands, every track walks on in a straight line
//! for twice the horizon (so backing away in a person's path, which only delays the collision,
//! scores as badly as it ends). It discards commands that come within `map_margin_m` of the
//! static map and requests the one that keeps the largest distance from every track, when it
//! beats the proposed command, as an **evasive** request (named `evasion`): the core lets it
//! outrank stops and slow-downs, since standing still is what gets the robot hit. The escape of
//! the last tick is kept while it scores within [`COMMITMENT`] of the best, so the robot does
//! not dither between two escapes. With `enough_clearance_m` a distance is enough: the rule
//! leaves a proposed command that keeps it alone, and otherwise requests, of the escapes that
//! keep it, the one nearest the proposed command (the smallest change), so in an aisle the
//! robot steps aside rather than backing out; the most distance only when none keeps enough.
//!
//! **Metrics** (per episode, when `safety.evasion` is set): `evasion.manoeuvres` (onsets),
//! `evasion.time_s` (control periods evading), `evasion.threats` (ticks with a threat).

use bevy_ecs::prelude::*;
use shopfloor_core::components::{
    EpisodeMetrics, Pose2, ProposedCommand, Robot, SafetyRequests, SimClock,
};
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::scenario::EvasionConfig;
use shopfloor_core::schedule::{Plugin, ResetSystems, SafetySystems, SimBuilder};

use crate::tracking::{PerceivedPeople, Track};

/// Metric names.
pub mod metrics {
    /// Onsets of an evasive manoeuvre.
    pub const MANOEUVRES: &str = "evasion.manoeuvres";
    /// Seconds evading.
    pub const TIME: &str = "evasion.time_s";
    /// Ticks with a threat.
    pub const THREATS: &str = "evasion.threats";
}

/// The name of the rule's requests in [`SafetyRequests`].
pub const EVASION_RULE: &str = "evasion";

/// Candidate escapes `(v as a fraction of the top speed, w in rad/s)`: back, forward, and both
/// on tight and wide arcs either way, turning in place, standing.
pub const ESCAPES: [(f64, f64); 15] = [
    (-0.4, 0.0),
    (0.4, 0.0),
    (-0.4, 0.8),
    (-0.4, -0.8),
    (0.4, 0.8),
    (0.4, -0.8),
    (-0.25, 1.0),
    (-0.25, -1.0),
    (0.25, 1.0),
    (0.25, -1.0),
    (-0.15, 0.0),
    (0.15, 0.0),
    (0.0, 1.0),
    (0.0, -1.0),
    (0.0, 0.0),
];

/// Fast escapes `(v as a fraction of safety.evasion.escape_speed, w in rad/s)`, tried before
/// [`ESCAPES`] when `escape_speed` is above 0.4: straight back and forward, wide arcs either
/// way, and forward turns.
pub const FAST_ESCAPES: [(f64, f64); 8] = [
    (-1.0, 0.0),
    (1.0, 0.0),
    (-1.0, 0.6),
    (-1.0, -0.6),
    (1.0, 0.6),
    (1.0, -0.6),
    (0.7, 1.0),
    (0.7, -1.0),
];

/// The last tick's escape is kept while it scores within this of the best, metres.
pub const COMMITMENT: f64 = 0.05;

/// Step of the roll-outs, seconds.
const ROLLOUT_DT: f64 = 0.1;

/// The rule's state on the robot, for recorders and tests.
#[derive(Component, Debug, Clone, Copy, PartialEq, Default)]
pub struct EvasionState {
    /// A track threatens the robot this tick.
    pub threat: bool,
    /// The rule requested an escape this tick.
    pub evading: bool,
    /// The escape requested this tick, `(v, w)`.
    pub escape: Option<(f64, f64)>,
}

/// Whether `track` will pass within `reach` of a robot standing at `robot` within `horizon`
/// seconds, closing in (and has been seen twice, walking at `min_speed` or more).
pub fn is_threat(track: &Track, robot: Vec2, reach: f64, horizon: f64, min_speed: f64) -> bool {
    let speed = track.velocity.norm();
    if track.seen < 2 || speed < min_speed {
        return false;
    }
    let p = track.position - robot;
    let closing = p.dot(&track.velocity);
    if closing >= 0.0 {
        return false;
    }
    let t = (-closing / (speed * speed)).min(horizon);
    (p + track.velocity * t).norm() < reach
}

/// The smallest distance between the robot's footprint and any track (of radius
/// `person_radius_m`, walking straight on) over twice the horizon, the robot driving `(v, w)`
/// from `pose` for the horizon and then standing; `None` when its arc comes within
/// `map_margin_m` of the static map.
pub fn rollout(
    pose: Pose2,
    (v, w): (f64, f64),
    tracks: &[Track],
    map: &FloorMap,
    cfg: &EvasionConfig,
    robot_radius: f64,
) -> Option<f64> {
    let hold = (cfg.horizon_s / ROLLOUT_DT).ceil() as usize;
    let (mut x, mut y, mut th) = (pose.x, pose.y, pose.theta);
    let mut nearest = f64::INFINITY;
    for k in 0..=2 * hold {
        let t = k as f64 * ROLLOUT_DT;
        let here = Vec2::new(x, y);
        if k > 0 && k <= hold && map.clearance(here) < robot_radius + cfg.map_margin_m {
            return None;
        }
        for tr in tracks {
            let q = tr.position + tr.velocity * t;
            nearest = nearest.min((q - here).norm() - robot_radius - cfg.person_radius_m);
        }
        if k < hold {
            (x, y, th) = arc_step((x, y, th), (v, w), ROLLOUT_DT);
        }
    }
    Some(nearest)
}

/// One step of `dt` seconds of a unicycle driving `(v, w)` from `(x, y, theta)` (midpoint
/// heading).
pub(crate) fn arc_step(
    (x, y, th): (f64, f64, f64),
    (v, w): (f64, f64),
    dt: f64,
) -> (f64, f64, f64) {
    let mid = th + w * dt * 0.5;
    (
        x + v * dt * mid.cos(),
        y + v * dt * mid.sin(),
        mid + w * dt * 0.5,
    )
}

/// Where the robot is and what it may do, for [`choose_escape`].
#[derive(Debug, Clone, Copy)]
pub struct EscapeContext<'a> {
    /// The robot's pose.
    pub pose: Pose2,
    /// The policy's command.
    pub proposed: (f64, f64),
    /// Last tick's escape, kept while nearly as good as the best.
    pub previous: Option<(f64, f64)>,
    /// The static map.
    pub map: &'a FloorMap,
    /// The rule's settings.
    pub cfg: &'a EvasionConfig,
    /// The robot's footprint radius, metres.
    pub robot_radius: f64,
    /// The robot's top speed, m/s.
    pub top_speed: f64,
}

/// The escape to request, if any: the candidate (of [`FAST_ESCAPES`] when asked for and
/// [`ESCAPES`], at the top speed) that keeps
/// the most distance from the tracks without touching the map (last tick's escape while it
/// scores within [`COMMITMENT`] of it), when it keeps more than the proposed command does.
/// With `enough_clearance_m`: none while the proposed command keeps that much, else the
/// candidate keeping that much that changes the proposed command least, and the most distance
/// only when no candidate keeps that much.
pub fn choose_escape(ctx: &EscapeContext, tracks: &[Track]) -> Option<(f64, f64)> {
    let score = |cmd| rollout(ctx.pose, cmd, tracks, ctx.map, ctx.cfg, ctx.robot_radius);
    let keep = score(ctx.proposed).unwrap_or(f64::NEG_INFINITY);
    let fast = ctx.cfg.escape_speed > ESCAPES[0].0.abs();
    let fast = FAST_ESCAPES
        .iter()
        .filter(|_| fast)
        .map(|&(fv, fw)| (fv * ctx.cfg.escape_speed, fw));
    let scored = fast
        .chain(ESCAPES)
        .filter_map(|(fv, fw)| {
            let cmd = (fv * ctx.top_speed, fw);
            score(cmd).map(|d| (cmd, d))
        })
        .collect::<Vec<_>>();
    if let Some(enough) = ctx.cfg.enough_clearance_m {
        if keep >= enough {
            return None;
        }
        if let Some(cmd) = nearest_enough(ctx, &scored, enough) {
            return Some(cmd);
        }
    }
    let mut best: Option<((f64, f64), f64)> = None;
    for &(cmd, d) in &scored {
        if best.is_none_or(|(_, b)| d > b) {
            best = Some((cmd, d));
        }
    }
    let (mut cmd, mut d) = best?;
    if let Some(prev) = ctx.previous
        && let Some(p) = score(prev)
        && p >= d - COMMITMENT
    {
        (cmd, d) = (prev, p);
    }
    (d > keep + 1e-9).then_some(cmd)
}

/// Of the escapes that keep `enough` from every track, the one nearest the policy's command
/// (speeds as fractions of the top speed, turn rates per rad/s): the smallest change that is
/// safe enough, as a safety filter should make. Last tick's escape while it is still enough and
/// changes the command by at most [`COMMITMENT`] more than the nearest, so the robot does not
/// dither.
fn nearest_enough(
    ctx: &EscapeContext,
    scored: &[((f64, f64), f64)],
    enough: f64,
) -> Option<(f64, f64)> {
    let change = |(v, w): (f64, f64)| {
        let dv = (v - ctx.proposed.0) / ctx.top_speed;
        let dw = w - ctx.proposed.1;
        (dv * dv + dw * dw).sqrt()
    };
    let mut best: Option<((f64, f64), f64)> = None;
    for &(cmd, d) in scored {
        let c = change(cmd);
        if d >= enough && best.is_none_or(|(_, b)| c < b) {
            best = Some((cmd, c));
        }
    }
    let (cmd, c) = best?;
    if let Some(prev) = ctx.previous
        && let Some(&(_, d)) = scored.iter().find(|(p, _)| *p == prev)
        && d >= enough
        && change(prev) <= c + COMMITMENT
    {
        return Some(prev);
    }
    Some(cmd)
}

/// The rule's settings in a world.
#[derive(Resource, Debug, Clone)]
struct EvasionRuntime {
    cfg: EvasionConfig,
    robot_radius: f64,
    top_speed: f64,
}

/// Adds the evasive rule when the scenario's `safety.evasion` is set (nothing otherwise). Needs
/// the lidar: add it after `shopfloor_sensors::SensorsPlugin`.
#[derive(Debug, Clone, Copy, Default)]
pub struct EvasionPlugin;

impl Plugin for EvasionPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        let Some(cfg) = s.safety.evasion.clone() else {
            return;
        };
        let robot = crate::tracking::robot_with_lidar(sim.world_mut());
        let world = sim.world_mut();
        let Some(robot) = robot else {
            sim.fail(
                "safety.evasion: the robot has no lidar; set sensors.lidar and add \
                 shopfloor_sensors::SensorsPlugin before EvasionPlugin",
            );
            return;
        };
        if world.get::<PerceivedPeople>(robot).is_none() {
            sim.fail(
                "safety.evasion: nobody tracks the people the lidar sees; add \
                 shopfloor_safety::PeopleTrackingPlugin before EvasionPlugin",
            );
            return;
        }
        world.entity_mut(robot).insert(EvasionState::default());
        sim.insert_resource(EvasionRuntime {
            cfg,
            robot_radius: s.robot.footprint_radius,
            top_speed: s.robot.max_speed,
        })
        .declare_metric(metrics::MANOEUVRES)
        .declare_metric(metrics::TIME)
        .declare_metric(metrics::THREATS)
        .add_reset_systems(ResetSystems::Init, reset_evasion)
        .add_safety_systems(SafetySystems::Decide, evade);
    }

    fn name(&self) -> &str {
        "evasion"
    }
}

/// `ResetSystems::Init`: no evasion under way (the rule's metrics are declared, so they start
/// at 0 without a reset).
fn reset_evasion(mut q: Query<&mut EvasionState, With<Robot>>) {
    // The tracks are the tracker's to clear (PeopleTrackingPlugin).
    for mut s in &mut q {
        *s = EvasionState::default();
    }
}

/// `SafetySystems::Decide`: the escape's request and the metrics.
fn evade(
    rt: Res<EvasionRuntime>,
    map: Res<FloorMap>,
    clock: Res<SimClock>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut q: Query<
        (
            &Pose2,
            &ProposedCommand,
            &PerceivedPeople,
            &mut SafetyRequests,
            &mut EvasionState,
        ),
        With<Robot>,
    >,
) {
    for (pose, proposed, people, mut requests, mut state) in &mut q {
        let reach = rt.robot_radius + rt.cfg.person_radius_m + rt.cfg.margin_m;
        let threat = people.tracks.iter().any(|t| {
            is_threat(
                t,
                pose.position(),
                reach,
                rt.cfg.horizon_s,
                rt.cfg.min_person_speed,
            )
        });
        let escape = if threat {
            let ctx = EscapeContext {
                pose: *pose,
                proposed: (proposed.v, proposed.w),
                previous: state.escape,
                map: &map,
                cfg: &rt.cfg,
                robot_radius: rt.robot_radius,
                top_speed: rt.top_speed,
            };
            choose_escape(&ctx, &people.tracks)
        } else {
            None
        };
        if threat {
            metrics.add(metrics::THREATS, 1.0);
        }
        if let Some((v, w)) = escape {
            requests.push_evasive(EVASION_RULE, v, w);
            metrics.add(metrics::TIME, clock.control_period);
            if !state.evading {
                metrics.add(metrics::MANOEUVRES, 1.0);
            }
        }
        *state = EvasionState {
            threat,
            evading: escape.is_some(),
            escape,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(p: (f64, f64), v: (f64, f64)) -> Track {
        Track {
            position: Vec2::new(p.0, p.1),
            velocity: Vec2::new(v.0, v.1),
            seen: 2,
        }
    }

    #[test]
    fn a_person_walking_at_the_robot_is_a_threat_one_walking_past_or_away_is_not() {
        let robot = Vec2::new(0.0, 0.0);
        let reach = 0.26 + 0.25 + 0.2;
        assert!(is_threat(
            &track((2.0, 0.0), (-1.0, 0.0)),
            robot,
            reach,
            2.0,
            0.2
        ));
        // Passes 1.5 m to the side.
        assert!(!is_threat(
            &track((2.0, 1.5), (-1.0, 0.0)),
            robot,
            reach,
            2.0,
            0.2
        ));
        // Walks away, or too slowly, or arrives after the horizon.
        assert!(!is_threat(
            &track((2.0, 0.0), (1.0, 0.0)),
            robot,
            reach,
            2.0,
            0.2
        ));
        assert!(!is_threat(
            &track((2.0, 0.0), (-0.1, 0.0)),
            robot,
            reach,
            2.0,
            0.2
        ));
        assert!(!is_threat(
            &track((5.0, 0.0), (-1.0, 0.0)),
            robot,
            reach,
            2.0,
            0.2
        ));
        // Seen once: no velocity yet.
        let mut once = track((2.0, 0.0), (-1.0, 0.0));
        once.seen = 1;
        assert!(!is_threat(&once, robot, reach, 2.0, 0.2));
    }

    /// A person walking at the robot, which drives at them in an open 20 x 20 m hall:
    /// the most distance is had by backing away; with `enough_clearance_m` the rule
    /// takes the smallest change to the forward command that keeps that much, an arc past the
    /// person, and leaves the command alone when it already keeps that much.
    #[test]
    fn with_enough_clearance_the_rule_steps_aside_instead_of_backing_away() {
        let hall = shopfloor_core::scenario::Scenario::from_ron_str(
            r#"(name: "hall", floor: (size: (20.0, 20.0)),
                gates: [(name: "g", posts: ((18.0, 9.0), (18.0, 11.0)), colour: (0.1, 0.8, 0.2))],
                robot: (start: Pose(position: (10.0, 10.0), heading_deg: 0.0)))"#,
            "<hall>",
        )
        .unwrap();
        let map = FloorMap::from_scenario(&hall);
        let pose = Pose2 {
            x: 10.0,
            y: 10.0,
            theta: 0.0,
        };
        // 3 m ahead, 0.5 m to the left, walking at 1 m/s.
        let walker = [track((13.0, 10.5), (-1.0, 0.0))];
        let most = EvasionConfig {
            escape_speed: 0.75,
            ..EvasionConfig::default()
        };
        let enough = EvasionConfig {
            enough_clearance_m: Some(0.3),
            ..most.clone()
        };
        let ctx = |cfg| EscapeContext {
            pose,
            proposed: (0.5, 0.0),
            previous: None,
            map: &map,
            cfg,
            robot_radius: 0.26,
            top_speed: 0.5,
        };
        let (v, w) = choose_escape(&ctx(&most), &walker).expect("an escape");
        assert!(v < 0.0, "backs away: {v}, {w}");
        let (v, w) = choose_escape(&ctx(&enough), &walker).expect("an escape");
        assert!(
            v > 0.0 && w < 0.0,
            "arcs forward to the right, past the person: {v}, {w}"
        );
        let kept = rollout(pose, (v, w), &walker, &map, &enough, 0.26).unwrap();
        assert!(kept >= 0.3, "keeps enough: {kept}");
        // Walking past 1.5 m to the side: the forward command keeps enough, nothing changes.
        let past = [track((12.0, 11.5), (-1.0, 0.0))];
        assert_eq!(choose_escape(&ctx(&enough), &past), None);
    }
}
