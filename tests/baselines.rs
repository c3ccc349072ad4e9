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
