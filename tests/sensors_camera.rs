//! The RGB-D camera: the column renderer against the per-pixel reference on random poses
//! (the factory, short and tall objects, a real map),
//! exact depth of a wall straight ahead, and a post of a known colour in the expected columns.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::people::Person;
use shopfloor::core::physics::Physics;
use shopfloor::core::prelude::*;
use shopfloor_sensors::SensorsPlugin;
use shopfloor_sensors::camera::{
    CameraFrame, ColumnCamera, PixelLabel, SceneColours, render_reference,
};

fn env_for(s: Scenario) -> Env {
    let mut sim = SimBuilder::new(s);
    sim.add_plugin(SensorsPlugin);
    sim.build().unwrap()
}

/// How far two frames of one view differ.
#[derive(Debug, Default)]
struct Diff {
    pixels: usize,
    both_hit: usize,
    max_rel_depth: f64,
    label_mismatch: usize,
    rgb_off: usize,
    max_rgb: u8,
    /// Pixels on which the reference sees a person.
    person: usize,
    /// Pixels both see whose depths differ by more than 1e-4 relative.
    depth_off: usize,
    /// Pixel index, column depth, reference depth, label of the largest depth difference.
    worst: (usize, f32, f32, u8),
    worst_pose: Pose2,
}

fn compare(a: &CameraFrame, b: &CameraFrame, d: &mut Diff, pose: Pose2) {
    for i in 0..a.len() {
        d.pixels += 1;
        if b.label[i] == PixelLabel::Person.to_u8() {
            d.person += 1;
        }
        if a.label[i] != b.label[i] {
            d.label_mismatch += 1;
            continue;
        }
        if a.depth[i] > 0.0 && b.depth[i] > 0.0 {
            d.both_hit += 1;
            let rel = ((a.depth[i] - b.depth[i]).abs() / b.depth[i]) as f64;
            d.depth_off += usize::from(rel > 1e-4);
            if rel > d.max_rel_depth {
                d.max_rel_depth = rel;
                d.worst = (i, a.depth[i], b.depth[i], a.label[i]);
                d.worst_pose = pose;
            }
        }
        let m = (0..3)
            .map(|c| a.rgb[3 * i + c].abs_diff(b.rgb[3 * i + c]))
            .max()
            .unwrap();
        d.max_rgb = d.max_rgb.max(m);
        if m > 2 {
            d.rgb_off += 1;
        }
    }
}

/// Renders both ways at `n` random free poses and returns the accumulated difference.
fn column_vs_reference(s: Scenario, n: usize, seed: u64) -> Diff {
    let mut env = env_for(s.clone());
    env.reset(Some(seed));
    let colours = SceneColours::new(&s, env.floor_map());
    let people: Vec<(Vec2, f64)> = env
        .world_mut()
        .query::<(&Person, &Pose2)>()
        .iter(env.world())
        .map(|(p, pose)| (pose.position(), p.radius))
        .collect();
    let world = env.world();
    let physics = world.resource::<Physics>();
    let map = world.resource::<FloorMap>();
    let camera = ColumnCamera::from_scenario(&s);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut a, mut b) = (camera.new_frame(), camera.new_frame());
    let mut d = Diff::default();
    let mut done = 0;
    while done < n {
        let p = map.origin
            + Vec2::new(
                rng.random_range(0.0..map.size.x),
                rng.random_range(0.0..map.size.y),
            );
        // A pose the robot could be in: clear of solids and people.
        let r = s.robot.footprint_radius;
        if !map.is_free(p, r) || people.iter().any(|&(c, pr)| (c - p).norm() < r + pr) {
            continue;
        }
        let pose = Pose2 {
            x: p.x,
            y: p.y,
            theta: rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        };
        camera.render(physics, &|k| colours.colour(k), pose, &mut a);
        render_reference(&camera, physics, &|k| colours.colour(k), pose, &mut b);
        compare(&a, &b, &mut d, pose);
        done += 1;
    }
    d
}

