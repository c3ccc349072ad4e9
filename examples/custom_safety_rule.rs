//! A new safety rule as a plugin: a speed zone that caps the robot's speed to 0.15 m/s while a
//! person is within 1.5 m of it. A rule runs in `SimSystems::Arbitrate`, after the policy has
//! proposed its command and before the drive applies it, and overrides the command through the
//! robot's `CommandOverride`; it counts its interventions as episode metrics, which `shopfloor
//! eval` writes to episodes.csv (name them in the experiment's `metrics` to get own columns).
//!
//! Combined with the safety crate's arbiter, which also writes `CommandOverride`, order the rule
//! against the arbiter's system set (`.after(...)`): the schedule refuses ambiguous writers.
//!
//! Run it with `cargo run --example custom_safety_rule`.

use shopfloor::core::components::{CommandOverride, Person, ProposedCommand, SimClock};
use shopfloor::core::episode::run_episode;
use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::prelude::*;

/// The speed zone's settings.
#[derive(Debug, Clone, Copy)]
struct SpeedZonePlugin {
    /// Distance between the robot's and a person's centres that triggers the zone, metres.
    radius: f64,
    /// Speed cap inside the zone, m/s.
    max_speed: f64,
}

impl Plugin for SpeedZonePlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let rule = *self;
        sim.add_systems(
            SimSystems::Arbitrate,
            move |clock: Res<SimClock>,
                  mut metrics: ResMut<EpisodeMetrics>,
                  people: Query<&Pose2, (With<Person>, Without<Robot>)>,
                  mut robot: Query<
                (&Pose2, &ProposedCommand, &mut CommandOverride),
                With<Robot>,
            >| {
                for (pose, proposed, mut over) in &mut robot {
                    let near = people
                        .iter()
                        .any(|p| (p.position() - pose.position()).norm() < rule.radius);
                    if near && proposed.v.abs() > rule.max_speed {
                        let scale = rule.max_speed / proposed.v.abs();
                        // Keep the curvature: scale both velocities.
                        over.0 = Some((proposed.v * scale, proposed.w * scale));
                        metrics.add("speed_zone.interventions", 1.0);
                        metrics.add("speed_zone.time_s", clock.control_period);
                    }
                }
            },
        );
    }

    fn name(&self) -> &str {
        "speed_zone"
    }
}

fn main() {
    let scenario = Scenario::bundled("factory_people").expect("bundled");
    let zone = SpeedZonePlugin {
        radius: 1.5,
        max_speed: 0.15,
    };
    for (label, plugins) in [
        (
            "without the zone",
            PluginSet::new().with(TruthObservationPlugin),
        ),
        (
            "with the zone",
            PluginSet::new().with(TruthObservationPlugin).with(zone),
        ),
    ] {
        let mut env = plugins.build(scenario.clone()).expect("a world");
        let mut policy = ScriptedPolicy::default();
        let mut person_hits = 0;
        let mut interventions = 0.0;
        for seed in 0..10 {
            let r = run_episode(&mut env, &mut policy, seed, 0, false, &mut ())
                .expect("the episode runs");
            person_hits += usize::from(r.outcome == Outcome::Collision(CollisionKind::Person));
            interventions += r
                .metrics
                .get("speed_zone.interventions")
                .copied()
                .unwrap_or(0.0);
        }
        println!("{label}: {person_hits}/10 episodes hit a person, {interventions} interventions");
    }
}
