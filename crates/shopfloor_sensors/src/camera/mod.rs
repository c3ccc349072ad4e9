//! The RGB-D camera: a forward-looking pinhole with no pitch or roll, mounted on the robot,
//! producing per pixel the depth along the optical axis, a shaded RGB colour and a ground-truth
//! label.
//!
//! **Geometry.** The optical axis points along the robot's heading; the centre sits at
//! `mount = (forward, left, up)` in the robot frame. With `W x H` pixels and horizontal field
//! of view `hfov`, `fx = fy = (W / 2) / tan(hfov / 2)`, the principal point is the image
//! centre and pixel `(u, v)` (row 0 at the top) looks through `(u + 0.5, v + 0.5)`. Depth is
//! the distance along the optical axis; beyond `max_range` (and where nothing is hit) the
//! pixel sees nothing: depth 0, colour black, label [`PixelLabel::Nothing`]. The floor is the
//! plane `z = 0`; the robot's own body is not seen.
//!
//! **Renderers.** [`ColumnCamera::render`] (one ray per column, exact for the world's vertical
//! prisms, culling with rapier's broad phase) and [`ColumnCamera::render_scene`] (the same
//! images from a [`CameraScene`] of the world's static prisms prepared once; what the
//! environment's camera runs every step); [`render_reference`] (one ray per pixel) checks
//! them. All shade with [`shading`].

mod column;
mod label;
pub(crate) mod prism;
pub(crate) mod reference;
mod scene;
pub mod shading;

use bevy_ecs::prelude::*;
use shopfloor_core::floor_map::{FloorMap, SolidKind};
use shopfloor_core::person_look::PersonLook;
use shopfloor_core::physics::Physics;
use shopfloor_core::prelude::*;
use shopfloor_core::scenario::Rgb;

pub use column::{ColumnCamera, PeopleBodies};
pub use label::{POST_BASE, PixelLabel};
pub use reference::render_reference;
pub use scene::CameraScene;

use crate::ensure_robot_component;
use crate::sets::SensorSystems;

/// Colour of colliders whose `user_data` names no solid.
pub const UNKNOWN_COLOUR: Rgb = Rgb(0.5, 0.5, 0.5);

/// One RGB-D image, row-major with row 0 at the top.
#[derive(Component, Debug, Clone, PartialEq, Default)]
pub struct CameraFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Depth along the optical axis, metres; 0 where nothing is seen.
    pub depth: Vec<f32>,
    /// Shaded colour, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// [`PixelLabel`] codes, one per pixel.
    pub label: Vec<u8>,
}

impl CameraFrame {
    /// A black frame.
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            depth: vec![0.0; n],
            rgb: vec![0; 3 * n],
            label: vec![0; n],
        }
    }

    /// Makes the buffers fit `width x height` (contents unspecified when the size changed).
    pub fn resize(&mut self, width: u32, height: u32) {
        let n = width as usize * height as usize;
        self.width = width;
        self.height = height;
        self.depth.resize(n, 0.0);
        self.rgb.resize(3 * n, 0);
        self.label.resize(n, 0);
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.depth.len()
    }

    /// Whether the frame has no pixels.
    pub fn is_empty(&self) -> bool {
        self.depth.is_empty()
    }

    /// Index of pixel `(u, v)` (column, row).
    pub fn index(&self, u: usize, v: usize) -> usize {
        v * self.width as usize + u
    }

    /// The label of pixel `(u, v)`.
    pub fn label_at(&self, u: usize, v: usize) -> PixelLabel {
        PixelLabel::from_u8(self.label[self.index(u, v)]).unwrap_or(PixelLabel::Nothing)
    }

    /// The colour of pixel `(u, v)`.
    pub fn rgb_at(&self, u: usize, v: usize) -> [u8; 3] {
        let i = 3 * self.index(u, v);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Sets pixel `i` (row-major index).
    #[inline]
    pub(crate) fn put(&mut self, i: usize, depth: f32, rgb: [u8; 3], label: u8) {
        self.depth[i] = depth;
        self.rgb[3 * i..3 * i + 3].copy_from_slice(&rgb);
        self.label[i] = label;
    }

    /// The policy's grayscale: the luminance of each pixel's shaded colour in `[0, 1]`
    /// (0 where nothing is seen). `out` must hold one value per pixel.
    pub fn luminance_into(&self, out: &mut [f32]) {
        for (g, c) in out.iter_mut().zip(self.rgb.chunks_exact(3)) {
            *g = shading::luminance([c[0], c[1], c[2]]);
        }
    }
}

