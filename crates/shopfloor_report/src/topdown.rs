//! Top-down pictures of a world as RGB images: the floor, its solids, the gates (the due one
//! marked), the people and the robot with its heading. This is what the Python environments'
//! `render_mode="rgb_array"` returns, so gymnasium's `RecordVideo` can film an episode.
//!
//! The picture keeps the floor's aspect ratio inside the requested size (the rest is a dark
//! margin), +x to the right and +y up; the image is row-major `height x width x 3` bytes with
//! row 0 at the top. Shapes are filled pixel by pixel over their bounding boxes (a pixel is
//! inside when its centre is), so a frame costs about one pass over the image.

use shopfloor_core::Env;
use shopfloor_core::components::{Person, Pose2, Robot};
use shopfloor_core::external::bevy_ecs::prelude::*;
use shopfloor_core::floor_map::{FloorMap, SolidKind};
use shopfloor_core::geometry::{Footprint, Vec2};
use shopfloor_core::scenario::Rgb;

/// Colour of the margin around the floor.
pub const MARGIN: [u8; 3] = [24, 24, 28];
/// Colour of the line across the due gate.
pub const DUE_GATE: [u8; 3] = [230, 40, 200];
/// Colour of the robot's heading mark.
pub const HEADING: [u8; 3] = [255, 255, 255];

/// What a top-down frame shows, in world coordinates (metres).
#[derive(Debug, Clone, PartialEq)]
pub struct TopDownScene {
    /// The floor's lower-left corner.
    pub origin: Vec2,
    /// Floor size `(x, y)`.
    pub size: Vec2,
    /// Floor colour.
    pub floor: Rgb,
    /// Walls, obstacles and gate posts, with their colours.
    pub solids: Vec<(Footprint, Rgb)>,
    /// The due gate's posts, if a gate is due.
    pub due_gate: Option<(Vec2, Vec2)>,
    /// People: centre, radius, clothing colour.
    pub people: Vec<(Vec2, f64, Rgb)>,
    /// The robot: pose, footprint radius, colour.
    pub robot: Option<(Pose2, f64, Rgb)>,
}

impl TopDownScene {
    /// The scene of an environment's world as it is now.
    pub fn of_env(env: &Env) -> Self {
        let world = env.world();
        let scenario = env.scenario();
        let map = world.resource::<FloorMap>();
        let mut scene = Self::of_map(map);
        let truth = env.truth();
        scene.due_gate = map.gates.get(truth.next_gate).map(|g| (g.left, g.right));
        let mut robots = world
            .try_query_filtered::<&Pose2, With<Robot>>()
            .expect("the core plugin registers the robot components");
        if let Ok(pose) = robots.single(world) {
            let r = &scenario.robot;
            scene.robot = Some((*pose, r.footprint_radius, r.colour));
        }
        if let Some(mut people) = world.try_query_filtered::<(&Person, &Pose2), Without<Robot>>() {
            let mut list: Vec<(usize, Vec2, f64)> = people
                .iter(world)
                .map(|(p, pose)| (p.index, Vec2::new(pose.x, pose.y), p.radius))
                .collect();
            list.sort_by_key(|(i, _, _)| *i);
            let colour = scenario.people.colour;
            scene.people = list.into_iter().map(|(_, c, r)| (c, r, colour)).collect();
        }
        scene
    }

    /// The static part of a floor (no robot, people or due gate).
    pub fn of_map(map: &FloorMap) -> Self {
        Self {
            origin: map.origin,
            size: map.size,
            floor: map.floor_colour,
            solids: map
                .solids
                .iter()
                .filter(|s| {
                    matches!(
                        s.kind,
                        SolidKind::Wall(_)
                            | SolidKind::Map(_)
                            | SolidKind::Obstacle(_)
                            | SolidKind::Post { .. }
                    )
                })
                .map(|s| (s.footprint, s.colour))
                .collect(),
            due_gate: None,
            people: Vec::new(),
            robot: None,
        }
    }

