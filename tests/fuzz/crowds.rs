//! Target (h): crowds. Every bundled pedestrian model (`random_walk`, `worker`,
//! `social_force`, `orca`) with a drawn head count on a drawn floor of the corpus, stepped for
//! up to a few hundred control steps with random actions: no model may panic, stall or make an
//! observation or reward non-finite, however many people squeeze between the solids. A count
//! the floor cannot hold is refused by validation (an error, which is fine); only a panic, a
//! hang or a non-finite value fails the case. The ORCA solver's 3-D fallback panicked this way
//! (12 people in `factory_people`), found by hand before this target existed.

use proptest::prelude::*;
use proptest::sample::Index;
use shopfloor_core::scenario::Scenario;

use crate::corpus::SCENARIOS;
use crate::harness::fuzz;
use crate::scenario_struct::finite_observation;

/// The pedestrian models every standard build knows.
const MODELS: [&str; 4] = ["random_walk", "worker", "social_force", "orca"];

/// One case: which floor, which model, how many people, which episode, how many steps, and the
/// actions (cycled).
type Case = (Index, Index, u32, u64, u64, u32, Vec<usize>);

fn case((floor, model, count, seed, episode, steps, actions): Case) -> Result<(), String> {
    let (name, text) = &SCENARIOS[floor.index(SCENARIOS.len())];
    let mut s = Scenario::from_ron_str(text, name).map_err(|e| format!("{name}: {e}"))?;
    s.people.model = MODELS[model.index(MODELS.len())].to_string();
    s.people.count = count;
    let Ok(mut env) = shopfloor::standard_plugins().build(s) else {
        // Validation refused the crowd (too many for the floor, a model's parameters that do
        // not fit it): an error, as it should be.
        return Ok(());
    };
    let what = format!(
        "{name}, {} x {count}, seed {seed}, episode {episode}",
        MODELS[model.index(MODELS.len())]
    );
    env.reset_episode(seed, episode);
    finite_observation(env.observation(), &format!("{what}: reset"))?;
    let n = env.scenario().actions.len();
    for t in 0..steps as usize {
        if env.is_done() {
            break;
        }
        let a = actions[t % actions.len()] % n;
        let step = env
            .step(a)
            .map_err(|e| format!("{what}: step {t} failed: {e}"))?;
        if !step.reward.is_finite() {
            return Err(format!("{what}: step {t}: reward {}", step.reward));
        }
        finite_observation(env.observation(), &format!("{what}: step {t}"))?;
    }
    Ok(())
}

#[test]
fn crowds_of_every_model_on_every_floor() {
    fuzz(
        "crowds",
        12,
        (
            any::<Index>(),
            any::<Index>(),
            1u32..40,
            0u64..1_000_000,
            0u64..100,
            1u32..400,
            prop::collection::vec(0usize..16, 1..20),
        ),
        case,
    );
}
