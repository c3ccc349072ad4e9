//! Helpers the crate's unit tests share (compiled only for tests).

/// Asserts that `policy` passes every gate of `factory.ron` (no people, truth observations)
/// in episodes `0..episodes` of seed 0: the baseline policies' shared smoke test.
pub(crate) fn assert_completes_factory(
    policy: &mut dyn shopfloor_core::policy::Policy,
    episodes: u64,
) {
    let s = shopfloor_core::scenario::Scenario::bundled("factory").unwrap();
    let mut sim = shopfloor_core::schedule::SimBuilder::new(s);
    sim.add_plugin(shopfloor_core::observation::TruthObservationPlugin);
    let mut env = sim.build().unwrap();
    for episode in 0..episodes {
        let result =
            shopfloor_core::episode::run_episode(&mut env, policy, 0, episode, false, &mut ())
                .unwrap();
        assert!(result.success(), "episode {episode}: {result:?}");
    }
}
