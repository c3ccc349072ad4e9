//! Scenario distributions (issue 14): a world is a function of (file, seed, episode), byte for
//! byte, in an environment, across `--jobs` and shards, and in replays; drawn worlds pass the
//! validation of hand-written ones and the scripted follower drives them; a distribution that
//! cannot be satisfied fails within seconds naming its fields; and a checkpoint that reads only
//! floor-independent fields runs on floors with another gate count.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use shopfloor::core::episode::run_episode;
use shopfloor::core::policy::ScriptedPolicy;
use shopfloor::core::scenario::{Scenario, VectorField, validate};
use shopfloor_eval::{BuiltinPolicies, RunOptions, Shard, load_experiment, replay};

fn procedural() -> Scenario {
    Scenario::bundled("procedural").unwrap()
}

/// The procedural halls without the camera work the checks do not need.
fn procedural_fast() -> Scenario {
    let mut s = procedural();
    s.sensors.camera.enabled = false;
    s.observation.image = false;
    s
}

#[test]
fn the_same_seed_and_episode_draw_the_same_world() {
    let s = procedural();
    let a = s.draw_world(5, 17).unwrap();
    assert_eq!(a.to_ron(), s.draw_world(5, 17).unwrap().to_ron());
    assert_eq!(
        a.content_hash(),
        s.draw_world(5, 17).unwrap().content_hash()
    );
    assert_ne!(a, s.draw_world(5, 18).unwrap());
    assert_ne!(a, s.draw_world(6, 17).unwrap());
    assert!(!a.is_distribution());
    // A drawn world written out loads back as the same plain scenario.
    let back = Scenario::from_ron_str(&a.to_ron(), "drawn").unwrap();
    assert_eq!(back, a);
}

#[test]
fn a_thousand_drawn_worlds_pass_validation() {
    let s = procedural();
    let mut counts = [0usize; 7];
    let started = Instant::now();
    for e in 0..1000 {
        let w = s.draw_world(s.seed, e).unwrap();
        let issues = validate(&w);
        assert!(issues.is_empty(), "episode {e}: {issues:?}");
        counts[w.gates.len()] += 1;
    }
    // Every station count of the range is drawn.
    assert!(counts[2..=6].iter().all(|&n| n > 100), "{counts:?}");
    assert_eq!(counts[0] + counts[1], 0);
    eprintln!(
        "1,000 worlds drawn and validated in {:.2} s",
        started.elapsed().as_secs_f64()
    );
}

/// Episode 39,456 of seed 1 draws six stations, and no hall of a whole budget of draws had room
/// for them: the episode gets a valid world of five instead of failing its reset.
#[test]
fn a_station_count_without_room_is_drawn_again_with_one_fewer() {
    let s = procedural();
    let w = s.draw_world(1, 39_456).unwrap();
    assert_eq!(w.gates.len(), 5);
    assert!(validate(&w).is_empty());
    assert_eq!(w, s.draw_world(1, 39_456).unwrap());
}

#[test]
fn the_scripted_follower_drives_drawn_worlds() {
    let s = procedural_fast();
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    let mut policy = ScriptedPolicy::default();
    let n = 200;
    let mut successes = 0;
    for e in 0..n {
        let r = run_episode(&mut env, &mut policy, 0, e, false, &mut ()).unwrap();
        successes += usize::from(r.success());
        assert_eq!(
            env.scenario().gates.len(),
            procedural().draw_world(0, e).unwrap().gates.len()
        );
    }
    // Measured 95% on 60 worlds; the follower's failures are tight turns beside walls and
    // machines, not worlds without a route (validation checks every route).
    assert!(successes * 100 >= 88 * n as usize, "{successes} of {n}");
}

#[test]
fn episodes_of_drawn_worlds_do_not_depend_on_the_order_they_run_in() {
    let plugins = shopfloor::default_plugins();
    let mut forward = plugins.build(procedural_fast()).unwrap();
    let mut backward = plugins.build(procedural_fast()).unwrap();
    let mut policy = ScriptedPolicy::default();
    let mut a = Vec::new();
    for e in 0..6 {
        a.push(run_episode(&mut forward, &mut policy, 3, e, true, &mut ()).unwrap());
    }
    for e in (0..6).rev() {
        let r = run_episode(&mut backward, &mut policy, 3, e, true, &mut ()).unwrap();
        assert_eq!(r, a[e as usize], "episode {e}");
    }
    // The environment reports the world of its episode, and the file it draws from.
    assert!(backward.distribution().is_some_and(|d| d.is_distribution()));
    assert_eq!(
        *backward.scenario(),
        procedural_fast().draw_world(3, 0).unwrap()
    );
}

