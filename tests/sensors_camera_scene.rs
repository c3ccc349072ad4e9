//! The camera's prepared static scene ([`CameraScene`]) gives the very images of asking
//! rapier's broad phase, bit for bit: on real maps, among people with human bodies, after a
//! collider was added to the world, and in the environment's camera after drawn worlds refill.

use bevy_ecs::prelude::{With, Without};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::people::Person;
use shopfloor::core::person_look::PersonLook;
use shopfloor::core::physics::Physics;
use shopfloor::core::prelude::*;
use shopfloor_sensors::SensorsPlugin;
use shopfloor_sensors::camera::{
    CameraFrame, CameraScene, ColumnCamera, PeopleBodies, PixelLabel, SceneColours,
};

fn env_for(s: Scenario) -> Env {
    let mut sim = SimBuilder::new(s);
    sim.add_plugin(SensorsPlugin);
    sim.build().unwrap()
}

fn scenario(path: &str) -> Scenario {
    Scenario::from_path(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// The people's bodies as the environment's camera sees them.
fn bodies_of(env: &mut Env) -> PeopleBodies {
    let mut bodies = PeopleBodies::default();
    let world = env.world_mut();
    let mut q = world.query_filtered::<(&Person, &Pose2, &PersonLook), Without<Robot>>();
    for (person, pose, look) in q.iter(world) {
        bodies.set(person.index, look.body(pose.position()));
    }
    bodies
}

fn assert_same(a: &CameraFrame, b: &CameraFrame, what: &str, pose: Pose2) {
    let bits = |f: &CameraFrame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
    assert!(
        bits(a) == bits(b) && a.rgb == b.rgb && a.label == b.label,
        "{what}: the scene's image differs from the broad phase's at {pose:?}"
    );
}

/// `views` random free poses in the box `lo..hi` rendered both ways, from the broad phase and
/// from a scene taken now; returns how many pixels saw a solid and how many a person.
#[allow(clippy::too_many_arguments)]
fn compare_views(
    physics: &Physics,
    map: &FloorMap,
    s: &Scenario,
    bodies: &PeopleBodies,
    (lo, hi): (Vec2, Vec2),
    views: usize,
    seed: u64,
    what: &str,
) -> (usize, usize) {
    let colours = SceneColours::new(s, map);
    let scene = CameraScene::new(physics, &colours);
    assert!(scene.describes(physics));
    let camera = ColumnCamera::from_scenario(s);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut a, mut b) = (camera.new_frame(), camera.new_frame());
    let (mut done, mut seen, mut people) = (0, 0, 0);
    let person = PixelLabel::Person.to_u8();
    while done < views {
        let p = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
        if !map.is_free(p, s.robot.footprint_radius) {
            continue;
        }
        let pose = Pose2 {
            x: p.x,
            y: p.y,
            theta: rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        };
        let colour = |k| colours.colour(k);
        camera.render_with_bodies(physics, &colour, bodies, pose, &mut a);
        camera.render_scene(&scene, physics, &colour, bodies, pose, &mut b);
        assert_same(&a, &b, what, pose);
        seen += a.label.iter().filter(|&&l| l > 1).count();
        people += a.label.iter().filter(|&&l| l == person).count();
        done += 1;
    }
    (seen, people)
}

/// [`compare_views`] over the whole floor of `env`'s world, with its people.
fn compare_paths(
    env: &mut Env,
    s: &Scenario,
    views: usize,
    seed: u64,
    what: &str,
) -> (usize, usize) {
    let bodies = bodies_of(env);
    let world = env.world();
    let map = world.resource::<FloorMap>();
    let floor = (map.origin, map.origin + map.size);
    compare_views(
        world.resource::<Physics>(),
        map,
        s,
        &bodies,
        floor,
        views,
        seed,
        what,
    )
}

#[test]
fn the_scene_gives_the_broad_phase_images_on_real_maps() {
    for path in [
        "scenarios/held_out/real_maps/nav2_warehouse.ron",
        "scenarios/held_out/real_maps/willow_garage.ron",
        "scenarios/warehouse.ron",
    ] {
        let s = scenario(path);
        let mut env = env_for(s.clone());
        env.reset(Some(7));
        let (seen, _) = compare_paths(&mut env, &s, 150, 3, path);
        assert!(
            seen > 150 * 500,
            "{path}: too little in view ({seen} pixels)"
        );
    }
}

#[test]
fn the_scene_gives_the_broad_phase_images_among_people() {
    let s = Scenario::bundled("factory_people").unwrap();
    let mut env = env_for(s.clone());
    env.reset(Some(2));
    let mut people_seen = 0;
    for round in 0..4 {
        for k in 0..40 {
            let over = env
                .step((k + round) % 3)
                .map_or(true, |step| step.terminated || step.truncated);
            if over {
                env.reset(None);
            }
        }
        people_seen += compare_paths(&mut env, &s, 60, round as u64, "factory_people").1;
    }
    assert!(
        people_seen > 500,
        "people should be in view: {people_seen} pixels"
    );
}

#[test]
fn a_world_that_gained_a_collider_is_rendered_from_the_broad_phase() {
    use shopfloor::core::external::rapier3d::prelude::{ColliderBuilder, Pose, Vector};
    let s = Scenario::bundled("factory").unwrap();
    let env = env_for(s.clone());
    let world = env.world();
    let map = world.resource::<FloorMap>();
    let colours = SceneColours::new(&s, map);
    let mut physics = Physics::new(map, 0.25, 0.3, &[]);
    let scene = CameraScene::new(&physics, &colours);
    let camera = ColumnCamera::from_scenario(&s);
    let pose = Pose2 {
        x: 3.0,
        y: 3.0,
        theta: 0.0,
    };
    // A box straight ahead that the scene was not taken with.
    physics.world.insert_collider(
        ColliderBuilder::cuboid(0.3, 0.3, 1.0).position(Pose::from_parts(
            Vector::new(5.0, 3.0, 1.0),
            Default::default(),
        )),
        None,
    );
    physics.refresh();
    assert!(!scene.describes(&physics));
    let (mut a, mut b) = (camera.new_frame(), camera.new_frame());
    let colour = |k| colours.colour(k);
    camera.render_with_bodies(&physics, &colour, &PeopleBodies::default(), pose, &mut a);
    camera.render_scene(
        &scene,
        &physics,
        &colour,
        &PeopleBodies::default(),
        pose,
        &mut b,
    );
    assert_same(&a, &b, "a gained collider", pose);
    let centre = a.index(camera.width() / 2, camera.height() / 2);
    let ahead = 4.7 - camera.frame(pose).0[0];
    assert!(
        (a.depth[centre] as f64 - ahead).abs() < 1e-3,
        "the new box should be {ahead} m ahead, not {}",
        a.depth[centre]
    );
}

/// Drawn worlds refill the environment's world in place; its camera must render each new
/// world, not the first one's scene.
#[test]
fn the_environments_camera_renders_each_drawn_world() {
    let mut s = scenario("scenarios/procedural.ron");
    s.sensors.camera.enabled = true;
    let mut env = env_for(s.clone());
    let mut last: Option<Vec<u8>> = None;
    for seed in 0..4 {
        env.reset(Some(seed));
        let world = env.world_mut();
        let pose = {
            let mut q = world.query_filtered::<&Pose2, With<Robot>>();
            *q.single(world).unwrap()
        };
        let frame = {
            let mut q = world.query_filtered::<&CameraFrame, With<Robot>>();
            q.single(world).unwrap().clone()
        };
        let drawn = env.scenario().clone();
        let world = env.world();
        let physics = world.resource::<Physics>();
        let colours = SceneColours::new(&drawn, world.resource::<FloorMap>());
        assert!(
            *world.resource::<CameraScene>() == CameraScene::new(physics, &colours),
            "draw {seed}: the camera's scene is not this world's"
        );
        let camera = ColumnCamera::from_scenario(&drawn);
        let mut expected = camera.new_frame();
        camera.render(physics, &|k| colours.colour(k), pose, &mut expected);
        assert_same(&frame, &expected, "a drawn world", pose);
        assert_ne!(
            last.as_ref(),
            Some(&frame.label),
            "draw {seed} looks like the last"
        );
        last = Some(frame.label);
    }
}

/// A 1 km floor gets coarse cells (its grid stays bounded); the images stay the broad phase's.
#[test]
fn the_scene_gives_the_broad_phase_images_on_a_huge_floor() {
    let pillars: Vec<String> = (0..90)
        .map(|k| {
            let (x, y) = (3.0 + (k % 15) as f64 * 1.7, 3.0 + (k / 15) as f64 * 1.9);
            format!(
                "(shape: Box(center: ({x}, {y}), size: (0.4, 0.5), yaw_deg: {k}.0), height: 2.0)"
            )
        })
        .collect();
    let text = format!(
        r#"(
        floor: (size: (1000.0, 1000.0), perimeter: Some(())),
        obstacles: [{}],
        gates: [(posts: ((40.0, 30.0), (43.0, 30.0)), colour: (0.0, 1.0, 0.0))],
        robot: (start: Pose(position: (10.0, 25.0), heading_deg: 0.0)),
    )"#,
        pillars.join(", ")
    );
    let s = Scenario::from_ron_str(&text, "huge floor").unwrap();
    let map = FloorMap::from_scenario(&s);
    let physics = Physics::new(&map, 0.25, 0.3, &[]);
    let near_pillars = (Vec2::new(0.5, 0.5), Vec2::new(32.0, 16.0));
    let nobody = PeopleBodies::default();
    let (seen, _) = compare_views(
        &physics,
        &map,
        &s,
        &nobody,
        near_pillars,
        100,
        5,
        "a 1 km floor",
    );
    assert!(
        seen > 100 * 300,
        "the pillars should be in view: {seen} pixels"
    );
}
