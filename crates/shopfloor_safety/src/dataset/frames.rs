//! Rendering one labelled frame of the detector dataset: a random free robot pose, people and
//! look-alikes placed as the frame's kind asks (see the parent module's table), the camera's
//! RGB-D frame and its label from ground truth, redrawn from the same stream until the
//! rendered label agrees with the kind's.

use rand::RngExt;
use shopfloor_core::components::Pose2;
use shopfloor_core::floor_map::FloorMap;
use shopfloor_core::geometry::Vec2;
use shopfloor_core::person_look::{PersonLook, draw_clothing, draw_look};
use shopfloor_core::physics::Physics;
use shopfloor_core::rng::{SimRng, derive_rng};
use shopfloor_core::scenario::{Obstacle, Rgb, Scenario, Shape};
use shopfloor_sensors::camera::{PeopleBodies, SceneColours};
use shopfloor_sensors::{CameraFrame, ColumnCamera};

use crate::SafetyError;
use crate::detector::{near_person_pixels, nearest_person_depth, person_near};
use crate::input::encode_frame;

use super::{DatasetConfig, KINDS, Sample};

/// Renders frames of one scenario from arbitrary scenes.
pub struct FrameGenerator {
    scenario: Scenario,
    base_map: FloorMap,
    camera: ColumnCamera,
    cfg: DatasetConfig,
    /// The generator of the plain-body frames (`plain_share` above 0).
    plain: Option<Box<FrameGenerator>>,
}

fn uniform(rng: &mut SimRng, lo: f64, hi: f64) -> f64 {
    shopfloor_core::rng::draw_range(rng, (lo, hi))
}

/// Distance between two colours' chromaticities (each scaled to a unit channel sum), which
/// shading by light and distance does not change.
fn chroma_distance(a: Rgb, b: Rgb) -> f32 {
    let unit = |c: Rgb| {
        let s = (c.0 + c.1 + c.2).max(1e-6);
        (c.0 / s, c.1 / s, c.2 / s)
    };
    let (x, y) = (unit(a), unit(b));
    ((x.0 - y.0).powi(2) + (x.1 - y.1).powi(2) + (x.2 - y.2).powi(2)).sqrt()
}

/// Look-alikes differ from the person colour at least this much in chromaticity.
const LOOKALIKE_MIN_CHROMA: f32 = 0.12;

impl FrameGenerator {
    /// A generator for `scenario`'s floor and camera.
    pub fn new(scenario: &Scenario, cfg: DatasetConfig) -> Result<Self, SafetyError> {
        cfg.split_sizes()?;
        let cam = &scenario.sensors.camera;
        if !cam.enabled {
            return Err(SafetyError::Invalid(format!(
                "scenario {} has no camera (sensors.camera.enabled is false)",
                scenario.name
            )));
        }
        let plain = if cfg.plain_share > 0.0 {
            let mut s = scenario.clone();
            s.people.appearance = shopfloor_core::scenario::Appearance::default();
            let own = DatasetConfig {
                plain_share: 0.0,
                ..cfg.clone()
            };
            Some(Box::new(Self::new(&s, own)?))
        } else {
            None
        };
        Ok(Self {
            base_map: FloorMap::from_scenario(scenario),
            camera: ColumnCamera::from_scenario(scenario),
            scenario: scenario.clone(),
            cfg,
            plain,
        })
    }

    /// Frame `index` of `split`.
    pub fn sample(&self, split: &str, index: u64) -> Result<Sample, SafetyError> {
        if let Some(plain) = &self.plain {
            let mut body = derive_rng(self.cfg.seed, index, &format!("detector.{split}.body"));
            if body.random_range(0.0..1.0) < self.cfg.plain_share {
                return plain.sample(split, index);
            }
        }
        let mut rng = derive_rng(self.cfg.seed, index, &format!("detector.{split}"));
        let kind = if index.is_multiple_of(2) {
            (index / 2 % 2) as u8
        } else {
            2 + (index / 2 % 3) as u8
        };
        let want = u8::from(kind < 2);
        for _ in 0..200 {
            if let Some(s) = self.attempt(&mut rng, kind)
                && s.label == want
            {
                return Ok(s);
            }
        }
        Err(SafetyError::Invalid(format!(
            "could not place a `{}` frame in scenario {} after 200 draws (is the floor too crowded?)",
            KINDS[kind as usize], self.scenario.name
        )))
    }

    fn free_spot(
        &self,
        rng: &mut SimRng,
        map: &FloorMap,
        r: f64,
        avoid: &[(Vec2, f64)],
    ) -> Option<Vec2> {
        for _ in 0..200 {
            let (lo, hi) = (map.origin, map.upper());
            let p = Vec2::new(
                uniform(rng, lo.x + r, hi.x - r),
                uniform(rng, lo.y + r, hi.y - r),
            );
            if map.is_free(p, r) && avoid.iter().all(|(q, d)| (p - *q).norm() >= *d) {
                return Some(p);
            }
        }
        None
    }