fn assert_equal_images(d: &Diff) {
    let mismatch = d.label_mismatch as f64 / d.pixels as f64;
    assert!(
        mismatch <= 0.001,
        "labels differ on {:.4}% of pixels: {d:?}",
        100.0 * mismatch
    );
    assert!(
        d.max_rel_depth <= 1e-4,
        "depth differs by {:.2e} relative: {d:?}",
        d.max_rel_depth
    );
    assert!(
        (d.rgb_off as f64) <= 0.001 * d.pixels as f64,
        "colours differ by more than 2 levels on {} pixels: {d:?}",
        d.rgb_off
    );
    assert!(
        d.both_hit > d.pixels / 2,
        "most pixels should see something: {d:?}"
    );
}

#[test]
fn column_renderer_equals_reference_in_factory() {
    let d = column_vs_reference(Scenario::bundled("factory_people").unwrap(), 50, 3);
    eprintln!("factory: {d:?}");
    assert_equal_images(&d);
}

/// A SLAM map of a 30 x 50 m warehouse in its own frame (origin below zero): hundreds of
/// boxes in view, long racks beside the robot, many boxes that share faces.
#[test]
fn column_renderer_equals_reference_on_a_real_map() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/held_out/real_maps/nav2_warehouse.ron"
    );
    let d = column_vs_reference(Scenario::from_path(path).unwrap(), 40, 11);
    eprintln!("nav2 warehouse: {d:?}");
    assert_equal_images(&d);
}

/// Short and tall boxes and cylinders (tops seen from above), a turned box, people, and a
/// camera mounted high so many tops are in view.
const SHORT_AND_TALL: &str = r#"(
    floor: (size: (12.0, 10.0), colour: (0.5, 0.5, 0.45), perimeter: Some((thickness: 0.2, height: 2.0))),
    walls: [(from: (6.0, 0.0), to: (6.0, 3.0), height: 1.0)],
    obstacles: [
        (shape: Box(center: (3.0, 3.0), size: (1.0, 0.6)), height: 0.2),
        (shape: Box(center: (8.0, 7.0), size: (1.5, 0.8), yaw_deg: 35.0), height: 0.6, colour: (0.7, 0.2, 0.2)),
        (shape: Box(center: (9.5, 3.0), size: (0.5, 0.5), yaw_deg: -15.0), height: 2.5),
        (shape: Cylinder(center: (4.0, 7.5), radius: 0.4), height: 0.35, colour: (0.2, 0.7, 0.3)),
        (shape: Cylinder(center: (2.0, 5.5), radius: 0.25), height: 1.9),
        (shape: Box(center: (7.0, 5.0), size: (0.3, 2.0), yaw_deg: 60.0), height: 0.9),
    ],
    gates: [(posts: ((10.5, 8.0), (10.5, 6.5)), post_height: 0.7, colour: (0.9, 0.1, 0.1))],
    robot: (start: Pose(position: (1.0, 1.0), heading_deg: 0.0)),
    sensors: (camera: (mount: (0.1, 0.05, 1.1), hfov_deg: 90.0)),
    people: (count: 4, height: 1.7),
)"#;

#[test]
fn column_renderer_equals_reference_with_short_and_tall_objects() {
    let s = Scenario::from_ron_str(SHORT_AND_TALL, "short_and_tall").unwrap();
    let d = column_vs_reference(s, 60, 5);
    eprintln!("short and tall: {d:?}");
    assert_equal_images(&d);
}

fn single_view(text: &str) -> (Env, CameraFrame) {
    let mut env = env_for(Scenario::from_ron_str(text, "view").unwrap());
    env.reset(Some(0));
    let f = env
        .world_mut()
        .query_filtered::<&CameraFrame, bevy_ecs::prelude::With<Robot>>()
        .single(env.world())
        .unwrap()
        .clone();
    (env, f)
}