    /// Renders the scene into a new `height x width x 3` image.
    pub fn render(&self, width: u32, height: u32) -> Vec<u8> {
        let mut canvas = Canvas::fit(self.origin, self.size, width, height);
        canvas.fill_rect(self.origin, self.origin + self.size, bytes(self.floor));
        for (footprint, colour) in &self.solids {
            canvas.fill_footprint(footprint, bytes(*colour));
        }
        if let Some((a, b)) = self.due_gate {
            canvas.line(a, b, 0.08, DUE_GATE);
        }
        for &(centre, radius, colour) in &self.people {
            canvas.disc(centre, radius, darker(bytes(colour)));
            canvas.disc(centre, radius * 0.75, bytes(colour));
        }
        if let Some((pose, radius, colour)) = self.robot {
            let c = Vec2::new(pose.x, pose.y);
            canvas.disc(c, radius, bytes(colour));
            let tip = c + Vec2::new(pose.theta.cos(), pose.theta.sin()) * radius;
            canvas.line(c, tip, radius * 0.25, HEADING);
        }
        canvas.pixels
    }
}

fn bytes(c: Rgb) -> [u8; 3] {
    let q = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    [q(c.0), q(c.1), q(c.2)]
}

fn darker(c: [u8; 3]) -> [u8; 3] {
    c.map(|x| x / 2)
}

/// An image with a world-to-pixel mapping.
struct Canvas {
    width: usize,
    height: usize,
    /// Pixels per metre.
    scale: f64,
    /// Pixel coordinates of the floor's lower-left corner (x right, y down).
    origin: (f64, f64),
    /// The floor's lower-left corner, world coordinates.
    floor: Vec2,
    pixels: Vec<u8>,
}

impl Canvas {
    /// A canvas showing `size` metres from `floor`, centred, aspect kept, with a 2% margin.
    fn fit(floor: Vec2, size: Vec2, width: u32, height: u32) -> Self {
        let (w, h) = (width.max(1) as usize, height.max(1) as usize);
        let scale = 0.96 * (w as f64 / size.x.max(1e-9)).min(h as f64 / size.y.max(1e-9));
        let origin = (
            (w as f64 - size.x * scale) / 2.0,
            (h as f64 + size.y * scale) / 2.0,
        );
        let mut pixels = Vec::with_capacity(w * h * 3);
        for _ in 0..w * h {
            pixels.extend_from_slice(&MARGIN);
        }
        Self {
            width: w,
            height: h,
            scale,
            origin,
            floor,
            pixels,
        }
    }

    /// The world point at the centre of pixel `(col, row)`.
    fn world(&self, col: usize, row: usize) -> Vec2 {
        self.floor
            + Vec2::new(
                (col as f64 + 0.5 - self.origin.0) / self.scale,
                (self.origin.1 - row as f64 - 0.5) / self.scale,
            )
    }