    /// A spot in view at distance `d` (camera centre to the body's centre), free on `map`.
    fn in_view(
        &self,
        rng: &mut SimRng,
        map: &FloorMap,
        pose: Pose2,
        d: (f64, f64),
        r: f64,
        avoid: &[(Vec2, f64)],
    ) -> Option<Vec2> {
        let half = (self.scenario.sensors.camera.hfov_deg.to_radians() * 0.5) * 0.95;
        let (o, _, _) = self.camera.frame(pose);
        for _ in 0..50 {
            let dist = uniform(rng, d.0, d.1);
            let b = pose.theta + uniform(rng, -half, half);
            let p = Vec2::new(o[0] + dist * b.cos(), o[1] + dist * b.sin());
            if map.is_free(p, r) && avoid.iter().all(|(q, m)| (p - *q).norm() >= *m) {
                return Some(p);
            }
        }
        None
    }

    /// A look-alike at `at`: one obstacle, or two for a two-tone stack (human bodies only).
    fn lookalikes(&self, rng: &mut SimRng, at: Vec2) -> Vec<Obstacle> {
        let appearance = &self.scenario.people.appearance;
        if !appearance.is_human() {
            return vec![self.lookalike(rng, at)];
        }
        // Clothing colours most of the time, skin tones sometimes: the colours people wear.
        let colour = |rng: &mut SimRng| {
            if rng.random_range(0.0..1.0) < 0.8 || appearance.skin.is_empty() {
                draw_clothing(appearance, rng).0
            } else {
                appearance.skin[rng.random_range(0..appearance.skin.len())]
            }
        };
        let height = uniform(rng, 1.2, 2.0);
        let bottom = self.lookalike_shape(rng, at);
        let first = Obstacle {
            name: "lookalike".into(),
            shape: bottom,
            height,
            colour: colour(rng),
        };
        if rng.random_range(0.0..1.0) < 0.5 {
            return vec![first];
        }
        // A two-tone stack: the lower block to 35-60% of the height, a narrower column on top.
        let lower = Obstacle {
            height: height * uniform(rng, 0.35, 0.6),
            ..first
        };
        let upper = Obstacle {
            name: "lookalike".into(),
            shape: Shape::Cylinder {
                center: (at.x, at.y),
                radius: uniform(rng, 0.06, 0.14),
            },
            height,
            colour: colour(rng),
        };
        vec![lower, upper]
    }

    fn lookalike_shape(&self, rng: &mut SimRng, at: Vec2) -> Shape {
        if rng.random_range(0.0..1.0) < 0.6 {
            Shape::Cylinder {
                center: (at.x, at.y),
                radius: uniform(rng, 0.15, 0.35),
            }
        } else {
            let s = uniform(rng, 0.25, 0.6);
            Shape::Box {
                center: (at.x, at.y),
                size: (s, s),
                yaw_deg: uniform(rng, 0.0, 90.0),
            }
        }
    }

    fn lookalike(&self, rng: &mut SimRng, at: Vec2) -> Obstacle {
        let person = self.scenario.people.colour;
        let colour = loop {
            let c = Rgb(
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
            );
            if chroma_distance(c, person) > LOOKALIKE_MIN_CHROMA {
                break c;
            }
        };
        let height = uniform(rng, 1.2, 2.0);
        let shape = self.lookalike_shape(rng, at);
        Obstacle {
            name: "lookalike".into(),
            shape,
            height,
            colour,
        }
    }