/// Steps `env` through episode `(seed, episode)` with a fixed pattern of actions; every
/// observation (bits), reward, end flag and info, in order.
fn rollout(env: &mut shopfloor::core::Env, seed: u64, episode: u64) -> Vec<String> {
    let (obs, info) = env.reset_episode(seed, episode);
    let bits = |o: &shopfloor::core::observation::Observation| {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        for v in o.image.iter().chain(&o.vector) {
            std::hash::Hash::hash(&v.to_bits(), &mut h);
        }
        std::hash::Hasher::finish(&h)
    };
    let mut out = vec![format!("{:x} {info:?}", bits(obs))];
    for k in 0..400 {
        let s = env.step((k / 7 + k / 23) % 3).unwrap();
        out.push(format!(
            "{:x} {} {} {} {:?}",
            bits(s.observation),
            s.reward.to_bits(),
            s.terminated,
            s.truncated,
            s.info
        ));
        if s.terminated || s.truncated {
            break;
        }
    }
    out
}

/// An environment of a distribution refills one world for each new draw and keeps its
/// schedules; every episode must run as in an environment built afresh for that drawn world,
/// with people, the camera, the lidar rules and the navigation metrics on, and when a draw
/// changes which systems run (a world without people).
#[test]
fn a_refilled_world_runs_as_one_built_afresh() {
    let plugins = shopfloor::default_plugins();
    let mut walkers = Scenario::from_path("scenarios/procedural_people.ron").unwrap();
    walkers.sensors.camera.enabled = true;
    walkers.observation.image = true;
    walkers.people.appearance = Scenario::bundled("factory_people")
        .unwrap()
        .people
        .appearance;
    walkers.metrics.nav = true;
    let mut some_alone = Scenario::bundled("factory_people").unwrap();
    let mut variation: shopfloor::core::scenario::Variation =
        ron::from_str("(people: Some((0, 2)), obstacles: (shift_m: 0.3, drop: 0.2))").unwrap();
    variation.budget = 50;
    some_alone.variation = Some(variation);
    for (name, s, episodes) in [("walkers", walkers, 8), ("some alone", some_alone, 10)] {
        let mut refilled = plugins.build(s.clone()).unwrap();
        let mut counts = std::collections::BTreeSet::new();
        for e in 0..episodes {
            let world = s.draw_world(4, e).unwrap();
            counts.insert(world.people.count);
            let mut fresh = plugins.build(world).unwrap();
            let (a, b) = (rollout(&mut refilled, 4, e), rollout(&mut fresh, 4, e));
            if let Some(k) = (0..a.len().max(b.len())).find(|&k| a.get(k) != b.get(k)) {
                panic!(
                    "{name}, episode {e}, step {k}:\n refilled {:?}\n fresh    {:?}",
                    a.get(k),
                    b.get(k)
                );
            }
        }
        let made = refilled.world_rebuilds();
        assert!(made.refilled > 0, "{name}: {made:?}");
        if name == "some alone" {
            // Worlds without people run other systems: those are built from scratch.
            assert!(counts.contains(&0) && counts.len() > 1, "{counts:?}");
            assert!(made.built > 0, "{made:?}");
        } else {
            assert_eq!(made.built, 0);
        }
    }
}

const EXPERIMENT: &str = r#"(
    name: "drawn",
    seeds: List([0, 7]),
    episodes_per_seed: 3,
    arms: [
        (name: "scripted", scenario: "procedural", policy: "scripted"),
        (name: "random", scenario: "procedural", policy: "random"),
    ],
    plots: (trajectories: 4),
)"#;

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn jobs_and_shards_and_replays_agree_on_drawn_worlds() {
    let dir = tempfile::tempdir().unwrap();
    let exp = dir.path().join("drawn.ron");
    std::fs::write(&exp, EXPERIMENT).unwrap();
    let plugins = shopfloor::default_plugins();
    let prepared = load_experiment(&exp, &plugins, &BuiltinPolicies).unwrap();
    let opts = |out: &Path, jobs: usize, shard: Option<Shard>| RunOptions {
        jobs,
        out: out.to_path_buf(),
        resume: false,
        plots: shard.is_none(),
        shard,
        progress: false,
    };
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    shopfloor_eval::run(&prepared, &plugins, &opts(&one, 1, None)).unwrap();
    shopfloor_eval::run(&prepared, &plugins, &opts(&two, 2, None)).unwrap();
    for f in ["episodes.csv", "summary.json", "trajectories_scripted.png"] {
        assert_eq!(read(&one.join(f)), read(&two.join(f)), "{f}");
    }
    let mut sharded = Vec::new();
    for index in 0..2 {
        let out = dir.path().join(format!("shard{index}"));
        shopfloor_eval::run(
            &prepared,
            &plugins,
            &opts(&out, 2, Some(Shard { index, count: 2 })),
        )
        .unwrap();
        sharded.extend(
            shopfloor_eval::results::read_rows(&out.join("episodes.csv"), &prepared.plan.metrics)
                .unwrap(),
        );
    }
    let rows =
        shopfloor_eval::results::read_rows(&one.join("episodes.csv"), &prepared.plan.metrics)
            .unwrap();
    for row in &rows {
        let shard_row = sharded.iter().find(|r| r.key == row.key).unwrap();
        assert_eq!(
            shard_row.to_record(&prepared.plan.metrics),
            row.to_record(&prepared.plan.metrics)
        );
    }
    // A replay key rebuilds its episode's world.
    for row in rows.iter().filter(|r| r.key.episode == 2) {
        let r = replay(&row.key, &one, &plugins, &BuiltinPolicies, None).unwrap();
        assert_eq!(
            r.matches(),
            Some(true),
            "{}: {:?}",
            row.key,
            r.differences()
        );
    }
}

