//! A new sensor as a plugin, configured from the scenario file: a noisy proximity sensor that
//! reports the distance from the robot to the nearest wall, obstacle or post, draws its noise
//! from its own seeded stream (so turning it on changes nothing else in the episode), keeps its
//! reading in a component on the robot and reports the episode's closest approach as a metric.
//! Its settings are the scenario's section `plugins: {"proximity": (noise_std: 0.02)}`, so two
//! scenario files set it up differently, and a value out of range or a typo in the section is an
//! error that names the field (or the file, line and column).
//!
//! Run it with `cargo run --example custom_sensor`.

#[path = "support/proximity.rs"]
mod proximity;

use proximity::{Proximity, ProximityPlugin};
use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::prelude::*;

/// The bundled factory with the sensor's section set to `section`.
fn factory_with(section: &str) -> Scenario {
    let mut scenario = Scenario::bundled("factory").expect("bundled");
    scenario.plugins.insert(
        "proximity".into(),
        PluginSection::from_ron(section).expect("RON text"),
    );
    scenario
}

fn main() {
    // The section as a scenario file writes it; `to_ron` writes it back as it was.
    let scenario = factory_with("(noise_std: 0.02)");
    assert!(
        scenario
            .to_ron()
            .contains("\"proximity\": (noise_std: 0.02)")
    );
    let plugins = PluginSet::new()
        .with(TruthObservationPlugin)
        .with(ProximityPlugin);
    let mut env = plugins
        .build(scenario.clone())
        .expect("the plugins make a world");
    let mut policy = ScriptedPolicy::default();
    let with = shopfloor::core::episode::run_episode(&mut env, &mut policy, 7, 0, false, &mut ())
        .expect("the episode runs");
    let robot = env
        .world_mut()
        .query_filtered::<&Proximity, With<Robot>>()
        .single(env.world())
        .copied()
        .expect("one robot");
    println!(
        "noise 0.02 m: outcome {}, closest approach {:.3} m, last reading {:.3} m",
        with.outcome.label(),
        with.metrics["proximity.min_m"],
        robot.distance
    );

    // Another file, another setting: a noiseless sensor reads the true clearance.
    let mut exact = plugins
        .build(factory_with("(noise_std: 0.0)"))
        .expect("a world");
    let exact =
        shopfloor::core::episode::run_episode(&mut exact, &mut policy, 7, 0, false, &mut ())
            .expect("the episode runs");
    println!(
        "noise 0 m: closest approach {:.3} m",
        exact.metrics["proximity.min_m"]
    );

    // Bad settings are build errors that say where.
    for bad in ["(noise_std: 5.0)", "(noise_sd: 0.1)"] {
        let e = plugins.build(factory_with(bad)).err().expect("refused");
        println!("{bad}: {e}");
    }

    // The sensor's noise has its own stream: the episode is the same without the sensor.
    let mut plain = PluginSet::new()
        .with(TruthObservationPlugin)
        .build(Scenario::bundled("factory").expect("bundled"))
        .expect("a world");
    let without =
        shopfloor::core::episode::run_episode(&mut plain, &mut policy, 7, 0, false, &mut ())
            .expect("the episode runs");
    assert_eq!((with.steps, with.reward), (without.steps, without.reward));
    println!(
        "same episode without the sensor: {} steps, reward {:.3}",
        without.steps, without.reward
    );
}
