//! The shipped late-fusion policy (`assets/policy_late.safetensors` + `assets/policy_late.json`,
//! produced by the command in docs/learning.md): it loads on a fresh checkout, matches the
//! bundled factory scenario and the standard plugins' observation, and passes the mission
//! greedily about as often as its documented evaluation says (98 of the 100 episodes of seed
//! 1000003), through both the batched evaluator and the `Policy` trait.

use std::path::PathBuf;

use shopfloor_core::episode::run_episode;
use shopfloor_core::mission::Outcome;
use shopfloor_core::scenario::Scenario;
use shopfloor_learn::CheckpointPolicy;
use shopfloor_learn::evaluate::greedy_evaluate;

/// The documented test seed; its first 8 episodes are part of the reported 98/100.
const SEED: u64 = 1_000_003;
const EPISODES: u64 = 8;

fn asset() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/policy_late.safetensors")
}

#[test]
fn shipped_policy_is_compatible_with_factory() {
    let policy = CheckpointPolicy::load(asset()).expect("the shipped policy loads");
    let scenario = Scenario::bundled("factory").unwrap();
    assert_eq!(policy.meta().scenario.name, "factory");
    assert_eq!(
        policy.meta().scenario.hash,
        scenario.content_hash(),
        "factory.ron changed since the policy was trained: retrain it (docs/learning.md)"
    );
    assert_eq!(policy.net().spec().fusion, "late");
    let env = shopfloor::standard_plugins().build(scenario).unwrap();
    policy
        .check_compatible(&env)
        .expect("same observation and actions");
}

#[test]
fn shipped_policy_passes_most_factory_episodes() {
    let mut policy = CheckpointPolicy::load(asset()).unwrap();
    let plugins = shopfloor::standard_plugins();
    let scenario = Scenario::bundled("factory").unwrap();
    let mut envs: Vec<_> = (0..2)
        .map(|_| plugins.build(scenario.clone()).unwrap())
        .collect();
    let results = greedy_evaluate(policy.net(), &mut envs, None, SEED, EPISODES).unwrap();
    let successes = results
        .iter()
        .filter(|r| r.outcome == Outcome::Success)
        .count();
    let gates = results.iter().map(|r| r.gates_passed as f64).sum::<f64>() / EPISODES as f64;
    assert!(
        successes + 1 >= EPISODES as usize && gates >= 3.5,
        "{successes} of {EPISODES} greedy episodes succeeded, {gates:.2} gates on average: {:?}",
        results
            .iter()
            .map(|r| (r.outcome, r.gates_passed))
            .collect::<Vec<_>>()
    );

    // The `Policy` implementation (what `shopfloor run --policy checkpoint:...` drives) acts
    // exactly like the batched evaluator.
    let one = run_episode(&mut envs[0], &mut policy, SEED, 0, false, &mut ()).unwrap();
    assert_eq!(one.outcome, results[0].outcome);
    assert_eq!(one.steps, results[0].steps);
    assert_eq!(one.reward, results[0].reward);
}

#[test]
fn shipped_policy_rewrites_to_the_same_bytes() {
    // The checkpoint container writes today exactly what wrote the asset: read it, write it
    // back, compare the safetensors file and its JSON sidecar byte for byte.
    use shopfloor_learn::checkpoint;
    let ck = checkpoint::read(&asset()).unwrap();
    let mut tensors: Vec<_> = ck
        .tensors
        .iter()
        .map(|(name, (shape, data))| (name.clone(), shape.clone(), data.clone()))
        .collect();
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("policy_late.safetensors");
    checkpoint::write(&out, &ck.meta, &tensors).unwrap();
    assert!(
        std::fs::read(&out).unwrap() == std::fs::read(asset()).unwrap(),
        "the rewritten policy checkpoint differs from assets/policy_late.safetensors"
    );
    assert_eq!(
        std::fs::read_to_string(checkpoint::sidecar(&out)).unwrap(),
        std::fs::read_to_string(asset().with_extension("json")).unwrap(),
        "the rewritten sidecar differs from assets/policy_late.json"
    );
}

/// Loads a shipped generalist, checks it is an ensemble of `networks` members (three training
/// seeds' best parameters, and for the first generalist their last ones too) carrying the
/// observation of `trained_on`, adopts that observation into
/// factory.ron (which sets none and was in neither generalist's training) and runs the first
/// episodes of the held-out seeds greedily: every one must succeed (300 of 300 in
/// experiments/generalization.ron, docs/learning.md "The generalist").
fn generalist_passes_factory(asset: &str, trained_on: &str, networks: usize) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(asset);
    let policy = CheckpointPolicy::load(&path).expect("the shipped generalist loads");
    assert_eq!(policy.networks(), networks, "the ensemble's members");
    let trained = Scenario::bundled(trained_on).unwrap();
    assert_eq!(
        policy.meta().observation.spec.as_ref(),
        Some(&trained.observation)
    );
    let mut factory = Scenario::bundled("factory").unwrap();
    assert!(policy.meta().observation.adopt_into(&mut factory));
    let mut env = shopfloor::default_plugins().build(factory).unwrap();
    policy.check_compatible(&env).unwrap();
    let mut policy = policy;
    for e in 0..4 {
        let r = run_episode(&mut env, &mut policy, 3_000_000 + e, 0, false, &mut ()).unwrap();
        assert_eq!(r.outcome, Outcome::Success, "seed {}", 3_000_000 + e);
    }
}

/// The shipped route-guided generalist (`assets/policy_general.safetensors`, trained on
/// mixed.ron's halls and warehouses, route fields in its observation).
#[test]
fn shipped_generalist_adopts_its_observation_and_passes_factory() {
    generalist_passes_factory("assets/policy_general.safetensors", "mixed", 3);
}

/// The first generalist (`assets/policy_general_v1.safetensors`, procedural halls only, no
/// route fields) keeps loading and driving with the observation it was trained on.
#[test]
fn first_generalist_still_loads_and_passes_factory() {
    generalist_passes_factory("assets/policy_general_v1.safetensors", "procedural", 6);
}
