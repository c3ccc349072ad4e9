//! libFuzzer target: scenario RON text through the parser and the validator
//! (`Scenario::from_ron_str`, what `shopfloor run FILE` does after reading the file).
//!
//! Every input must end in a scenario whose canonical RON loads back with the same content
//! hash, or in an error with a location: a parse error with its line and column inside the
//! text, or validation issues that each name a field. Anything else (a panic, another error
//! kind) is a crash libFuzzer keeps under `fuzz/artifacts/scenario/`.

#![no_main]

use libfuzzer_sys::fuzz_target;
use shopfloor_core::scenario::{Scenario, ScenarioError};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Scenario::from_ron_str(text, "fuzz.ron") {
        Ok(s) => {
            let back = Scenario::from_ron_str(&s.to_ron(), "canonical.ron")
                .unwrap_or_else(|e| panic!("the canonical RON of a valid scenario fails: {e}"));
            assert_eq!(
                back.content_hash(),
                s.content_hash(),
                "round trip changed the hash"
            );
        }
        Err(ScenarioError::Parse(e)) => {
            let lines = text.split('\n').count();
            assert!(
                e.line >= 1 && e.line <= lines && e.col >= 1,
                "parse error outside the text ({lines} lines): {e}"
            );
        }
        Err(ScenarioError::Invalid { issues, .. }) => {
            assert!(!issues.is_empty(), "invalid without issues");
            for i in &issues {
                assert!(
                    !i.field.is_empty() && !i.message.is_empty(),
                    "unlocated issue: {i}"
                );
            }
        }
        Err(e) => panic!("unexpected error kind: {e}"),
    }
});
