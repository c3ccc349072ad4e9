//! The RGB-D camera at 64 x 64 on factory.ron poses along the scripted route: the column
//! renderer against the per-pixel 3-D ray-cast reference (after checking that they render the
//! same images); and the cost of people's bodies: the same poses with three people placed in
//! view (1.2, 2 and 3 m ahead), seen as plain cylinders and as human silhouettes
//! (`people.appearance.body: Human`, seven prisms each). Then the static scene the
//! environment's camera renders from ([`CameraScene`]) against rapier's broad phase, on
//! factory.ron and on a 30 x 50 m real map (the Nav2 warehouse, 1,874 map solids) along the
//! scripted follower's route there.
//!
//! Run: `cargo bench --bench camera`

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::person_look::{PersonLook, draw_look};
use shopfloor::core::physics::Physics;
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::prelude::*;
use shopfloor::core::rng::derive_rng;
use shopfloor::core::scenario::{Appearance, BodyShape};
use shopfloor_sensors::SensorsPlugin;
use shopfloor_sensors::camera::{
    CameraFrame, CameraScene, ColumnCamera, PeopleBodies, SceneColours, render_reference,
};

/// Robot poses every 5 steps along the scripted route of factory.ron (seed 0, episode 0).
fn route_poses(env: &mut Env) -> Vec<Pose2> {
    let mut policy = ScriptedPolicy::default();
    env.reset(Some(0));
    policy.reset(&PolicyContext::from_env(env));
    let mut poses = vec![env.truth().pose];
    for k in 0.. {
        let a = policy.act(env.observation(), &PolicyContext::from_env(env));
        let done = {
            let s = env.step(a).expect("valid action");
            s.terminated || s.truncated
        };
        if k % 5 == 4 {
            poses.push(env.truth().pose);
        }
        if done {
            break;
        }
    }
    poses
}

fn check_equal(
    camera: &ColumnCamera,
    physics: &Physics,
    colours: &SceneColours,
    poses: &[Pose2],
) -> (f64, f64) {
    let (mut a, mut b) = (camera.new_frame(), camera.new_frame());
    let (mut pixels, mut mismatch, mut worst) = (0usize, 0usize, 0f64);
    for &p in poses {
        camera.render(physics, &|k| colours.colour(k), p, &mut a);
        render_reference(camera, physics, &|k| colours.colour(k), p, &mut b);
        for i in 0..a.len() {
            pixels += 1;
            if a.label[i] != b.label[i] {
                mismatch += 1;
            } else if a.depth[i] > 0.0 {
                worst = worst.max(((a.depth[i] - b.depth[i]).abs() / b.depth[i]) as f64);
            }
        }
    }
    let frac = mismatch as f64 / pixels as f64;
    assert!(
        frac <= 1e-3 && worst <= 1e-4,
        "images differ: {frac} labels, {worst} depth"
    );
    (frac, worst)
}

/// For every pose, a physics world with three people in view and their human bodies.
fn people_in_view(map: &FloorMap, poses: &[Pose2]) -> Vec<(Physics, PeopleBodies, Pose2)> {
    let appearance = Appearance {
        body: BodyShape::Human,
        ..Appearance::default()
    };
    let mut rng = derive_rng(0, 0, "bench.people");
    poses
        .iter()
        .map(|&pose| {
            let mut physics = Physics::new(map, 0.25, 0.3, &[(0.25, 1.75); 3]);
            physics.set_robot_pose(pose);
            let mut bodies = PeopleBodies::default();
            for (i, (ahead, side)) in [(1.2, 0.3), (2.0, -0.5), (3.0, 0.6)]
                .into_iter()
                .enumerate()
            {
                let (s, c) = pose.theta.sin_cos();
                let p = Vec2::new(pose.x + ahead * c - side * s, pose.y + ahead * s + side * c);
                physics.set_person_position(i, p);
                let look = PersonLook {
                    look: draw_look(&appearance, &mut rng),
                    phase: 1.0 + i as f64,
                    heading: pose.theta + 1.5,
                    speed: 1.0,
                };
                bodies.set(i, look.body(p));
            }
            physics.refresh();
            (physics, bodies, pose)
        })
        .collect()
}

/// Seconds per call of `f` over `n` calls (after one warm-up call): `(CPU time, wall time)`.
fn per_render(f: &mut dyn FnMut(), n: usize) -> (f64, f64) {
    f();
    let origin = Instant::now();
    let cpu = thread_cpu_s(origin);
    let t = Instant::now();
    for _ in 0..n {
        f();
    }
    let wall = t.elapsed().as_secs_f64();
    let cpu = thread_cpu_s(origin) - cpu;
    (cpu / n as f64, wall / n as f64)
}

