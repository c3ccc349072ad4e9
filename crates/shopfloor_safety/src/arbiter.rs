//! The safety arbiter: after the policy has proposed a command (`SimSystems::Decide`), it asks
//! the scenario's detector for the probability that a person is near in the current camera
//! frame (the one the policy saw; `SafetySystems::Detect`) and, while braking, requests a stop
//! (a `SafetyRequest` of `(0, 0)` named `brake`, `SafetySystems::Decide`; `(0, w)` with the
//! policy's turn rate `w` under `safety.turn_while_braking`). The core combines it
//! with any other rule's request, the most restrictive winning (a stop always wins), into the
//! robot's `CommandOverride`, applied in `SimSystems::Actuate`.
//!
//! **Brake and release.** Not braking, it starts to brake when the probability is above
//! `safety.threshold` (default 0.5); braking, it releases when the probability falls below
//! `safety.release_threshold` (default: the threshold itself, no hysteresis). A release
//! threshold below the brake threshold keeps the robot stopped until the detector is clearly
//! sure the person has gone, so a probability that hovers around the threshold does not make
//! the robot lurch. With `safety.confirm_frames: k` (default 1) it brakes only once the
//! probability has been above the threshold in `k` consecutive frames (a NaN brakes at once).
//!
//! **Metrics** (per episode, in `EpisodeMetrics`; only when `safety.mode` is not `Off`):
//!
//! | metric | unit | meaning |
//! |---|---|---|
//! | `safety.interventions` | count | brake onsets |
//! | `safety.false_brakes` | count | brake onsets while the oracle says no person is near |
//! | `safety.braking_time_s` | s | control periods spent braking |
//! | `safety.probability_max` | 1 | the largest probability of the episode |
//! | `safety.range_vetoes` | count | frames the range check kept from braking (with `safety.range_check`) |
//! | `safety.lidar_vetoes` | count | frames the lidar check kept from braking (with `safety.lidar_check`) |
//!
//! **Checks before braking.** With `safety.range_check`, the brake needs what the detector
//! looked at ([`crate::localise`]) to lie within `near_distance` by the depth image; with
//! `safety.lidar_check`, it needs a lidar track ([`crate::lidar_check`]) within
//! `near_distance + margin_m` in the camera's view. Either vetoes the frame (probability 0)
//! while braking too, so the brake releases once what it braked for has gone.
//!
//! The current probability and state are on the robot in [`SafetyState`] (what a recorder logs
//! as `safety/probability`). A detector that fails on a frame (it cannot once the build checks
//! passed) is treated as probability 1: the arbiter fails safe.

use bevy_ecs::prelude::*;
use shopfloor_core::components::{
    EpisodeMetrics, Pose2, ProposedCommand, Robot, SafetyRequests, SimClock,
};
use shopfloor_core::perception::PerceivedPeople;
use shopfloor_core::scenario::{SafetyConfig, SafetyMode};
use shopfloor_core::schedule::{Plugin, ResetSystems, SafetySystems, SimBuilder};
use shopfloor_sensors::camera::RgbdCamera;
use shopfloor_sensors::{CameraFrame, LidarScan};

use crate::detector::{CnnDetector, Detector, OracleDetector, nearest_person_depth};
use crate::lidar_check::{RobotWay, nearest_track_depth};
use crate::localise::locate;

/// Metric names.
pub mod metrics {
    /// Brake onsets.
    pub const INTERVENTIONS: &str = "safety.interventions";
    /// Brake onsets without a person near (by the oracle).
    pub const FALSE_BRAKES: &str = "safety.false_brakes";
    /// Seconds spent braking.
    pub const BRAKING_TIME: &str = "safety.braking_time_s";
    /// Largest probability of the episode.
    pub const PROBABILITY_MAX: &str = "safety.probability_max";
    /// Frames the range check kept from braking (`safety.range_check`).
    pub const RANGE_VETOES: &str = "safety.range_vetoes";
    /// Frames the lidar check kept from braking (`safety.lidar_check`).
    pub const LIDAR_VETOES: &str = "safety.lidar_vetoes";
}

/// The brake/release state machine, apart from the ECS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arbiter {
    /// Brake above this probability.
    pub threshold: f32,
    /// Release below this probability (at most `threshold`).
    pub release_threshold: f32,
    /// Consecutive frames above `threshold` before braking (at least 1).
    pub confirm_frames: u32,
    braking: bool,
    above: u32,
}

/// What one update of the [`Arbiter`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decision {
    /// Brake this tick.
    pub brake: bool,
    /// Braking started this tick (an intervention).
    pub onset: bool,
}

