//! # my_floor
//!
//! A shopfloor extension that lives outside shopfloor's crates, with its own `shopfloor`
//! binary (`my_floor`):
//!
//! - a **sensor** set up from the scenario file: the proximity sensor (a noisy distance to the
//!   nearest solid) reads the file's `plugins: {"proximity": (noise_std: ..)}` section, checked
//!   with a located error like any built-in setting ([`proximity`]);
//! - a **policy** known by name: `beeline` steers straight at the due gate ([`beeline`]);
//! - a **fusion network** known by name: `mlp`, two ReLU layers on the vector ([`mlp`]), which
//!   `train --config` trains and every `checkpoint:PATH` loads.
//!
//! [`setup`] hands all three to every command of the binary, so `my_floor scenario check`,
//! `train`, `run --policy beeline`, `eval` (arms `beeline` and `checkpoint:PATH` of an `mlp`
//! run), `merge` and `replay` work on files the stock `shopfloor` binary refuses. The folder's
//! README.md shows the commands; `tests/demo.rs` runs them.

use std::sync::Arc;

use shopfloor::PluginSet;
use shopfloor_eval::{PolicyError, PolicyFactory, PolicyRequest, PolicyResolver};
use shopfloor_learn::net::FusionRegistry;

#[path = "../../support/beeline.rs"]
pub mod beeline;
#[path = "../../support/mlp.rs"]
pub mod mlp;
#[path = "../../support/proximity.rs"]
pub mod proximity;

/// The plugins every command builds its worlds from: the standard ones and the proximity
/// sensor.
pub fn plugins() -> PluginSet {
    shopfloor::standard_plugins().with(proximity::ProximityPlugin)
}

/// The policy specs of this binary: `beeline` and the built-in ones, with checkpoints that may
/// use the `mlp` network.
pub struct MyPolicies;

impl PolicyResolver for MyPolicies {
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError> {
        beeline::WithBeeline.resolve(request)
    }

    fn fusions(&self) -> FusionRegistry {
        mlp::WithMlp.fusions()
    }
}

/// What the `my_floor` binary plugs into the command line.
pub fn setup() -> shopfloor_cli::Setup {
    shopfloor_cli::Setup {
        plugins,
        policies: &MyPolicies,
        ..shopfloor::cli_setup()
    }
}
