//! A new pedestrian model as a plugin: "pacer" people walk back and forth along a straight line
//! at a constant speed and turn around when they have walked `pace_m` metres (a model
//! parameter) or when something blocks them. The core still spawns and places the people and
//! its physics step keeps them out of walls and obstacles; a model only sets `PlanarVelocity`
//! in `SimSystems::Move`.
//!
//! Run it with `cargo run --example custom_pedestrian`.

use shopfloor::core::components::{Person, PlanarVelocity, SimClock};
use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::people::{kit, param};
use shopfloor::core::prelude::*;

/// Registers the `pacer` model.
#[derive(Debug, Clone, Copy, Default)]
struct PacerPlugin;

/// Per-person state of the model.
#[derive(Debug, Clone, Copy, Default, Component)]
struct Pace {
    /// Metres walked on the current leg.
    walked: f64,
    /// Whether the person moved on the last tick (to notice being blocked).
    moving: bool,
}

impl Plugin for PacerPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        // The walker kit registers the name (so scenarios may say `people: (model: "pacer")`)
        // and goes on only when the scenario walks people with it; the parameters are read per
        // tick below, so there is nothing to check here.
        if kit::set_up_model(sim, "pacer", |_| Ok::<_, String>(())).is_none() {
            return;
        }
        kit::attach_to_people::<Pace>(sim);
        sim.add_reset_systems(ResetSystems::Init, |mut q: Query<&mut Pace>| {
            for mut p in &mut q {
                *p = Pace::default();
            }
        });
        sim.add_systems(SimSystems::Move, pace);
    }

    fn name(&self) -> &str {
        "pacer"
    }
}

/// Walks along the heading the core gave each person at spawn; turns around at the end of a
/// leg or when the physics step stopped the person (velocity zeroed against a wall).
fn pace(
    scenario: Res<ScenarioConfig>,
    clock: Res<SimClock>,
    mut people: Query<(&mut Pose2, &mut PlanarVelocity, &mut Pace)>,
) {
    let cfg = &scenario.0.people;
    let leg = param(cfg, "pace_m", 4.0);
    let speed = 0.5 * (cfg.speed.0 + cfg.speed.1);
    let dt = clock.control_period;
    for (mut pose, mut vel, mut pace) in &mut people {
        let blocked = pace.moving && vel.x == 0.0 && vel.y == 0.0;
        if blocked || pace.walked >= leg {
            pose.theta = shopfloor::core::geometry::wrap_angle(pose.theta + std::f64::consts::PI);
            pace.walked = 0.0;
        }
        vel.x = speed * pose.theta.cos();
        vel.y = speed * pose.theta.sin();
        pace.walked += speed * dt;
        pace.moving = true;
    }
}

fn main() {
    let mut scenario = Scenario::bundled("factory_people").expect("bundled");
    scenario.people.model = "pacer".into();
    scenario.people.params.insert("pace_m".into(), 3.0);
    let plugins = PluginSet::new()
        .with(TruthObservationPlugin)
        .with(PacerPlugin);
    let mut env = plugins.build(scenario).expect("the model is registered");
    env.reset(Some(3));
    let start: Vec<Pose2> = people(&mut env);
    for _ in 0..50 {
        if env.step(1).expect("running").terminated {
            break;
        }
    }
    for (a, b) in start.iter().zip(people(&mut env)) {
        println!(
            "person from ({:.2}, {:.2}) to ({:.2}, {:.2})",
            a.x, a.y, b.x, b.y
        );
    }
}

fn people(env: &mut Env) -> Vec<Pose2> {
    env.world_mut()
        .query_filtered::<&Pose2, With<Person>>()
        .iter(env.world())
        .copied()
        .collect()
}