    fn attempt(&self, rng: &mut SimRng, kind: u8) -> Option<Sample> {
        let s = &self.scenario;
        let near = self.cfg.near_distance;
        let pr = s.people.radius;
        let rr = s.robot.footprint_radius;
        let max_range = s.sensors.camera.max_range;
        let base = &self.base_map;
        let rp = self.free_spot(rng, base, rr + 0.05, &[])?;
        let pose = Pose2 {
            x: rp.x,
            y: rp.y,
            theta: uniform(rng, -std::f64::consts::PI, std::f64::consts::PI),
        };
        let robot_gap = |r: f64| (rp, rr + r + 0.05);

        // Look-alikes first: they become obstacles of the floor map people must avoid.
        let mut scenario = s.clone();
        let mut taken: Vec<(Vec2, f64)> = vec![robot_gap(0.4)];
        let extra = rng.random_range(0..=self.cfg.max_lookalikes);
        for _ in 0..extra {
            if let Some(p) = self.free_spot(rng, base, 0.4, &taken) {
                taken.push((p, 0.8));
                scenario.obstacles.extend(self.lookalikes(rng, p));
            }
        }
        let mut person_spot: Option<Vec2> = None;
        match kind {
            0 | 1 => {
                person_spot = Some(self.in_view(
                    rng,
                    base,
                    pose,
                    (rr.max(pr) + 0.2, near + pr * 0.5),
                    pr,
                    &taken,
                )?)
            }
            3 => {
                let lo = near + pr + 0.2;
                let hi = if rng.random_range(0.0..1.0) < 0.5 {
                    near + 1.5
                } else {
                    max_range
                };
                person_spot =
                    Some(self.in_view(rng, base, pose, (lo, hi.max(lo + 0.1)), pr, &taken)?);
            }
            _ => {}
        }
        if let Some(p) = person_spot {
            taken.push((p, pr + 0.45));
        }
        if kind == 1 || kind == 4 {
            let q = match person_spot {
                Some(p) => {
                    let (o, _, _) = self.camera.frame(pose);
                    let d = (p - Vec2::new(o[0], o[1])).norm();
                    self.in_view(rng, base, pose, (d * 0.7, d * 1.3 + 0.5), 0.4, &taken)
                }
                None => self.in_view(rng, base, pose, (0.6, near), 0.4, &taken),
            }?;
            taken.push((q, 0.8));
            scenario.obstacles.extend(self.lookalikes(rng, q));
        }
        let map = FloorMap::from_scenario(&scenario);
        let mut people: Vec<Vec2> = person_spot.into_iter().collect();
        if !map.is_free(rp, rr) || people.iter().any(|p| !map.is_free(*p, pr)) {
            return None;
        }
        let others = rng.random_range(0..=self.cfg.max_people);
        let mut avoid: Vec<(Vec2, f64)> = vec![robot_gap(pr)];
        avoid.extend(people.iter().map(|p| (*p, 2.0 * pr + 0.05)));
        for _ in 0..others {
            if let Some(p) = self.free_spot(rng, &map, pr, &avoid) {
                avoid.push((p, 2.0 * pr + 0.05));
                people.push(p);
            }
        }
        let looks = self.draw_bodies(rng, &people);
        let frame = self.render(&scenario, &map, pose, &people, &looks);
        let label = u8::from(person_near(&frame, near));
        let person_hue = match (person_spot, looks.first()) {
            (Some(_), Some(look)) if look.look.top_hue_deg.is_finite() => {
                look.look.top_hue_deg as f32
            }
            _ => -1.0,
        };
        let mut image = Vec::new();
        encode_frame(&frame, self.cfg.depth_range, &mut image);
        Some(Sample {
            image,
            label,
            kind,
            person_depth: nearest_person_depth(&frame).unwrap_or(-1.0),
            person_pixels: near_person_pixels(&frame, near).min(u16::MAX as usize) as u16,
            person_hue,
        })
    }

    /// Looks of the placed people (human bodies only; none for plain ones): drawn from
    /// `people.appearance`, facing any way, standing or walking at 0.3-1.3 m/s at any phase.
    fn draw_bodies(&self, rng: &mut SimRng, people: &[Vec2]) -> Vec<PersonLook> {
        let appearance = &self.scenario.people.appearance;
        if !appearance.is_human() {
            return Vec::new();
        }
        people
            .iter()
            .map(|_| {
                let look = draw_look(appearance, rng);
                let tau = std::f64::consts::TAU;
                PersonLook {
                    look,
                    phase: uniform(rng, 0.0, tau),
                    heading: uniform(rng, 0.0, tau),
                    speed: if rng.random_range(0.0..1.0) < 0.3 {
                        0.0
                    } else {
                        uniform(rng, 0.3, 1.3)
                    },
                }
            })
            .collect()
    }

    fn render(
        &self,
        scenario: &Scenario,
        map: &FloorMap,
        pose: Pose2,
        people: &[Vec2],
        looks: &[PersonLook],
    ) -> CameraFrame {
        let s = scenario;
        let bodies: Vec<(f64, f64)> = people
            .iter()
            .map(|_| (s.people.radius, s.people.height))
            .collect();
        let mut physics = Physics::new(map, s.robot.footprint_radius, s.robot.height, &bodies);
        physics.set_robot_pose(pose);
        for (i, p) in people.iter().enumerate() {
            physics.set_person_position(i, *p);
        }
        physics.refresh();
        let colours = SceneColours::new(s, map);
        let mut bodies = PeopleBodies::default();
        for (i, (p, look)) in people.iter().zip(looks).enumerate() {
            bodies.set(i, look.body(*p));
        }
        let mut frame = self.camera.new_frame();
        self.camera
            .render_with_bodies(&physics, &|k| colours.colour(k), &bodies, pose, &mut frame);
        frame
    }
}
