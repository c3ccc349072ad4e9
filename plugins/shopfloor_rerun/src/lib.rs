//! # shopfloor_rerun
//!
//! rerun recordings of shopfloor episodes: a `RerunRecorder` is a core
//! [`StepObserver`](shopfloor_core::episode::StepObserver), called after reset and after every
//! step, that logs to an `.rrd` file (`RerunRecorder::save`) or a live viewer
//! (`RerunRecorder::spawn`, when one is installed):
//!
//! | entity | what | when |
//! |---|---|---|
//! | `world` | view coordinates (right-handed, z up) | static |
//! | `world/floor` | the floor rectangle in its colour | static |
//! | `world/walls` | walls as boxes | static |
//! | `world/obstacles` | box obstacles (named); `world/obstacles/round` the cylinders | static |
//! | `world/gates/<k>` | gate `k`'s two posts in the gate's colour, labelled with its name | static |
//! | `world/robot` | the robot's position (and `world/robot/heading`, an arrow) | every step |
//! | `world/robot/trajectory` | the path so far | every 5 steps and the last |
//! | `world/people` | the people on the floor as cylinders | every step, when the scenario has people |
//! | `camera/rgb`, `camera/depth` | the camera's RGB and depth images | every step, when the robot has a camera |
//! | `metrics/reward` | the step's reward | every step |
//! | `metrics/episode_reward` | the sum so far | every step |
//! | `safety/intervention` | 1 while the arbiter overrides the policy, else 0 | every step |
//! | `safety/probability` | the person detector's probability | every step, when the safety plugin reports one |
//!
//! Timelines: `step` (control steps) and `sim_time` (simulated seconds). Recording never
//! changes the episode: the recorder only reads the world.
//!
//! ```no_run
//! # #[cfg(feature = "sdk")]
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use shopfloor_core::prelude::*;
//! use shopfloor_core::episode::run_episode;
//! let mut env = PluginSet::new().with(TruthObservationPlugin).build(Scenario::bundled("factory")?)?;
//! let mut recorder = shopfloor_rerun::RerunRecorder::save("episode.rrd".as_ref(), "shopfloor")?;
//! run_episode(&mut env, &mut ScriptedPolicy::default(), 0, 0, false, &mut recorder)?;
//! recorder.finish()?;
//! # Ok(())
//! # }
//! # #[cfg(not(feature = "sdk"))]
//! # fn main() {}
//! ```
//!
//! Everything here is behind the crate's `sdk` feature (on through the root crate's `rerun`
//! feature), so a plain `cargo test --workspace` does not build rerun's ~370 crates.
#![cfg(feature = "sdk")]

use std::path::Path;

use rerun::{
    Arrows3D, Boxes3D, Color, Cylinders3D, LineStrips3D, Points3D, RecordingStream, Scalars,
    ViewCoordinates,
};
use shopfloor_core::Env;
use shopfloor_core::components::{DriveCommand, Person, Pose2, Robot, SimClock};
use shopfloor_core::episode::StepObserver;
use shopfloor_core::external::bevy_ecs::prelude::With;
use shopfloor_core::floor_map::{FloorMap, SolidKind};
use shopfloor_core::geometry::Footprint;
use shopfloor_core::scenario::Rgb;

mod camera;

/// Entity paths the recorder writes (see the crate docs for what each holds).
pub mod paths {
    /// The world's view coordinates.
    pub const WORLD: &str = "world";
    /// The floor rectangle.
    pub const FLOOR: &str = "world/floor";
    /// Walls.
    pub const WALLS: &str = "world/walls";
    /// Box obstacles.
    pub const OBSTACLES: &str = "world/obstacles";
    /// Round obstacles.
    pub const ROUND_OBSTACLES: &str = "world/obstacles/round";
    /// Gate `k`: `world/gates/<k>`.
    pub const GATES: &str = "world/gates";
    /// The robot's position.
    pub const ROBOT: &str = "world/robot";
    /// The robot's heading.
    pub const HEADING: &str = "world/robot/heading";
    /// The robot's path so far.
    pub const TRAJECTORY: &str = "world/robot/trajectory";
    /// People.
    pub const PEOPLE: &str = "world/people";
    /// Camera RGB.
    pub const CAMERA_RGB: &str = "camera/rgb";
    /// Camera depth.
    pub const CAMERA_DEPTH: &str = "camera/depth";
    /// Step reward.
    pub const REWARD: &str = "metrics/reward";
    /// Episode reward so far.
    pub const EPISODE_REWARD: &str = "metrics/episode_reward";
    /// Arbiter interventions.
    pub const INTERVENTION: &str = "safety/intervention";
    /// Detector probability.
    pub const PROBABILITY: &str = "safety/probability";
}

