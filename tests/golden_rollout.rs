//! Golden rollouts, in Avian's manner: a fixed action sequence on every bundled scenario, with
//! the standard plugins, hashed step by step (the robot's pose and velocity, every person's
//! pose, reward, termination, the observation vector and image). A change of dynamics, sensors,
//! people, reward or observation changes the hash; the failure says how to accept it on purpose.
//!
//! And the schedules have zero ambiguities: every bundled scenario builds with every plugin and
//! safety mode, while a deliberately ambiguous plugin is refused (so the check is live).

use bevy_ecs::prelude::*;
use shopfloor::core::components::Person;
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::{BUNDLED, SafetyMode};

/// Steps per scenario; episodes that end early are followed by the next seed's.
const STEPS: usize = 240;

/// The expected hash of each bundled scenario's rollout.
const GOLDEN: &[(&str, u64)] = &[
    ("factory", 0xf9e7_8501_0299_8243),
    ("factory_people", 0x2f64_77d8_057f_eac8),
    ("corridor", 0x9a70_6ca7_c115_0a6a),
    ("factory_lidar", 0x7d24_3ffa_8c64_937a),
    ("procedural", 0x1d01_5805_6ed3_00b5),
    ("warehouse", 0x15b9_2988_c406_06ac),
    ("mixed", 0xb8d5_2069_c890_6b7f),
    ("shift_change_flows", 0x63e6_30f3_c206_70ca),
    ("shift_change_groups", 0x018a_21d8_b28f_787a),
];

/// FNV-1a, 64 bit: a stable hash that needs no dependency.
struct Fnv(u64);

impl Fnv {
    fn bytes(&mut self, b: &[u8]) {
        for x in b {
            self.0 ^= u64::from(*x);
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }
    fn f64(&mut self, v: f64) {
        self.bytes(&v.to_bits().to_le_bytes());
    }
    fn f32s(&mut self, v: &[f32]) {
        for x in v {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
}

fn people_poses(env: &mut Env) -> Vec<(usize, Pose2)> {
    let world = env.world_mut();
    let mut q = world.query::<(&Person, &Pose2)>();
    let mut v: Vec<(usize, Pose2)> = q.iter(world).map(|(p, pose)| (p.index, *pose)).collect();
    v.sort_by_key(|(i, _)| *i);
    v
}

fn rollout_hash(name: &str) -> u64 {
    let scenario = Scenario::bundled(name).unwrap();
    let actions = scenario.actions.len();
    let mut env = shopfloor::default_plugins().build(scenario).unwrap();
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let mut seed = 11;
    env.reset(Some(seed));
    for step in 0..STEPS {
        // A fixed, varied action sequence: runs of each action of uneven length.
        let action = (step / 7 + step / 23) % actions;
        let s = env.step(action).unwrap();
        h.f64(s.reward);
        h.bytes(&[u8::from(s.terminated), u8::from(s.truncated)]);
        h.f32s(&s.observation.vector);
        h.f32s(&s.observation.image);
        let done = s.terminated || s.truncated;
        let truth = env.truth();
        for v in [
            truth.pose.x,
            truth.pose.y,
            truth.pose.theta,
            truth.velocity.0,
            truth.velocity.1,
        ] {
            h.f64(v);
        }
        for (i, p) in people_poses(&mut env) {
            h.bytes(&i.to_le_bytes());
            h.f64(p.x);
            h.f64(p.y);
            h.f64(p.theta);
        }
        if done {
            seed += 1;
            env.reset(Some(seed));
        }
    }
    h.0
}

#[test]
fn every_bundled_scenario_has_a_golden_rollout() {
    let names: Vec<&str> = BUNDLED.iter().map(|(n, _)| *n).collect();
    let golden: Vec<&str> = GOLDEN.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        names, golden,
        "add a GOLDEN entry for each bundled scenario (tests/golden_rollout.rs)"
    );
}

#[test]
fn bundled_scenarios_roll_out_as_recorded() {
    let mut changed = Vec::new();
    for (name, want) in GOLDEN {
        let got = rollout_hash(name);
        if got != *want {
            changed.push(format!("(\"{name}\", {got:#018x}), // was {want:#018x}"));
        }
    }
    assert!(
        changed.is_empty(),
        "the rollout of a bundled scenario changed:\n  {}\n\
         If the change is intended (new dynamics, sensors, people, reward or observation), \
         replace those GOLDEN entries in tests/golden_rollout.rs with the lines above and \
         record the change in the scenario's version history (docs/scenario.md); otherwise \
         a change broke determinism or behaviour.",
        changed.join("\n  ")
    );
}

#[test]
fn the_same_rollout_twice_hashes_the_same() {
    assert_eq!(
        rollout_hash("factory_people"),
        rollout_hash("factory_people")
    );
}

/// A plugin whose two systems write the same component with no order between them.
struct AmbiguousPlugin;

impl Plugin for AmbiguousPlugin {
    fn build(&self, sim: &mut SimBuilder) {
        let a = |mut q: Query<&mut BodyVelocity, With<Robot>>| {
            for mut v in &mut q {
                v.v *= 1.0;
            }
        };
        let b = |mut q: Query<&mut BodyVelocity, With<Robot>>| {
            for mut v in &mut q {
                v.w *= 1.0;
            }
        };
        sim.add_systems(SimSystems::Record, a)
            .add_systems(SimSystems::Record, b);
    }
}

#[test]
fn schedules_have_zero_ambiguities() {
    for (name, _) in BUNDLED {
        for mode in [SafetyMode::Off, SafetyMode::Oracle] {
            let mut s = Scenario::bundled(name).unwrap();
            if mode != SafetyMode::Off {
                // The arbiter reads the camera.
                s.sensors.camera.enabled = true;
            }
            s.safety.mode = mode.clone();
            if let Err(e) = shopfloor::default_plugins().build(s) {
                panic!("{name} with safety {mode:?}: {e}");
            }
        }
    }
    let e = shopfloor::default_plugins()
        .with(AmbiguousPlugin)
        .build(Scenario::bundled("factory").unwrap())
        .err()
        .expect("ambiguous systems are a build error");
    assert!(e.to_string().contains("mbigu"), "{e}");
}