/// Material colours of everything the camera can see, from the scenario: solids from the
/// floor map, people from `people.colour`, the robot from `robot.colour`.
#[derive(Resource, Debug, Clone, PartialEq)]
pub struct SceneColours {
    walls: Vec<Rgb>,
    obstacles: Vec<Rgb>,
    posts: Vec<Rgb>,
    map: Rgb,
    person: Rgb,
    robot: Rgb,
}

impl SceneColours {
    /// The colours of a scenario's world.
    pub fn new(s: &Scenario, map: &FloorMap) -> Self {
        let mut c = Self {
            walls: Vec::new(),
            obstacles: Vec::new(),
            posts: Vec::new(),
            map: s.map.as_ref().map_or(UNKNOWN_COLOUR, |m| m.colour),
            person: s.people.colour,
            robot: s.robot.colour,
        };
        let put = |v: &mut Vec<Rgb>, i: usize, col: Rgb| {
            if v.len() <= i {
                v.resize(i + 1, UNKNOWN_COLOUR);
            }
            v[i] = col;
        };
        for solid in &map.solids {
            match solid.kind {
                SolidKind::Wall(i) => put(&mut c.walls, i, solid.colour),
                SolidKind::Obstacle(i) => put(&mut c.obstacles, i, solid.colour),
                SolidKind::Post { gate, .. } => put(&mut c.posts, gate, solid.colour),
                SolidKind::Map(_) | SolidKind::Person(_) | SolidKind::Robot => {}
            }
        }
        c
    }

    /// The material colour of a solid or body.
    pub fn colour(&self, kind: SolidKind) -> Rgb {
        let get = |v: &Vec<Rgb>, i: usize| v.get(i).copied().unwrap_or(UNKNOWN_COLOUR);
        match kind {
            SolidKind::Wall(i) => get(&self.walls, i),
            SolidKind::Obstacle(i) => get(&self.obstacles, i),
            SolidKind::Post { gate, .. } => get(&self.posts, gate),
            SolidKind::Map(_) => self.map,
            SolidKind::Person(_) => self.person,
            SolidKind::Robot => self.robot,
        }
    }
}

/// The camera mounted on the robot.
#[derive(Component, Debug, Clone)]
pub struct RgbdCamera(pub ColumnCamera);

/// Adds the RGB-D camera (`sensors.camera`): a [`CameraFrame`] on the robot, rendered once per
/// control step in [`SensorSystems::Camera`].
#[derive(Debug, Clone, Copy, Default)]
pub struct CameraPlugin;

impl Plugin for CameraPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let s = sim.scenario_arc();
        let colours = SceneColours::new(&s, sim.world().resource::<FloorMap>());
        let camera = ColumnCamera::from_scenario(&s);
        let frame = camera.new_frame();
        let scene = CameraScene::new(sim.world().resource::<Physics>(), &colours);
        sim.insert_resource(colours);
        sim.insert_resource(scene);
        ensure_robot_component(sim, RgbdCamera(camera));
        ensure_robot_component(sim, frame);
        sim.add_perceive_systems(|| SensorSystems::Camera.configure(camera_system));
    }
}

fn camera_system(
    physics: Res<Physics>,
    scene: Res<CameraScene>,
    colours: Res<SceneColours>,
    people: Query<(&Person, &Pose2, &PersonLook), Without<Robot>>,
    mut bodies: Local<PeopleBodies>,
    mut q: Query<(&Pose2, &RgbdCamera, &mut CameraFrame), With<Robot>>,
) {
    bodies.clear();
    for (person, pose, look) in &people {
        bodies.set(person.index, look.body(pose.position()));
    }
    for (pose, camera, mut frame) in &mut q {
        camera.0.render_scene(
            &scene,
            &physics,
            &|k| colours.colour(k),
            &bodies,
            *pose,
            frame.as_mut(),
        );
    }
}
