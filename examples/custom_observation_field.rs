//! A new observation field from a plugin, and a policy trained on it. The plugin registers
//! `Clearance` (the distance from the robot to the nearest wall, obstacle or post, / 2 m, in
//! `[0, 1]`) with `SimBuilder::register_observation_field`, exactly as the built-in fields are
//! registered; a scenario then lists it in `observation.vector` like any other. The example
//! prints the layout, shows the build error of a world without the plugin, trains the small
//! `mlp` network of `custom_fusion` with Double DQN on `[GateRange, Clearance]` in the one-gate
//! corridor for a short budget, and checks that the checkpoint records the field's element
//! names.
//!
//! Run: `cargo run --release --example custom_observation_field`

#[path = "support/mlp.rs"]
mod mlp;

use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::observation::{FieldElement, ObservationField, VectorReadings};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::VectorField;
use shopfloor_eval::PolicyResolver;
use shopfloor_learn::config::{
    EvalConfig, Exploration, OptimizerConfig, TargetUpdate, TrainConfig,
};
use shopfloor_learn::net::NetworkConfig;
use shopfloor_learn::{CheckpointPolicy, TrainOptions, train};

/// The field's name, as scenario files write it.
const CLEARANCE: VectorField = VectorField::named("Clearance");

/// Metres of clearance that read as 1.
const CLEARANCE_SCALE: f64 = 2.0;

/// Adds the `Clearance` field: one value, `clearance`, computed from the observed pose (so it
/// follows `observation.pose_source` like the built-in pose fields).
struct ClearanceFieldPlugin;

impl Plugin for ClearanceFieldPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        sim.register_observation_field(ObservationField::new(
            CLEARANCE,
            // One element whatever the scenario; an empty suffix names it `clearance`.
            |_: &Scenario| vec![FieldElement::new("", 0.0, 1.0)],
            // The fill system writes the field's slice of the vector; it runs after the
            // assembler wrote the readings, in the order the scenario lists the fields.
            |slot| {
                move |map: Res<FloorMap>,
                      readings: Res<VectorReadings>,
                      mut obs: ResMut<Observation>| {
                    let metres = map.clearance(readings.pose.position());
                    slot.values_mut(&mut obs)[0] =
                        (metres / CLEARANCE_SCALE).clamp(0.0, 1.0) as f32;
                }
            },
        ));
    }

    fn name(&self) -> &str {
        "clearance_field"
    }
}

fn main() -> anyhow::Result<()> {
    // SAFETY: first thing in main, before any thread exists.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };

    let mut scenario = Scenario::bundled("corridor")?;
    scenario.observation.vector = vec![VectorField::GateRange, CLEARANCE];

    // Without the plugin the name is unknown, and the build says which entry and what is known.
    let without = PluginSet::new().with(TruthObservationPlugin);
    let err = without
        .build(scenario.clone())
        .err()
        .expect("unknown field");
    println!("without the plugin: {err}");

    let plugins = PluginSet::new()
        .with(TruthObservationPlugin)
        .with(ClearanceFieldPlugin);
    let mut env = plugins.build(scenario.clone())?;
    let layout = env.world().resource::<ObservationLayout>().clone();
    for (name, (low, high)) in layout.vector_names.iter().zip(&layout.vector_bounds) {
        println!("  {name:<22} [{low}, {high}]");
    }
    let (obs, _) = env.reset(Some(1));
    println!("first vector: {:?}", obs.vector);

    // The `mlp` network of examples/custom_fusion.rs (two ReLU layers on the vector), from the
    // resolver that hands it to every command of a binary.
    let registry = mlp::WithMlp.fusions();
    let cfg = TrainConfig {
        fusion: "mlp".into(),
        total_steps: 1_500,
        network: NetworkConfig {
            hidden: 32,
            vector_hidden: 16,
        },
        gamma: 0.95,
        optimizer: OptimizerConfig {
            lr: 1e-3,
            ..Default::default()
        },
        learning_starts: 200,
        train_freq: 1,
        target_update: TargetUpdate::Hard { period: 200 },
        exploration: Exploration {
            decay_steps: 1_000,
            ..Default::default()
        },
        eval: EvalConfig {
            every_steps: 500,
            episodes: 5,
            seed: 77,
            final_episodes: 20,
            ..EvalConfig::default()
        },
        checkpoint_every: 0,
        ..TrainConfig::default()
    };
    let run_dir = tempfile::Builder::new()
        .prefix("shopfloor-custom-observation-field-")
        .tempdir()?;
    let out = run_dir.path().to_path_buf();
    let summary = train(
        &scenario,
        &plugins,
        &cfg,
        &registry,
        &TrainOptions::new(&out),
    )?;
    let eval = summary.final_eval.expect("final evaluation configured");
    println!(
        "mlp on [GateRange, Clearance]: {} steps, {} updates, greedy success {:.0}% over {} episodes",
        summary.env_steps,
        summary.updates,
        eval.success_rate * 100.0,
        eval.episodes
    );

    // The checkpoint records the vector's element names; a world without the field is refused.
    let policy = CheckpointPolicy::load_with(&out, &registry)?;
    assert_eq!(
        policy.meta().observation.vector_names,
        layout.vector_names,
        "the checkpoint records the plugin's field"
    );
    policy.check_compatible(&env)?;
    let mut plain = scenario.clone();
    plain.observation.vector = vec![VectorField::GateRange];
    let mismatch = policy
        .check_compatible(&without.build(plain)?)
        .expect_err("a world without the field");
    println!("loaded into a world without the field: {mismatch}");
    Ok(())
}