impl Arbiter {
    /// An arbiter with the scenario's thresholds, not braking.
    pub fn new(cfg: &SafetyConfig) -> Self {
        Self {
            threshold: cfg.threshold,
            release_threshold: cfg.release_threshold.unwrap_or(cfg.threshold),
            confirm_frames: cfg.confirm_frames.max(1),
            braking: false,
            above: 0,
        }
    }

    /// Whether it is braking.
    pub fn braking(&self) -> bool {
        self.braking
    }

    /// Forgets the last episode.
    pub fn reset(&mut self) {
        self.braking = false;
        self.above = 0;
    }

    /// Whether `probability` would brake (or keep braking) this tick, confirmation aside.
    pub fn could_brake(&self, probability: f32) -> bool {
        if self.braking {
            probability >= self.release_threshold
        } else {
            probability > self.threshold
        }
    }

    /// Decides from this tick's probability.
    pub fn update(&mut self, probability: f32) -> Decision {
        let was = self.braking;
        self.above = if probability > self.threshold {
            self.above.saturating_add(1)
        } else {
            0
        };
        self.braking = if was {
            probability >= self.release_threshold || probability.is_nan()
        } else {
            self.above >= self.confirm_frames || probability.is_nan()
        };
        Decision {
            brake: self.braking,
            onset: self.braking && !was,
        }
    }
}

/// The arbiter's state on the robot, for recorders and tests.
#[derive(Component, Debug, Clone, Copy, PartialEq, Default)]
pub struct SafetyState {
    /// The detector's probability this tick.
    pub probability: f32,
    /// Whether the arbiter brakes this tick.
    pub braking: bool,
    /// Whether the oracle sees a person near this tick.
    pub person_near: bool,
    /// The depth of what the detector looked at, when the range check ran this tick.
    pub depth: Option<f64>,
    /// The depth of the nearest person pixel in view (ground truth, for metrics and logs).
    pub nearest_person: Option<f32>,
    /// The pixel label of what the detector looked at, when the range check ran this tick.
    pub looked_at: Option<u8>,
    /// The depth of the nearest lidar track in view, when the lidar check ran this tick.
    pub track_depth: Option<f64>,
}

/// The detector and arbiter of a world.
#[derive(Resource)]
pub struct SafetyRuntime {
    detector: Box<dyn Detector>,
    arbiter: Arbiter,
    near_distance: f64,
    range_check: bool,
    /// `safety.lidar_check`'s reach: near distance plus margin.
    lidar_reach: Option<f64>,
    /// `safety.lidar_check.way_horizon_s` and the footprint radius plus the way's clearance.
    way: Option<(f64, f64)>,
    /// `safety.turn_while_braking`.
    turn_while_braking: bool,
    failed: bool,
    untracked: bool,
}

impl SafetyRuntime {
    /// The detector's name.
    pub fn detector_name(&self) -> String {
        self.detector.name()
    }
}

/// Adds the safety arbiter as the scenario's `safety` section configures it (nothing for
/// `Off`). Needs the camera: add it after `shopfloor_sensors::SensorsPlugin`.
#[derive(Debug, Clone, Copy, Default)]
pub struct SafetyPlugin;

impl Plugin for SafetyPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        let cfg = &s.safety;
        let detector: Box<dyn Detector> = match &cfg.mode {
            SafetyMode::Off => return,
            SafetyMode::Oracle => Box::new(OracleDetector {
                near_distance: cfg.near_distance,
            }),
            SafetyMode::Detector(path) => {
                let cam = &s.sensors.camera;
                match CnnDetector::load(std::path::Path::new(path))
                    .and_then(|d| d.check_frame_size(cam.width, cam.height).map(|()| d))
                {
                    Ok(d) => Box::new(d),
                    Err(e) => {
                        sim.fail(format!("safety.mode: {e}"));
                        return;
                    }
                }
            }
        };
        if !s.sensors.camera.enabled {
            sim.fail(
                "safety.mode: the safety arbiter reads the camera, but sensors.camera.enabled \
                 is false",
            );
            return;
        }
        let world = sim.world_mut();
        let robot = world
            .query_filtered::<Entity, (With<Robot>, With<CameraFrame>)>()
            .iter(world)
            .next();
        let Some(robot) = robot else {
            sim.fail(
                "safety.mode: the robot has no camera frame; add shopfloor_sensors::SensorsPlugin \
                 before SafetyPlugin",
            );
            return;
        };
        if cfg.lidar_check.is_some() && world.get::<LidarScan>(robot).is_none() {
            sim.fail(
                "safety.lidar_check: the robot has no lidar; set sensors.lidar and add \
                 shopfloor_sensors::SensorsPlugin before SafetyPlugin",
            );
            return;
        }
        for name in [
            metrics::INTERVENTIONS,
            metrics::FALSE_BRAKES,
            metrics::BRAKING_TIME,
            metrics::PROBABILITY_MAX,
        ] {
            sim.declare_metric(name);
        }
        if cfg.range_check {
            sim.declare_metric(metrics::RANGE_VETOES);
        }
        if cfg.lidar_check.is_some() {
            sim.declare_metric(metrics::LIDAR_VETOES);
        }
        let world = sim.world_mut();
        world.entity_mut(robot).insert(SafetyState::default());
        sim.insert_resource(SafetyRuntime {
            detector,
            arbiter: Arbiter::new(cfg),
            near_distance: cfg.near_distance,
            range_check: cfg.range_check,
            turn_while_braking: cfg.turn_while_braking,
            lidar_reach: cfg
                .lidar_check
                .as_ref()
                .map(|c| cfg.near_distance + c.margin_m),
            way: cfg.lidar_check.as_ref().and_then(|c| {
                c.way_horizon_s
                    .map(|h| (h, s.robot.footprint_radius + c.way_clearance_m))
            }),
            failed: false,
            untracked: false,
        })
        .add_reset_systems(ResetSystems::Init, reset_safety)
        .add_safety_systems(SafetySystems::Detect, detect)
        .add_safety_systems(SafetySystems::Decide, brake);
    }
}

