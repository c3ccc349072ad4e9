//! The baseline policies on the paper's mission: the scripted gate follower proves factory.ron
//! solvable (at least 95 of 100 seeded episodes), and random actions almost never solve it; the
//! follower drives every world validation accepts (drawn halls and warehouses, every bundled and
//! held-out scenario, real ROS maps among them); the DWA baseline drives the factory too.

use shopfloor::core::episode::run_episode;
use shopfloor::core::policy::{Policy, RandomPolicy, ScriptedPolicy};
use shopfloor::core::scenario::Scenario;

fn successes(policy: &mut dyn Policy, scenario: &str, episodes: u64) -> (usize, Vec<String>) {
    let s = Scenario::bundled(scenario).unwrap();
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    let mut ok = 0;
    let mut failures = Vec::new();
    for e in 0..episodes {
        let r = run_episode(&mut env, policy, 0, e, false, &mut ()).unwrap();
        if r.success() {
            ok += 1;
        } else {
            failures.push(format!(
                "episode {e}: {} after {} gates",
                r.outcome.label(),
                r.gates_passed
            ));
        }
    }
    (ok, failures)
}

#[test]
fn scripted_solves_factory() {
    let (ok, failures) = successes(&mut ScriptedPolicy::default(), "factory", 100);
    assert!(ok >= 95, "scripted succeeded in {ok}/100: {failures:?}");
}

/// The follower's episode on `s` (people left out: it drives the static world's route and does
/// not avoid anyone), as a failure description when it fails.
fn follower_fails(s: &Scenario, seed: u64, episode: u64) -> Option<String> {
    let mut s = s.clone();
    s.people.count = 0;
    s.people.routes.clear();
    s.people.flows.clear();
    if let Some(v) = &mut s.variation {
        v.people = None;
    }
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    let r = run_episode(
        &mut env,
        &mut ScriptedPolicy::default(),
        seed,
        episode,
        false,
        &mut (),
    )
    .unwrap();
    (!r.success()).then(|| {
        format!(
            "{} seed {seed} episode {episode}: {} after {} gates, {} steps",
            env.scenario().name,
            r.outcome.label(),
            r.gates_passed,
            r.steps
        )
    })
}

/// On every world the validation accepts, the scripted follower succeeds: drawn worlds of the
/// bundled distributions (halls and warehouses up to 60 x 100 m), every bundled scenario and
/// every held-out floor, the four real ROS maps among them. (The same over 1,000 drawn worlds of
/// each distribution and seed: `shopfloor run procedural --policy scripted --episodes 1000`,
/// docs/scenario.md.)
#[test]
fn the_scripted_follower_drives_every_world_validation_accepts() {
    let mut failures = Vec::new();
    for (name, episodes) in [("procedural", 40), ("warehouse", 12)] {
        let s = Scenario::bundled(name).unwrap();
        failures.extend((0..episodes).filter_map(|e| follower_fails(&s, 11, e)));
    }
    for (name, _) in shopfloor::core::scenario::BUNDLED {
        let s = Scenario::bundled(name).unwrap();
        failures.extend(follower_fails(&s, 3, 0));
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/held_out");
    let mut files: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .chain(std::fs::read_dir(root.join("real_maps")).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    assert!(files.len() >= 7, "{files:?}");
    for f in files {
        let s = Scenario::from_path(&f).unwrap();
        failures.extend(follower_fails(&s, 3, 0));
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn dwa_drives_the_factory_mission() {
    use shopfloor_eval::spec::PolicySpec;
    let s = Scenario::bundled("factory").unwrap();
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    let mut dwa = "dwa".parse::<PolicySpec>().unwrap().load_for(&env).unwrap();
    let ok = (0..10)
        .filter(|&e| {
            run_episode(&mut env, dwa.as_mut(), 0, e, false, &mut ())
                .unwrap()
                .success()
        })
        .count();
    assert!(ok >= 9, "dwa succeeded in {ok}/10");
}

#[test]
fn random_rarely_solves_factory() {
    let (ok, _) = successes(&mut RandomPolicy::default(), "factory", 100);
    assert!(ok < 5, "random succeeded in {ok}/100");
}

/// The classical crowd-navigation baseline reading perceived people (`orca:perceived`): it needs
/// the lidar's people tracker, and with it it avoids the people it perceives, paired on the same
/// seeds against the scripted follower, which drives through them (factory_people, three blind
/// walkers, 20 episodes): at most two thirds of the scripted follower's person collisions.
/// Measured when written: scripted 10, orca:perceived 6 (40 episodes: 20 against 12).
#[test]
fn orca_perceived_needs_the_lidar_and_avoids_the_people_it_tracks() {
    use shopfloor::core::components::CollisionKind;
    use shopfloor_eval::spec::PolicySpec;

    let spec: PolicySpec = "orca:perceived".parse().unwrap();
    let blind = shopfloor::default_plugins()
        .build(Scenario::bundled("factory_people").unwrap())
        .unwrap();
    let err = spec.load_for(&blind).err().expect("no lidar, no tracks");
    assert!(
        matches!(err, shopfloor_eval::PolicyError::Unfit(_))
            && err.to_string().contains("sensors.lidar"),
        "{err}"
    );

    let mut s = Scenario::bundled("factory_people").unwrap();
    s.sensors.lidar = Some(Default::default());
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    let mut perceived = spec.load_for(&env).unwrap();
    assert_eq!(perceived.name(), "orca:perceived");
    let mut person_collisions = |policy: &mut dyn Policy| {
        (0..20)
            .filter(|&e| {
                let r = run_episode(&mut env, policy, 0, e, false, &mut ()).unwrap();
                r.collision.is_some_and(|c| c.kind == CollisionKind::Person)
            })
            .count()
    };
    let orca = person_collisions(perceived.as_mut());
    let scripted = person_collisions(&mut ScriptedPolicy::default());
    eprintln!("person collisions in 20 episodes: scripted {scripted}, orca:perceived {orca}");
    assert!(
        orca * 3 <= scripted * 2,
        "orca:perceived {orca} vs scripted {scripted} person collisions"
    );
}
