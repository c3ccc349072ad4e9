//! Route-guided navigation's costs on the largest floors: building the inflated cost grid of a
//! drawn 60 x 100 m warehouse (0.1 m cells, 600,000 of them), planning a leg to the due gate and
//! the whole route through every gate on it, replanning from a point off the route (the
//! tracker's replan), and env steps on a real 30 x 50 m ROS map against factory.ron with the
//! same sensors (the scripted follower's recorded actions replayed, timing only `step`).
//! Targets (issue "Real floors at real scale"): a route ≤ 10 ms, a replan ≤ 1 ms, steps/s on
//! the map within 20% of factory.ron's.
//!
//! Run with `cargo bench --workspace --bench navigation`.

#[path = "support/replay.rs"]
mod replay;

use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput};
use replay::Replay;
use shopfloor::core::floor_map::FloorMap;
use shopfloor::core::geometry::Vec2;
use shopfloor::core::navigation::{CostGrid, Navigator, RouteTracker, forget_fixed_layers};
use shopfloor::core::policy::{Policy, PolicyContext, ScriptedPolicy};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::Warehouse;

/// A world of the bundled warehouse distribution at its largest size, 60 x 100 m.
fn largest_warehouse() -> Scenario {
    let mut s = Scenario::bundled("warehouse").expect("bundled warehouse");
    let g = s.generator.as_mut().expect("a generator");
    g.warehouse = Some(Warehouse {
        size: ((60.0, 60.0), (100.0, 100.0)),
        ..g.warehouse.clone().unwrap_or_default()
    });
    g.stations = (8, 8);
    s.draw_world(7, 0).expect("a 60 x 100 m warehouse draws")
}

/// The scripted follower's actions for episodes `0..n` of seed 0.
fn record_actions(env: &mut Env, n: u64) -> Vec<Vec<usize>> {
    let mut policy = ScriptedPolicy::default();
    (0..n)
        .map(|e| {
            env.reset_episode(0, e);
            policy.reset(&PolicyContext::from_env(env));
            let mut actions = Vec::new();
            while !env.is_done() {
                let a = policy.act(env.observation(), &PolicyContext::from_env(env));
                actions.push(a);
                env.step(a).expect("valid action");
            }
            actions
        })
        .collect()
}

fn main() {
    let world = largest_warehouse();
    let map = FloorMap::from_scenario(&world);
    let nav = Navigator::new(&map, &world).expect("the drawn world's gates route");
    let start = match world.robot.start {
        shopfloor::core::scenario::Start::Region { min, max, .. } => {
            Vec2::new((min.0 + max.0) / 2.0, (min.1 + max.1) / 2.0)
        }
        shopfloor::core::scenario::Start::Pose { position, .. } => {
            Vec2::new(position.0, position.1)
        }
    };
    let grid = nav.grid();
    println!(
        "warehouse {:.0} x {:.0} m: {} x {} cells of {} m, {} solids, {} gates, route {:.1} m",
        map.size.x,
        map.size.y,
        grid.width(),
        grid.height(),
        grid.resolution(),
        map.solids.len(),
        map.gates.len(),
        nav.route_length(start)
    );

    let mut c = Criterion::default().configure_from_args();
    let mut group = c.benchmark_group("navigation_60x100");
    group.sample_size(20);
    let inflation = Navigator::inflation(&world);
    // A world of a floor measured before (the drawn worlds of one scenario: only the posts
    // are measured anew), and the first world of a floor (everything measured).
    group.bench_function("cost_grid", |b| b.iter(|| CostGrid::new(&map, inflation)));
    group.bench_function("cost_grid_first_world", |b| {
        b.iter(|| {
            forget_fixed_layers();
            CostGrid::new(&map, inflation)
        })
    });
    group.bench_function("leg_to_first_gate", |b| {
        b.iter(|| nav.plan_leg(0, start).expect("a leg"))
    });
    group.bench_function("route_through_every_gate", |b| {
        b.iter(|| nav.route_length(start))
    });
    // A replan: the robot 1.5 m off its route, at ten places along it.
    let tracker = RouteTracker::start(&nav, start, 0, 0.0);
    let route = tracker.route().clone();
    let offsets: Vec<Vec2> = (1..=10)
        .map(|k| {
            let s = route.length() * k as f64 / 11.0;
            let d = route.direction_at(s);
            route.point_at(s) + Vec2::new(-d.y, d.x) * 1.5
        })
        .collect();
    group.bench_function("replan_off_route", |b| {
        let mut k = 0;
        b.iter(|| {
            let mut t = tracker.clone();
            k = (k + 1) % offsets.len();
            t.update(&nav, offsets[k], 0, 1.0, &[])
        })
    });
    group.finish();

    // Env steps on a real ROS map (the Nav2 warehouse, 30 x 50 m) and on factory.ron, both with
    // the default sensors and camera, replaying the scripted follower's episodes.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let real = Scenario::from_path(root.join("scenarios/held_out/real_maps/nav2_warehouse.ron"))
        .expect("the Nav2 warehouse scenario");
    let factory = Scenario::bundled("factory").expect("bundled factory");
    // A reset into the next episode of the real map: its world drawn and validated (gates and
    // start jittered), its route planned for the Auto step limit.
    let mut group = c.benchmark_group("reset_real_map");
    group.sample_size(20);
    let mut env = shopfloor::default_plugins()
        .build(real.clone())
        .expect("builds");
    let mut episode = 0;
    group.bench_function("nav2_warehouse_30x50", |b| {
        b.iter(|| {
            episode += 1;
            env.reset_episode(0, episode);
            env.is_done()
        })
    });
    group.finish();

    let mut group = c.benchmark_group("env_step_real_map");
    group.throughput(Throughput::Elements(1));
    // And both without the camera (the route-guided generalist's observation has no image).
    let no_camera = |mut s: Scenario| {
        s.sensors.camera.enabled = false;
        s.observation.image = false;
        s
    };
    let cases = [
        ("factory", factory.clone()),
        ("nav2_warehouse_30x50", real.clone()),
        ("factory_no_camera", no_camera(factory)),
        ("nav2_warehouse_30x50_no_camera", no_camera(real)),
    ];
    for (name, scenario) in cases {
        let mut env = shopfloor::default_plugins()
            .build(scenario)
            .expect("builds");
        let actions = record_actions(&mut env, 2);
        let mut replay = Replay::new(env, &actions);
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter_custom(|n| replay.timed_steps(n))
        });
    }
    group.finish();
    c.final_summary();
}
