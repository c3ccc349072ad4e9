//! Fuzzing with proptest (issue 17): generated and mutated input through every loader and
//! the `Env` API, each case under `catch_unwind` and a 5 s watchdog ([`harness`]).
//!
//! Targets: scenario RON text ([`scenario_text`]), generated scenario structures
//! ([`scenario_struct`]), the override engine ([`overrides`]), training configs and experiment
//! files ([`configs`]), corrupted checkpoints ([`checkpoints`]), `Env` call sequences
//! ([`env_actions`]), crowds of every pedestrian model ([`crowds`]) and mutated files through
//! the binary ([`cli`]). `cargo test` runs a
//! bounded number of cases; `SHOPFLOOR_FUZZ_CASES=200000 SHOPFLOOR_FUZZ_SEED=random cargo test
//! --workspace --test fuzz -- --nocapture TARGET` runs a long campaign (docs/testing.md).
//! Every failure found is kept as a fixed input in tests/fuzz_regressions.rs.

mod checkpoints;
mod cli;
mod configs;
mod corpus;
mod crowds;
mod env_actions;
mod harness;
mod located;
mod mutate;
mod overrides;
mod scenario_struct;
mod scenario_text;
