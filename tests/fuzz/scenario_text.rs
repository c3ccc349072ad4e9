//! Target (a): RON text mutations of every bundled scenario (and of one with plugin sections)
//! through the loader and validator
//! (`Scenario::from_ron_str`, what `Scenario::from_path` runs on a file's text). An error must
//! be located (line and column inside the text, or issues naming fields); a scenario that loads
//! must load again from its canonical RON with the same content hash (the manifest of a results
//! folder stores that RON and checks the hash on replay and merge).

use proptest::prelude::*;
use proptest::sample::Index;
use shopfloor_core::scenario::Scenario;

use crate::corpus::{SCENARIOS, WITH_SECTIONS, pick};
use crate::harness::fuzz;
use crate::located;
use crate::mutate::{Mutation, apply, mutations};

/// The origin every case's text is loaded under.
pub const ORIGIN: &str = "fuzz.ron";

/// A loaded scenario's canonical RON loads back to the same content hash.
pub fn round_trip(s: &Scenario) -> Result<(), String> {
    let ron = s.to_ron();
    let back = Scenario::from_ron_str(&ron, "canonical.ron")
        .map_err(|e| format!("the canonical RON of a valid scenario does not load: {e}"))?;
    if back.content_hash() != s.content_hash() {
        return Err(format!(
            "the canonical RON reloads with another hash ({} vs {})",
            back.content_hash(),
            s.content_hash()
        ));
    }
    Ok(())
}

/// The property of one scenario text.
pub fn check_text(text: &str) -> Result<(), String> {
    match Scenario::from_ron_str(text, ORIGIN) {
        Ok(s) => round_trip(&s),
        Err(e) => located::scenario(&e, text, ORIGIN),
    }
}

/// Every text the target mutates: the bundled scenarios and one with plugin sections.
fn corpus() -> Vec<&'static (String, String)> {
    SCENARIOS.iter().chain(WITH_SECTIONS.iter()).collect()
}

fn case((file, muts): (Index, Vec<Mutation>)) -> Result<(), String> {
    let (name, base) = *pick(&corpus(), &file);
    let text = apply(base, &muts);
    check_text(&text).map_err(|e| format!("{name} mutated: {e}\n--- text ---\n{text}"))
}

#[test]
fn scenario_text_mutations() {
    fuzz("scenario_text", 400, (any::<Index>(), mutations()), case);
}

#[test]
fn bundled_scenarios_round_trip() {
    for (name, text) in corpus() {
        check_text(text).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
