//! A new safety rule as a plugin: a speed zone that caps the robot's speed to 0.15 m/s while a
//! person is within 1.5 m of it, running beside the shipped arbiter (here with the oracle
//! detector). A rule adds its system to `SafetySystems::Decide` (inside `SimSystems::Arbitrate`,
//! after the policy has proposed its command and before the drive applies it) and pushes a
//! request into the robot's `SafetyRequests`; the core combines every rule's request, the most
//! restrictive (slowest) winning, so the arbiter's stop beats the zone's slow-down. It counts its
//! interventions as episode metrics, which `shopfloor eval` writes to episodes.csv (name them in
//! the experiment's `metrics` to get own columns).
//!
//! Run it with `cargo run --release --example custom_safety_rule`.

use shopfloor::core::components::{Person, ProposedCommand, SafetyRequests, SimClock};
use shopfloor::core::episode::run_episode;
use shopfloor::core::external::bevy_ecs::prelude::*;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::SafetyMode;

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
        sim.add_safety_systems(
            SafetySystems::Decide,
            move |clock: Res<SimClock>,
                  mut metrics: ResMut<EpisodeMetrics>,
                  people: Query<&Pose2, (With<Person>, Without<Robot>)>,
                  mut robot: Query<
                (&Pose2, &ProposedCommand, &mut SafetyRequests),
                With<Robot>,
            >| {
                for (pose, proposed, mut requests) in &mut robot {
                    let near = people
                        .iter()
                        .any(|p| (p.position() - pose.position()).norm() < rule.radius);
                    if near && proposed.v.abs() > rule.max_speed {
                        let scale = rule.max_speed / proposed.v.abs();
                        // Keep the curvature: scale both velocities.
                        requests.push("speed_zone", proposed.v * scale, proposed.w * scale);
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
    let mut scenario = Scenario::bundled("factory_people").expect("bundled");
    scenario.safety.mode = SafetyMode::Oracle;
    let zone = SpeedZonePlugin {
        radius: 1.5,
        max_speed: 0.15,
    };
    for (label, plugins) in [
        ("the arbiter alone", shopfloor::default_plugins()),
        (
            "the arbiter and the zone",
            shopfloor::default_plugins().with(zone),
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