    /// Pixel columns and rows whose centres may fall inside the world box `[lo, hi]`.
    fn span(&self, lo: Vec2, hi: Vec2) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let (lo, hi) = (lo - self.floor, hi - self.floor);
        let clamp = |v: f64, n: usize| v.clamp(0.0, n as f64) as usize;
        let c0 = clamp((self.origin.0 + lo.x * self.scale).floor(), self.width);
        let c1 = clamp((self.origin.0 + hi.x * self.scale).ceil() + 1.0, self.width);
        let r0 = clamp((self.origin.1 - hi.y * self.scale).floor(), self.height);
        let r1 = clamp(
            (self.origin.1 - lo.y * self.scale).ceil() + 1.0,
            self.height,
        );
        (c0..c1, r0..r1)
    }

    /// Paints every pixel of the box `[lo, hi]` whose centre satisfies `inside`.
    fn fill(&mut self, lo: Vec2, hi: Vec2, colour: [u8; 3], inside: impl Fn(Vec2) -> bool) {
        let (cols, rows) = self.span(lo, hi);
        for row in rows {
            for col in cols.clone() {
                if inside(self.world(col, row)) {
                    let i = (row * self.width + col) * 3;
                    self.pixels[i..i + 3].copy_from_slice(&colour);
                }
            }
        }
    }

    fn fill_rect(&mut self, lo: Vec2, hi: Vec2, colour: [u8; 3]) {
        self.fill(lo, hi, colour, |p| {
            p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y
        });
    }

    fn disc(&mut self, centre: Vec2, radius: f64, colour: [u8; 3]) {
        let r = Vec2::new(radius, radius);
        self.fill(centre - r, centre + r, colour, |p| {
            (p - centre).norm_squared() <= radius * radius
        });
    }

    fn fill_footprint(&mut self, footprint: &Footprint, colour: [u8; 3]) {
        match *footprint {
            Footprint::Circle { center, radius } => self.disc(center, radius, colour),
            Footprint::Rect { center, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let reach = Vec2::new(
                    half.x * c.abs() + half.y * s.abs(),
                    half.x * s.abs() + half.y * c.abs(),
                );
                self.fill(center - reach, center + reach, colour, |p| {
                    let d = p - center;
                    let local = Vec2::new(d.x * c + d.y * s, -d.x * s + d.y * c);
                    local.x.abs() <= half.x && local.y.abs() <= half.y
                });
            }
        }
    }

    /// A segment of the given width (metres, at least one pixel).
    fn line(&mut self, a: Vec2, b: Vec2, width: f64, colour: [u8; 3]) {
        let half = (width / 2.0).max(0.5 / self.scale);
        let lo = Vec2::new(a.x.min(b.x), a.y.min(b.y)) - Vec2::new(half, half);
        let hi = Vec2::new(a.x.max(b.x), a.y.max(b.y)) + Vec2::new(half, half);
        let d = b - a;
        let len2 = d.norm_squared();
        self.fill(lo, hi, colour, |p| {
            let t = if len2 > 0.0 {
                ((p - a).dot(&d) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p - (a + d * t)).norm_squared() <= half * half
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixel(img: &[u8], width: u32, col: u32, row: u32) -> [u8; 3] {
        let i = ((row * width + col) * 3) as usize;
        [img[i], img[i + 1], img[i + 2]]
    }

    fn empty(size: Vec2) -> TopDownScene {
        TopDownScene {
            origin: Vec2::zeros(),
            size,
            floor: Rgb(0.5, 0.5, 0.5),
            solids: Vec::new(),
            due_gate: None,
            people: Vec::new(),
            robot: None,
        }
    }

    #[test]
    fn floor_fills_the_fitted_area_and_the_rest_is_margin() {
        let img = empty(Vec2::new(20.0, 10.0)).render(200, 200);
        assert_eq!(img.len(), 200 * 200 * 3);
        // 20 x 10 m in 200 x 200 px: 9.6 px/m, the floor spans rows 52..148.
        assert_eq!(pixel(&img, 200, 100, 100), [128, 128, 128]);
        assert_eq!(pixel(&img, 200, 100, 10), MARGIN);
        assert_eq!(pixel(&img, 200, 100, 190), MARGIN);
        assert_eq!(pixel(&img, 200, 2, 100), MARGIN);
    }

    #[test]
    fn y_points_up_and_shapes_land_where_they_are() {
        let mut scene = empty(Vec2::new(10.0, 10.0));
        scene.solids.push((
            Footprint::Circle {
                center: Vec2::new(2.0, 8.0),
                radius: 0.5,
            },
            Rgb(1.0, 0.0, 0.0),
        ));
        scene
            .people
            .push((Vec2::new(8.0, 2.0), 0.5, Rgb(0.0, 0.0, 1.0)));
        let img = scene.render(100, 100);
        // 9.6 px/m, origin (2, 98): (2, 8) is pixel (21.2, 21.2), top left.
        assert_eq!(pixel(&img, 100, 21, 21), [255, 0, 0]);
        // (8, 2) is pixel (78.8, 78.8), bottom right; the centre has the clothing colour.
        assert_eq!(pixel(&img, 100, 78, 78), [0, 0, 255]);
        assert_eq!(pixel(&img, 100, 21, 78), [128, 128, 128]);
    }

    #[test]
    fn rotated_rectangles_are_rotated() {
        let mut scene = empty(Vec2::new(10.0, 10.0));
        let yaw = std::f64::consts::FRAC_PI_2;
        scene.solids.push((
            Footprint::Rect {
                center: Vec2::new(5.0, 5.0),
                half: Vec2::new(3.0, 0.4),
                yaw,
            },
            Rgb(0.0, 1.0, 0.0),
        ));
        let img = scene.render(100, 100);
        // Turned a quarter: long along y. (5, 7.5) is inside, (7.5, 5) is not.
        assert_eq!(pixel(&img, 100, 50, 26), [0, 255, 0]);
        assert_eq!(pixel(&img, 100, 74, 50), [128, 128, 128]);
    }

    #[test]
    fn the_robot_shows_its_heading() {
        let mut scene = empty(Vec2::new(10.0, 10.0));
        let pose = Pose2 {
            x: 5.0,
            y: 5.0,
            theta: 0.0,
        };
        scene.robot = Some((pose, 1.0, Rgb(1.0, 0.0, 0.0)));
        let img = scene.render(100, 100);
        // The heading mark runs from the centre to +x; behind the centre is robot colour.
        assert_eq!(pixel(&img, 100, 56, 50), HEADING);
        assert_eq!(pixel(&img, 100, 44, 50), [255, 0, 0]);
    }
}