fn main() {
    let scenario = Scenario::bundled("factory").expect("bundled factory");
    let mut sim = SimBuilder::new(scenario.clone());
    sim.add_plugin(SensorsPlugin);
    let mut env = sim.build().expect("factory builds");
    let poses = route_poses(&mut env);
    let world = env.world();
    let physics = world.resource::<Physics>();
    let colours = SceneColours::new(&scenario, world.resource::<FloorMap>());
    let camera = ColumnCamera::from_scenario(&scenario);
    let (labels, depth) = check_equal(&camera, physics, &colours, &poses);
    println!(
        "{} poses: labels differ on {:.4}% of pixels, depth within {depth:.1e} relative",
        poses.len(),
        100.0 * labels
    );

    let mut c = Criterion::default().configure_from_args();
    let mut group = c.benchmark_group("camera_64x64");
    let mut frame = CameraFrame::default();
    let mut i = 0;
    group.bench_function("column", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            camera.render(physics, &|k| colours.colour(k), poses[i], &mut frame);
            black_box(&frame);
        })
    });
    group.bench_function("per_pixel_reference", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            render_reference(
                &camera,
                physics,
                &|k| colours.colour(k),
                poses[i],
                &mut frame,
            );
            black_box(&frame);
        })
    });
    let scenes = people_in_view(world.resource::<FloorMap>(), &poses);
    group.bench_function("column_three_people_cylinders", |b| {
        b.iter(|| {
            i = (i + 1) % scenes.len();
            let (physics, _, pose) = &scenes[i];
            camera.render(physics, &|k| colours.colour(k), *pose, &mut frame);
            black_box(&frame);
        })
    });
    group.bench_function("column_three_people_human", |b| {
        b.iter(|| {
            i = (i + 1) % scenes.len();
            let (physics, bodies, pose) = &scenes[i];
            camera.render_with_bodies(physics, &|k| colours.colour(k), bodies, *pose, &mut frame);
            black_box(&frame);
        })
    });
    let scene = CameraScene::new(physics, &colours);
    let nobody = PeopleBodies::default();
    group.bench_function("column_scene", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            let colour = |k| colours.colour(k);
            camera.render_scene(&scene, physics, &colour, &nobody, poses[i], &mut frame);
            black_box(&frame);
        })
    });
    group.finish();

    // A real map: the broad phase lists over a hundred map solids per frame.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/held_out/real_maps/nav2_warehouse.ron"
    );
    let real = Scenario::from_path(path).expect("the Nav2 warehouse scenario");
    let mut sim = SimBuilder::new(real.clone());
    sim.add_plugin(SensorsPlugin);
    let mut real_env = sim.build().expect("the Nav2 warehouse builds");
    let real_poses = route_poses(&mut real_env);
    let real_world = real_env.world();
    let real_physics = real_world.resource::<Physics>();
    let real_colours = SceneColours::new(&real, real_world.resource::<FloorMap>());
    let real_scene = CameraScene::new(real_physics, &real_colours);
    let real_camera = ColumnCamera::from_scenario(&real);
    let mut group = c.benchmark_group("camera_64x64_nav2_warehouse");
    group.bench_function("column", |b| {
        b.iter(|| {
            i = (i + 1) % real_poses.len();
            let colour = |k| real_colours.colour(k);
            real_camera.render(real_physics, &colour, real_poses[i], &mut frame);
            black_box(&frame);
        })
    });
    group.bench_function("column_scene", |b| {
        b.iter(|| {
            i = (i + 1) % real_poses.len();
            let colour = |k| real_colours.colour(k);
            let pose = real_poses[i];
            real_camera.render_scene(
                &real_scene,
                real_physics,
                &colour,
                &nobody,
                pose,
                &mut frame,
            );
            black_box(&frame);
        })
    });
    group.finish();
    c.final_summary();

    // The ratio over the whole route, measured once more outside criterion, by the bench
    // thread's CPU time (a shared machine stretches wall-clock time but not CPU time).
    let mut j = 0;
    let column = per_render(
        &mut || {
            j = (j + 1) % poses.len();
            camera.render(physics, &|k| colours.colour(k), poses[j], &mut frame);
        },
        200 * poses.len(),
    );
    let reference = per_render(
        &mut || {
            j = (j + 1) % poses.len();
            render_reference(
                &camera,
                physics,
                &|k| colours.colour(k),
                poses[j],
                &mut frame,
            );
        },
        4 * poses.len(),
    );
    println!(
        "route of {} poses, per frame by CPU time (wall time): column {:.1} us ({:.1} us), \
         per-pixel reference {:.1} us ({:.1} us): {:.1}x faster",
        poses.len(),
        column.0 * 1e6,
        column.1 * 1e6,
        reference.0 * 1e6,
        reference.1 * 1e6,
        reference.0 / column.0,
    );
}

/// CPU time of the calling thread so far, seconds (Linux `/proc`, 10 ms resolution); wall
/// time where it cannot be read.
fn thread_cpu_s(fallback: Instant) -> f64 {
    let read = || -> Option<f64> {
        let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
        let rest = &stat[stat.rfind(')')? + 1..];
        let f: Vec<&str> = rest.split_whitespace().collect();
        // utime and stime (fields 14 and 15) in USER_HZ = 100 ticks per second.
        let ticks = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
        Some(ticks as f64 / 100.0)
    };
    read().unwrap_or_else(|| fallback.elapsed().as_secs_f64())
}
