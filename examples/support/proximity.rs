//! The proximity sensor of `examples/custom_sensor.rs`, shared with `examples/custom_cli.rs`:
//! a noisy distance to the nearest solid, from its own seeded stream, with its settings read
//! from the scenario's `plugins: {"proximity": (noise_std: ..)}` section. Not an example of its
//! own (cargo builds only `examples/*.rs` and `examples/*/main.rs` as examples).

use rand::RngExt;
use serde::{Deserialize, Serialize};
use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::prelude::*;
use shopfloor::core::rng::SimRng;
use shopfloor_sensors::SensorSystems;

/// The sensor's settings: the scenario's section `plugins: {"proximity": (..)}`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProximitySettings {
    /// Standard deviation of the reading's noise, metres (default 0.02).
    #[serde(default = "default_noise")]
    pub noise_std: f64,
}

fn default_noise() -> f64 {
    0.02
}

impl Default for ProximitySettings {
    fn default() -> Self {
        Self {
            noise_std: default_noise(),
        }
    }
}

impl ScenarioSection for ProximitySettings {
    const NAME: &'static str = "proximity";

    fn validate(&self) -> Vec<shopfloor::core::scenario::Issue> {
        shopfloor::core::scenario::range_issue("noise_std", self.noise_std, 0.0, 1.0)
            .into_iter()
            .collect()
    }
}

/// The sensor; its settings come from the scenario.
#[derive(Debug, Clone, Copy)]
pub struct ProximityPlugin;

/// The latest reading, on the robot entity.
#[derive(Debug, Clone, Copy, Default, Component)]
pub struct Proximity {
    /// Measured distance to the nearest solid's surface, metres.
    pub distance: f64,
}

/// The sensor's own random stream, reseeded every episode.
#[derive(Resource)]
struct ProximityRng(SimRng);

impl Plugin for ProximityPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        // The scenario's section (its default when the file leaves it out), checked.
        let settings: ProximitySettings = sim.section();
        // Resources first: the noise stream (reseeded at every reset) and the component.
        sim.insert_resource(ProximityRng(shopfloor::core::rng::derive_rng(
            0, 0, "unseeded",
        )));
        let robot = sim
            .world_mut()
            .query_filtered::<Entity, With<Robot>>()
            .single(sim.world())
            .expect("the core plugin spawns the robot");
        sim.world_mut()
            .entity_mut(robot)
            .insert(Proximity::default());
        // Then systems: reseed in `Init`, read in both `Perceive` phases (reset and tick).
        sim.add_reset_systems(ResetSystems::Init, reseed);
        let std = settings.noise_std;
        // Among the standard sensors it runs after GPS and the estimator, which also write the
        // episode's metrics (two systems of a phase that write the same data must be ordered:
        // docs/plugins.md, "Order"), and before the observation is assembled.
        sim.add_perceive_systems(move || {
            let read =
                move |map: Res<FloorMap>,
                      mut rng: ResMut<ProximityRng>,
                      mut metrics: ResMut<EpisodeMetrics>,
                      mut robot: Query<(&Pose2, &mut Proximity), With<Robot>>| {
                    for (pose, mut reading) in &mut robot {
                        // Box-Muller from the sensor's own stream.
                        let (u1, u2): (f64, f64) =
                            (rng.0.random::<f64>().max(1e-12), rng.0.random());
                        let noise =
                            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos() * std;
                        reading.distance = (map.clearance(pose.position()) + noise).max(0.0);
                        metrics.min("proximity.min_m", reading.distance);
                    }
                };
            SensorSystems::Estimate
                .after_phase(read)
                .before(SensorSystems::Assemble)
        });
    }

    fn name(&self) -> &str {
        "proximity"
    }
}

fn reseed(streams: Res<RngStreams>, mut rng: ResMut<ProximityRng>) {
    rng.0 = streams.stream("sensors.proximity");
}
