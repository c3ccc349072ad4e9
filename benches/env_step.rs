//! Placeholder until the env-step benchmark lands.

fn main() {}