#[test]
fn an_unsatisfiable_distribution_exits_2_naming_its_fields() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("impossible.ron");
    std::fs::write(
        &path,
        "(floor: (perimeter: Some(())), generator: Some((hall: ((8.0, 8.0), (6.0, 6.0)), \
         stations: (6, 6), station_spacing: 4.0, budget: 40)))",
    )
    .unwrap();
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args(["scenario", "check"])
        .arg(&path)
        .output()
        .unwrap();
    let elapsed = started.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("generator.budget") && err.contains("40 draws"),
        "{err}"
    );
    assert!(err.contains("generator.station_spacing"), "{err}");
    assert!(elapsed < 5.0, "took {elapsed:.1} s");
    // Out-of-range numbers and an observation whose size would change are refused at once.
    let mut s = procedural();
    s.observation.vector.push(VectorField::NextGate);
    let issues = validate(&s);
    assert!(
        issues.iter().any(|i| i.field == "observation.vector"),
        "{issues:?}"
    );
    let mut s = procedural();
    s.generator.as_mut().unwrap().stations = (5, 2);
    assert!(validate(&s).iter().any(|i| i.field == "generator.stations"));
}

#[test]
fn sample_writes_the_drawn_world_as_a_plain_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("world.ron");
    let status = Command::new(env!("CARGO_BIN_EXE_shopfloor"))
        .args([
            "scenario",
            "sample",
            "procedural",
            "--seed",
            "4",
            "--episode",
            "9",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(status.status.success(), "{status:?}");
    let world = Scenario::from_path(&out).unwrap();
    assert_eq!(world, procedural().draw_world(4, 9).unwrap());
}

#[test]
fn a_checkpoint_of_floor_independent_fields_runs_on_other_gate_counts() {
    use shopfloor_eval::PolicySpec;
    use shopfloor_learn::config::{EvalConfig, TrainConfig};
    use shopfloor_learn::net::NetworkConfig;
    use shopfloor_learn::{FusionRegistry, TrainOptions, train};

    let dir = tempfile::tempdir().unwrap();
    let config = TrainConfig {
        fusion: "late".into(),
        total_steps: 300,
        learning_starts: 100,
        network: NetworkConfig {
            hidden: 16,
            vector_hidden: 8,
        },
        eval: EvalConfig {
            every_steps: 300,
            episodes: 1,
            seed: 5,
            final_episodes: 1,
            validation_seed: 6,
            keep_best: false,
        },
        ..TrainConfig::default()
    };
    let plugins = shopfloor::default_plugins();
    train(
        &procedural_fast(),
        &plugins,
        &config,
        &FusionRegistry::builtin(),
        &TrainOptions::new(dir.path()),
    )
    .unwrap();
    let spec = PolicySpec::Checkpoint(
        dir.path()
            .join("checkpoint.safetensors")
            .display()
            .to_string(),
    );
    // Plain files that set no observation adopt the checkpoint's, whatever their gate count.
    for gates in [4, 2] {
        let mut s = Scenario::bundled("factory").unwrap();
        s.gates.truncate(gates);
        assert!(spec.adopt_observation(&mut s, Path::new(".")).unwrap());
        assert_eq!(s.observation, procedural_fast().observation);
        let mut env = plugins.build(s).unwrap();
        assert_eq!(env.scenario().gates.len(), gates);
        let mut policy = spec.load_for(&env).unwrap();
        let r = run_episode(&mut env, policy.as_mut(), 0, 0, false, &mut ()).unwrap();
        assert!(r.steps > 0);
    }
    // A file with its own observation keeps it, and the mismatch names the fields.
    let mut s = Scenario::bundled("factory_lidar").unwrap();
    assert!(!spec.adopt_observation(&mut s, Path::new(".")).unwrap());
    let env = plugins.build(s).unwrap();
    let err = spec.load_for(&env).err().unwrap();
    assert!(
        matches!(err, shopfloor_eval::PolicyError::Checkpoint(_)),
        "{err}"
    );
    let err = err.to_string();
    assert!(
        err.contains("gate_ahead.distance") && err.contains("next_gate.0"),
        "{err}"
    );
}

#[test]
fn the_range_fan_sees_walls_and_obstacles_around_the_robot() {
    use shopfloor::core::observation::ObservationLayout;
    let mut s = Scenario::bundled("factory").unwrap();
    s.sensors.camera.enabled = false;
    s.observation.image = false;
    s.observation.vector = vec![VectorField::named("RangeFan")];
    s.observation.pose_source = shopfloor::core::scenario::PoseSource::Truth;
    // Start facing the west wall 1.2 m away, the floor open to the east.
    s.robot.start = shopfloor::core::scenario::Start::Pose {
        position: (1.2, 7.0),
        heading_deg: 180.0,
    };
    s.obstacles.retain(|o| o.name != "rack west");
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    let names = env
        .world()
        .resource::<ObservationLayout>()
        .vector_names
        .clone();
    assert_eq!(names.len(), 32);
    assert_eq!(names[0], "range_fan.0");
    let (obs, _) = env.reset(Some(0));
    let v = obs.vector.clone();
    // Beam 16 points along the heading, at the wall 1.2 m off: 1.2 / 5 m. Beam 0 points
    // behind, into the open hall: the full 5 m.
    assert!((v[16] - 1.2 / 5.0).abs() < 0.01, "{v:?}");
    assert!(v[0] > 0.99, "{v:?}");
    assert!(v.iter().all(|x| (0.0..=1.0).contains(x)));
    // After a step the readings follow the robot.
    let step = env.step(0).unwrap();
    assert!(
        step.observation.vector[16] < v[16],
        "{:?}",
        step.observation.vector
    );
}

#[test]
fn a_distribution_built_with_changes_outside_plugins_fails_with_a_reason() {
    use shopfloor::core::schedule::{SimBuilder, SimSystems};
    // A system added on the builder itself would be lost when the next world is built.
    let mut sim = SimBuilder::new(procedural_fast());
    sim.add_systems(SimSystems::Record, || {});
    let err = sim.build().err().expect("refused").to_string();
    assert!(err.contains("inside a plugin's build"), "{err}");
    // The same system in a plugin is kept and replayed for every world.
    struct Recorder;
    impl shopfloor::core::Plugin for Recorder {
        fn build(&self, sim: &mut SimBuilder) {
            sim.add_systems(SimSystems::Record, || {});
        }
    }
    let mut sim = SimBuilder::new(procedural_fast());
    sim.add_plugin(shopfloor_sensors::SensorsPlugin)
        .add_plugin(Recorder);
    let mut env = sim.build().unwrap();
    env.reset_episode(0, 1);
    env.reset_episode(0, 2);
    assert_eq!(
        env.plugins().last().map(String::as_str),
        Some(std::any::type_name::<Recorder>())
    );
}

/// A plugin that refuses some drawn worlds (here: those with three stations) fails the reset of
/// those episodes with its message; the environment stays usable, and its next episodes run as
/// in environments built afresh.
#[test]
fn a_world_a_plugin_refuses_fails_its_reset_and_the_next_episodes_still_run() {
    use shopfloor::core::schedule::SimBuilder;
    struct NoThreeStations;
    impl shopfloor::core::Plugin for NoThreeStations {
        fn build(&self, sim: &mut SimBuilder) {
            if sim.scenario().gates.len() == 3 {
                sim.fail("three stations are refused");
            }
        }
    }
    let plugins = shopfloor::default_plugins().with(NoThreeStations);
    let s = procedural_fast();
    let gates = |e: u64| s.draw_world(0, e).unwrap().gates.len();
    let refused = (1..200)
        .find(|&e| gates(e) == 3)
        .expect("a world of three stations");
    let mut env = plugins.build(s.clone()).unwrap();
    let Err(err) = env.try_reset_episode(0, refused) else {
        panic!("episode {refused} was not refused");
    };
    assert!(err.to_string().contains("three stations"), "{err}");
    assert!(env.step(0).is_err());
    let next = (refused + 1..refused + 200)
        .find(|&e| gates(e) != 3)
        .unwrap();
    let mut fresh = plugins.build(s.draw_world(0, next).unwrap()).unwrap();
    assert_eq!(rollout(&mut env, 0, next), rollout(&mut fresh, 0, next));
}