/// `ResetSystems::Init`: the arbiter starts released (its metrics are declared, so they start
/// at 0 without a reset).
fn reset_safety(mut rt: ResMut<SafetyRuntime>, mut q: Query<&mut SafetyState, With<Robot>>) {
    rt.arbiter.reset();
    for mut s in &mut q {
        *s = SafetyState::default();
    }
}

fn bump(metrics: &mut EpisodeMetrics, name: &str, by: f64) {
    match metrics.values.get_mut(name) {
        Some(v) => *v += by,
        None => metrics.set(name, by),
    }
}

/// The name of the arbiter's requests in [`SafetyRequests`].
pub const BRAKE_RULE: &str = "brake";

/// What the detector and the checks read on the robot.
type DetectInputs<'a> = (
    &'a CameraFrame,
    &'a RgbdCamera,
    &'a Pose2,
    &'a ProposedCommand,
    Option<&'a PerceivedPeople>,
    &'a mut SafetyState,
);

/// `SafetySystems::Detect`: the detector's probability and the oracle's answer for this frame.
fn detect(
    mut rt: ResMut<SafetyRuntime>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut q: Query<DetectInputs, With<Robot>>,
) {
    for (frame, camera, pose, proposed, people, mut state) in &mut q {
        let mut p = match rt.detector.probability(frame) {
            Ok(p) => p,
            Err(e) => {
                if !rt.failed {
                    tracing::error!("the person detector failed ({e}); braking");
                    rt.failed = true;
                }
                1.0
            }
        };
        state.depth = None;
        state.looked_at = None;
        if rt.range_check && rt.arbiter.could_brake(p) {
            let near = rt.near_distance;
            if let Ok(Some(e)) = locate(rt.detector.as_mut(), &camera.0, frame) {
                state.depth = Some(e.depth);
                state.looked_at = label_at_depth(frame, e.column, e.depth);
                if e.depth > near {
                    // Whatever the detector says, what it looked at is not near.
                    p = 0.0;
                    bump(&mut metrics, metrics::RANGE_VETOES, 1.0);
                }
            }
        }
        state.track_depth = None;
        if let Some(reach) = rt.lidar_reach
            && rt.arbiter.could_brake(p)
        {
            match people {
                Some(people) => {
                    let way = rt.way.map(|(horizon_s, reach)| RobotWay {
                        command: (proposed.v, proposed.w),
                        horizon_s,
                        reach_m: reach + people.person_radius,
                    });
                    state.track_depth = nearest_track_depth(&camera.0, *pose, people, way.as_ref());
                    if state.track_depth.is_none_or(|d| d > reach) {
                        // Nothing the map does not explain stands near in view.
                        p = 0.0;
                        bump(&mut metrics, metrics::LIDAR_VETOES, 1.0);
                    }
                }
                None if !rt.untracked => {
                    tracing::error!(
                        "safety.lidar_check: nobody tracks the people the lidar sees (add \
                         shopfloor_safety::PeopleTrackingPlugin); braking on the camera alone"
                    );
                    rt.untracked = true;
                }
                None => {}
            }
        }
        state.probability = p;
        state.nearest_person = nearest_person_depth(frame);
        state.person_near = state
            .nearest_person
            .is_some_and(|d| f64::from(d) <= rt.near_distance);
    }
}

