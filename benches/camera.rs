//! The RGB-D camera at 64 x 64 on factory.ron poses along the scripted route: the column
//! renderer against the per-pixel 3-D ray-cast reference (after checking that they render the
//! same images).
//!
//! Run: `cargo bench --bench camera`

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use shopfloor::core::physics::Physics;
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::prelude::*;
use shopfloor_sensors::SensorsPlugin;
use shopfloor_sensors::camera::{CameraFrame, ColumnCamera, SceneColours, render_reference};

/// Robot poses every 5 steps along the scripted route of factory.ron (seed 0, episode 0).
fn route_poses(env: &mut Env) -> Vec<Pose2> {
    let scenario = env.scenario_arc();
    let mut policy = ScriptedPolicy::default();
    env.reset(Some(0));
    policy.reset(&ctx(env, &scenario));
    let mut poses = vec![env.truth().pose];
    for k in 0.. {
        let a = policy.act(env.observation(), &ctx(env, &scenario));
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

fn per_render(f: &mut dyn FnMut(), n: usize) -> f64 {
    f();
    let t = Instant::now();
    for _ in 0..n {
        f();
    }
    t.elapsed().as_secs_f64() / n as f64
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
    group.finish();
    c.final_summary();

    // The ratio over the whole route, measured once more outside criterion.
    let mut j = 0;
    let column = per_render(
        &mut || {
            j = (j + 1) % poses.len();
            camera.render(physics, &|k| colours.colour(k), poses[j], &mut frame);
        },
        20 * poses.len(),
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
        poses.len(),
    );
    println!(
        "route of {} poses: column {:.1} us, per-pixel reference {:.1} us per frame: {:.1}x faster",
        poses.len(),
        column * 1e6,
        reference * 1e6,
        reference / column
    );
}

fn ctx<'a>(env: &'a Env, scenario: &'a Scenario) -> PolicyContext<'a> {
    PolicyContext {
        truth: env.truth(),
        map: env.floor_map(),
        scenario,
        streams: env.streams(),
    }
}
