//! The baseline policies on the paper's mission: the scripted gate follower proves factory.ron
//! solvable (at least 95 of 100 seeded episodes), and random actions almost never solve it.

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
    assert!(err.contains("sensors.lidar"), "{err}");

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