/// The label of the pixel in `column` whose depth is nearest to `depth` (what the estimate
/// names), for logs.
fn label_at_depth(frame: &CameraFrame, column: usize, depth: f64) -> Option<u8> {
    let w = frame.width as usize;
    (0..frame.height as usize)
        .map(|row| row * w + column)
        .filter(|&i| i < frame.depth.len())
        .min_by(|&a, &b| {
            let da = (f64::from(frame.depth[a]) - depth).abs();
            let db = (f64::from(frame.depth[b]) - depth).abs();
            da.total_cmp(&db)
        })
        .map(|i| frame.label[i])
}

/// `SafetySystems::Decide`: the brake decision, its request and the metrics.
fn brake(
    mut rt: ResMut<SafetyRuntime>,
    clock: Res<SimClock>,
    mut metrics: ResMut<EpisodeMetrics>,
    mut q: Query<(&mut SafetyRequests, &mut SafetyState, &ProposedCommand), With<Robot>>,
) {
    for (mut requests, mut state, proposed) in &mut q {
        let p = state.probability;
        let d = rt.arbiter.update(p);
        if d.brake {
            let w = if rt.turn_while_braking {
                proposed.w
            } else {
                0.0
            };
            requests.push(BRAKE_RULE, 0.0, w);
            bump(&mut metrics, metrics::BRAKING_TIME, clock.control_period);
        }
        if d.onset {
            bump(&mut metrics, metrics::INTERVENTIONS, 1.0);
            if !state.person_near {
                bump(&mut metrics, metrics::FALSE_BRAKES, 1.0);
                tracing::debug!(
                    time_s = clock.time,
                    probability = p,
                    looked_at_depth = ?state.depth,
                    looked_at_label = ?state.looked_at,
                    nearest_person_depth = ?state.nearest_person,
                    track_depth = ?state.track_depth,
                    "false brake"
                );
            }
        }
        let pmax = metrics
            .values
            .get(metrics::PROBABILITY_MAX)
            .copied()
            .unwrap_or(0.0);
        if f64::from(p) > pmax {
            metrics.set(metrics::PROBABILITY_MAX, f64::from(p));
        }
        state.braking = d.brake;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(threshold: f32, release: Option<f32>) -> SafetyConfig {
        SafetyConfig {
            threshold,
            release_threshold: release,
            ..SafetyConfig::default()
        }
    }

    #[test]
    fn brakes_above_threshold_and_releases_below_it() {
        let mut a = Arbiter::new(&cfg(0.5, None));
        assert_eq!(
            a.update(0.4),
            Decision {
                brake: false,
                onset: false
            }
        );
        assert_eq!(
            a.update(0.6),
            Decision {
                brake: true,
                onset: true
            }
        );
        assert_eq!(
            a.update(0.9),
            Decision {
                brake: true,
                onset: false
            }
        );
        assert_eq!(
            a.update(0.5),
            Decision {
                brake: true,
                onset: false
            }
        );
        assert_eq!(
            a.update(0.49),
            Decision {
                brake: false,
                onset: false
            }
        );
        assert_eq!(
            a.update(0.51),
            Decision {
                brake: true,
                onset: true
            }
        );
    }

    #[test]
    fn confirmation_needs_consecutive_frames_above_the_threshold() {
        let mut c = cfg(0.5, None);
        c.confirm_frames = 3;
        let mut a = Arbiter::new(&c);
        assert!(
            !a.update(0.9).brake && !a.update(0.9).brake,
            "two frames are not enough"
        );
        assert!(!a.update(0.1).brake, "a frame below resets the count");
        assert!(!a.update(0.9).brake && !a.update(0.9).brake);
        let d = a.update(0.9);
        assert!(d.brake && d.onset, "the third consecutive frame brakes");
        assert!(!a.update(0.2).brake, "releases below the threshold at once");
        assert!(a.update(f32::NAN).brake, "a NaN brakes at once");
    }

    #[test]
    fn hysteresis_holds_the_brake_between_the_thresholds() {
        let mut a = Arbiter::new(&cfg(0.7, Some(0.3)));
        assert!(!a.update(0.6).brake, "below the brake threshold");
        assert!(a.update(0.8).onset);
        assert!(a.update(0.5).brake, "between the thresholds: keeps braking");
        assert!(a.update(0.31).brake);
        assert!(!a.update(0.29).brake, "below the release threshold");
        assert!(
            !a.update(0.6).brake,
            "between the thresholds: stays released"
        );
        a.update(0.9);
        a.reset();
        assert!(!a.braking());
    }
}