/// Log the trajectory strip every this many steps (and at the episode's end).
const TRAJECTORY_EVERY: u32 = 5;

/// A cause from the rerun SDK.
type Cause = Box<dyn std::error::Error + Send + Sync>;

/// Why a recording could not be made or finished.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The `.rrd` file could not be created.
    #[error("creating the recording {path}: {source}")]
    Create {
        /// The file.
        path: String,
        /// The SDK's error.
        source: Cause,
    },
    /// No viewer could be started.
    #[error(
        "starting a rerun viewer (install one with `pip install rerun-sdk==0.36.3` or `cargo binstall rerun-cli@0.36.3`, or write a file with --record): {0}"
    )]
    Spawn(#[source] Cause),
    /// A logging call failed (the first one that did).
    #[error("logging {what}: {source}")]
    Log {
        /// What was being logged.
        what: String,
        /// The SDK's error.
        source: Cause,
    },
    /// Flushing the recording to its sink failed.
    #[error("flushing the recording: {0}")]
    Flush(#[source] Cause),
}

/// One logging call's result and what it logged (named in the error).
type Logged = (Result<(), rerun::RecordingStreamError>, &'static str);

fn colour(c: Rgb) -> Color {
    let [r, g, b] = c.to_u8();
    Color::from_rgb(r, g, b)
}

/// Logs episodes to rerun; see the crate docs for the entities.
pub struct RerunRecorder {
    rec: RecordingStream,
    map_logged: bool,
    trajectory: Vec<[f32; 3]>,
    error: Option<RecordingError>,
}

impl RerunRecorder {
    /// Records into an `.rrd` file (no viewer, no network).
    pub fn save(path: &Path, application: &'static str) -> Result<Self, RecordingError> {
        let rec = rerun::RecordingStreamBuilder::new(application)
            .save(path)
            .map_err(|e| RecordingError::Create {
                path: path.display().to_string(),
                source: Box::new(e),
            })?;
        Ok(Self::from_stream(rec))
    }

    /// Spawns a rerun viewer (the `rerun` executable must be on the PATH) and streams to it.
    pub fn spawn(application: &'static str) -> Result<Self, RecordingError> {
        let rec = rerun::RecordingStreamBuilder::new(application)
            .spawn()
            .map_err(|e| RecordingError::Spawn(Box::new(e)))?;
        Ok(Self::from_stream(rec))
    }

    /// Records into an existing stream.
    pub fn from_stream(rec: RecordingStream) -> Self {
        Self {
            rec,
            map_logged: false,
            trajectory: Vec::new(),
            error: None,
        }
    }

    /// Flushes everything to the sink; returns the first logging error, if any happened.
    pub fn finish(self) -> Result<(), RecordingError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        self.rec
            .flush_blocking()
            .map_err(|e| RecordingError::Flush(Box::new(e)))?;
        Ok(())
    }

    fn keep(&mut self, r: Result<(), rerun::RecordingStreamError>, what: &str) {
        if let Err(e) = r
            && self.error.is_none()
        {
            self.error = Some(RecordingError::Log {
                what: what.to_string(),
                source: Box::new(e),
            });
        }
    }

    fn log_map(&mut self, map: &FloorMap, env: &Env) {
        let rec = &self.rec;
        let mut results = vec![(
            rec.log_static(paths::WORLD, &ViewCoordinates::RIGHT_HAND_Z_UP()),
            "world",
        )];
        let (w, d) = (map.size.x as f32, map.size.y as f32);
        let c = map.centre();
        results.push((
            rec.log_static(
                paths::FLOOR,
                &Boxes3D::from_centers_and_half_sizes(
                    [(c.x as f32, c.y as f32, -0.01)],
                    [(w / 2.0, d / 2.0, 0.01)],
                )
                .with_colors([colour(map.floor_colour)])
                .with_fill_mode(rerun::FillMode::Solid),
            ),
            "the floor",
        ));
        let names: Vec<String> = env
            .scenario()
            .obstacles
            .iter()
            .map(|o| o.name.clone())
            .collect();
        let mut walls = Prisms::default();
        let mut boxes = Prisms::default();
        let mut round = Prisms::default();
        for s in &map.solids {
            match s.kind {
                SolidKind::Wall(_) | SolidKind::Map(_) => {
                    walls.push(&s.footprint, s.height, s.colour, String::new())
                }
                SolidKind::Obstacle(i) => {
                    let label = names.get(i).cloned().unwrap_or_default();
                    match s.footprint {
                        Footprint::Rect { .. } => {
                            boxes.push(&s.footprint, s.height, s.colour, label)
                        }
                        Footprint::Circle { .. } => {
                            round.push(&s.footprint, s.height, s.colour, label)
                        }
                    }
                }
                _ => {}
            }
        }
        results.push((walls.log_boxes(rec, paths::WALLS), "walls"));
        results.push((boxes.log_boxes(rec, paths::OBSTACLES), "obstacles"));
        results.push((
            round.log_cylinders(rec, paths::ROUND_OBSTACLES),
            "round obstacles",
        ));
        for (k, gate) in env.scenario().gates.iter().enumerate() {
            let mut posts = Prisms::default();
            for s in &map.solids {
                if matches!(s.kind, SolidKind::Post { gate: g, .. } if g == k) {
                    let label = if gate.name.is_empty() {
                        format!("gate {}", k + 1)
                    } else {
                        gate.name.clone()
                    };
                    posts.push(&s.footprint, s.height, s.colour, label);
                }
            }
            results.push((
                posts.log_cylinders(rec, &format!("{}/{k}", paths::GATES)),
                "gates",
            ));
        }
        for (r, what) in results {
            self.keep(r, what);
        }
        self.map_logged = true;
    }

    /// Adds the robot's position to its path (a new path from step 0) and logs the robot, its
    /// heading and, every [`TRAJECTORY_EVERY`] steps and at the episode's end, the path.
    fn log_robot(&mut self, env: &Env, step: u32) -> Vec<Logged> {
        if step == 0 {
            self.trajectory.clear();
        }
        let scenario = env.scenario();
        let truth = env.truth();
        let z = (scenario.robot.height * 0.5) as f32;
        let p = [truth.pose.x as f32, truth.pose.y as f32, z];
        self.trajectory.push(p);
        let rec = &self.rec;
        let mut results = Vec::new();
        results.push((
            rec.log(
                paths::ROBOT,
                &Points3D::new([p])
                    .with_radii([scenario.robot.footprint_radius as f32])
                    .with_colors([colour(scenario.robot.colour)]),
            ),
            "the robot",
        ));
        let (s, c) = truth.pose.theta.sin_cos();
        results.push((
            rec.log(
                paths::HEADING,
                &Arrows3D::from_vectors([[0.6 * c as f32, 0.6 * s as f32, 0.0]])
                    .with_origins([p])
                    .with_colors([colour(scenario.robot.colour)]),
            ),
            "the heading",
        ));
        if step.is_multiple_of(TRAJECTORY_EVERY) || env.is_done() {
            results.push((
                rec.log(
                    paths::TRAJECTORY,
                    &LineStrips3D::new([self.trajectory.clone()])
                        .with_colors([colour(scenario.robot.colour)]),
                ),
                "the trajectory",
            ));
        }
        results
    }
}

/// Vertical prisms gathered for one entity.
#[derive(Default)]
struct Prisms {
    centers: Vec<[f32; 3]>,
    half_sizes: Vec<[f32; 3]>,
    radii: Vec<f32>,
    angles: Vec<f32>,
    colours: Vec<Color>,
    labels: Vec<String>,
}

impl Prisms {
    fn push(&mut self, f: &Footprint, height: f64, c: Rgb, label: String) {
        let h = height as f32;
        match *f {
            Footprint::Rect { center, half, yaw } => {
                self.centers
                    .push([center.x as f32, center.y as f32, h / 2.0]);
                self.half_sizes
                    .push([half.x as f32, half.y as f32, h / 2.0]);
                self.angles.push(yaw as f32);
            }
            Footprint::Circle { center, radius } => {
                self.centers
                    .push([center.x as f32, center.y as f32, h / 2.0]);
                self.half_sizes.push([0.0, 0.0, h / 2.0]);
                self.radii.push(radius as f32);
            }
        }
        self.colours.push(colour(c));
        self.labels.push(label);
    }

    fn log_boxes(
        &self,
        rec: &RecordingStream,
        path: &str,
    ) -> Result<(), rerun::RecordingStreamError> {
        if self.centers.is_empty() {
            return Ok(());
        }
        let mut b =
            Boxes3D::from_centers_and_half_sizes(self.centers.clone(), self.half_sizes.clone())
                .with_rotation_axis_angles(self.angles.iter().map(|&a| {
                    rerun::RotationAxisAngle::new([0.0, 0.0, 1.0], rerun::Angle::from_radians(a))
                }))
                .with_colors(self.colours.clone())
                .with_fill_mode(rerun::FillMode::Solid);
        if self.labels.iter().any(|l| !l.is_empty()) {
            b = b.with_labels(self.labels.clone());
        }
        rec.log_static(path, &b)
    }

    fn log_cylinders(
        &self,
        rec: &RecordingStream,
        path: &str,
    ) -> Result<(), rerun::RecordingStreamError> {
        if self.centers.is_empty() {
            return Ok(());
        }
        let mut c = Cylinders3D::from_lengths_and_radii(
            self.half_sizes.iter().map(|h| h[2] * 2.0),
            self.radii.clone(),
        )
        .with_centers(self.centers.clone())
        .with_colors(self.colours.clone())
        .with_fill_mode(rerun::FillMode::Solid);
        if self.labels.iter().any(|l| !l.is_empty()) {
            c = c.with_labels(self.labels.clone());
        }
        rec.log_static(path, &c)
    }
}

/// Logs the people on the floor as cylinders, in index order; `None` when the world has no
/// people components or the scenario no people.
fn log_people(rec: &RecordingStream, env: &Env) -> Option<Logged> {
    let world = env.world();
    let scenario = env.scenario();
    let mut q = world.try_query::<(&Person, &Pose2)>()?;
    let mut people: Vec<(usize, Pose2, Person)> = q
        .iter(world)
        .map(|(who, pose)| (who.index, *pose, *who))
        .collect();
    // An empty batch too, when the floor has emptied (people of `people.flows` left),
    // so the viewer does not keep showing the last ones.
    if scenario.people.total() > 0 {
        people.sort_by_key(|(i, _, _)| *i);
        let people_colour = colour(scenario.people.colour);
        Some((
            rec.log(
                paths::PEOPLE,
                &Cylinders3D::from_lengths_and_radii(
                    people.iter().map(|(_, _, w)| w.height as f32),
                    people.iter().map(|(_, _, w)| w.radius as f32),
                )
                .with_centers(
                    people
                        .iter()
                        .map(|(_, p, w)| [p.x as f32, p.y as f32, (w.height * 0.5) as f32]),
                )
                .with_colors(people.iter().map(|_| people_colour))
                .with_fill_mode(rerun::FillMode::Solid),
            ),
            "people",
        ))
    } else {
        None
    }
}

/// Logs the step's reward (from step 1 on), the episode's reward so far and, when the robot
/// has a drive command, whether the arbiter overrides the policy.
fn log_scalars(rec: &RecordingStream, env: &Env, step: u32, reward: f64) -> Vec<Logged> {
    let world = env.world();
    let mut results = Vec::new();
    if step > 0 {
        results.push((
            rec.log(paths::REWARD, &Scalars::single(reward)),
            "the reward",
        ));
    }
    results.push((
        rec.log(
            paths::EPISODE_REWARD,
            &Scalars::single(env.info().episode_reward),
        ),
        "the episode reward",
    ));
    if let Some(mut q) = world.try_query_filtered::<&DriveCommand, With<Robot>>()
        && let Some(cmd) = q.iter(world).next()
    {
        results.push((
            rec.log(
                paths::INTERVENTION,
                &Scalars::single(f64::from(u8::from(cmd.overridden))),
            ),
            "interventions",
        ));
    }
    results
}

impl StepObserver for RerunRecorder {
    fn observe(&mut self, env: &Env, reward: f64) {
        if !self.map_logged {
            let map = env.floor_map().clone();
            self.log_map(&map, env);
        }
        let clock = *env.world().resource::<SimClock>();
        self.rec.set_time_sequence("step", i64::from(clock.step));
        self.rec.set_duration_secs("sim_time", clock.time);
        let mut results = self.log_robot(env, clock.step);
        let rec = &self.rec;
        results.extend(log_people(rec, env));
        results.extend(log_scalars(rec, env, clock.step, reward));
        results.extend(camera::log(rec, env));
        for (r, what) in results {
            self.keep(r, what);
        }
    }
}