#[test]
fn a_wall_straight_ahead_has_exact_depth() {
    // Wall face at x = 5.9; camera at x = 2 + 0.15, height 0.5: depth 3.75 on every wall pixel.
    let (env, f) = single_view(
        r#"(
        floor: (size: (10.0, 6.0)),
        walls: [(from: (6.0, 0.0), to: (6.0, 6.0), thickness: 0.2, height: 2.5)],
        gates: [(posts: ((3.0, 5.5), (3.0, 4.0)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
    )"#,
    );
    let cam = ColumnCamera::from_scenario(env.scenario());
    let fx = cam.focal_length();
    let (w, h) = (f.width as usize, f.height as usize);
    for v in 0..h {
        let s = (h as f64 * 0.5 - 0.5 - v as f64) / fx;
        let z = 0.5 + s * 3.75;
        for u in 0..w {
            let (label, depth) = (f.label_at(u, v), f.depth[f.index(u, v)] as f64);
            if (0.0..=2.5).contains(&z) {
                assert_eq!(label, PixelLabel::Wall, "({u}, {v})");
                assert!((depth - 3.75).abs() < 1e-6, "({u}, {v}): {depth}");
            } else if z < 0.0 {
                assert_eq!(label, PixelLabel::Floor, "({u}, {v})");
                assert!(
                    (depth - 0.5 / -s).abs() < 1e-5 * depth,
                    "({u}, {v}): {depth}"
                );
            } else {
                assert_eq!(label, PixelLabel::Nothing, "({u}, {v})");
                assert_eq!((depth, f.rgb_at(u, v)), (0.0, [0, 0, 0]));
            }
        }
    }
}

#[test]
fn a_red_post_appears_in_the_expected_columns() {
    let (env, f) = single_view(
        r#"(
        floor: (size: (10.0, 6.0)),
        gates: [(posts: ((5.0, 3.8), (5.0, 2.2)), post_radius: 0.1, colour: (0.9, 0.1, 0.1))],
        robot: (start: Pose(position: (2.0, 3.0), heading_deg: 0.0)),
    )"#,
    );
    let cam = ColumnCamera::from_scenario(env.scenario());
    let fx = cam.focal_length();
    let w = f.width as usize;
    let row = f.height as usize / 2;
    let mut seen = 0;
    for u in 0..w {
        // Column u looks along (1, -x) in (forward, left) coordinates from (2.15, 3).
        let x = (u as f64 + 0.5 - w as f64 * 0.5) / fx;
        let dist = |left: f64| (2.85 * x + left).abs() / (1.0 + x * x).sqrt();
        let d = dist(0.8).min(dist(-0.8));
        let label = f.label_at(u, row);
        if d < 0.1 - 1e-3 {
            assert_eq!(label, PixelLabel::Post(0), "column {u}");
            let [r, g, b] = f.rgb_at(u, row);
            assert!(r > 3 * g && r > 3 * b, "column {u} is red: {:?}", [r, g, b]);
            seen += 1;
        } else if d > 0.1 + 1e-3 {
            assert_ne!(label, PixelLabel::Post(0), "column {u}");
        }
    }
    assert!(seen >= 4, "both posts are a few columns wide ({seen})");
    assert_eq!(PixelLabel::Post(0).to_u8(), 16);
}

/// Human bodies (`people.appearance.body: Human`): the column renderer, given each person's
/// parts, sees what the per-pixel reference sees when every part is a rapier collider of its
/// own. One colour per body, so the shading can be compared too.
#[test]
fn human_bodies_render_as_the_reference_renders_their_parts() {
    use shopfloor::core::external::rapier3d::prelude::{ColliderBuilder, Pose, Rotation, Vector};
    use shopfloor::core::person_look::{PartShape, PersonLook, draw_look};
    use shopfloor::core::physics::upright;
    use shopfloor::core::scenario::{Appearance, BodyShape};
    use shopfloor_sensors::camera::PeopleBodies;

    let s = Scenario::from_ron_str(SHORT_AND_TALL, "short_and_tall").unwrap();
    let map = FloorMap::from_scenario(&s);
    let camera = ColumnCamera::from_scenario(&s);
    let colours = SceneColours::new(&s, &map);
    let person_colour = colours.colour(SolidKind::Person(0));
    let appearance = Appearance {
        body: BodyShape::Human,
        ..Appearance::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut d = Diff::default();
    let mut views = 0;
    while views < 40 {
        // A robot pose and up to four people near it, in view or not.
        let p = Vec2::new(rng.random_range(1.0..11.0), rng.random_range(1.0..9.0));
        if !map.is_free(p, 0.3) {
            continue;
        }
        let pose = Pose2 {
            x: p.x,
            y: p.y,
            theta: rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        };
        let mut centres: Vec<Vec2> = Vec::new();
        for _ in 0..4 {
            let a = pose.theta + rng.random_range(-0.8..0.8);
            let r = rng.random_range(0.7..4.0);
            let c = p + Vec2::new(a.cos(), a.sin()) * r;
            if map.is_free(c, 0.25) && centres.iter().all(|q| (q - c).norm() > 0.55) {
                centres.push(c);
            }
        }
        let bodies_of: Vec<PersonLook> = centres
            .iter()
            .map(|_| {
                let mut look = draw_look(&appearance, &mut rng);
                (look.top, look.legs, look.skin) = (person_colour, person_colour, person_colour);
                PersonLook {
                    look,
                    phase: rng.random_range(0.0..6.3),
                    heading: rng.random_range(0.0..6.3),
                    speed: rng.random_range(0.0..1.3),
                }
            })
            .collect();
        // What runs: people are cylinders to the physics, bodies to the camera.
        let cylinders: Vec<(f64, f64)> = centres.iter().map(|_| (0.25, 1.75)).collect();
        let mut runtime = Physics::new(&map, 0.2, 0.3, &cylinders);
        runtime.set_robot_pose(pose);
        let mut bodies = PeopleBodies::default();
        for (i, (c, look)) in centres.iter().zip(&bodies_of).enumerate() {
            runtime.set_person_position(i, *c);
            bodies.set(i, look.body(*c));
        }
        runtime.refresh();
        // The reference: every part a collider.
        let mut parts = Physics::new(&map, 0.2, 0.3, &[]);
        parts.set_robot_pose(pose);
        for (i, (c, look)) in centres.iter().zip(&bodies_of).enumerate() {
            for part in look.body(*c) {
                let half_h = ((part.z.1 - part.z.0) * 0.5) as f32;
                let z = ((part.z.0 + part.z.1) * 0.5) as f32;
                let builder = match part.shape {
                    PartShape::Disc { centre, radius } => {
                        ColliderBuilder::cylinder(half_h, radius as f32).position(Pose::from_parts(
                            Vector::new(centre.x as f32, centre.y as f32, z),
                            upright(),
                        ))
                    }
                    PartShape::Box {
                        centre,
                        forward,
                        half_along,
                        half_across,
                    } => ColliderBuilder::cuboid(half_along as f32, half_across as f32, half_h)
                        .position(Pose::from_parts(
                            Vector::new(centre.x as f32, centre.y as f32, z),
                            Rotation::from_rotation_z(forward.y.atan2(forward.x) as f32),
                        )),
                };
                parts
                    .world
                    .insert_collider(builder.user_data(SolidKind::Person(i).to_user_data()), None);
            }
        }
        parts.refresh();
        let (mut a, mut b) = (camera.new_frame(), camera.new_frame());
        camera.render_with_bodies(&runtime, &|k| colours.colour(k), &bodies, pose, &mut a);
        render_reference(&camera, &parts, &|k| colours.colour(k), pose, &mut b);
        compare(&a, &b, &mut d, pose);
        views += 1;
    }
    eprintln!("human bodies: {d:?}");
    assert!(d.person > 2000, "people should fill many pixels: {d:?}");
    // The reference's polishing of parry's GJK hits on cylinders (see its module docs) loses a
    // few grazing hits on the tops of the thin legs and arms seen from above; the column
    // renderer's are exact. So a handful of pixels may differ; none may elsewhere.
    assert!(
        d.depth_off <= d.pixels / 2000,
        "depths differ on {} pixels: {d:?}",
        d.depth_off
    );
    d.max_rel_depth = 0.0;
    assert_equal_images(&d);
}
