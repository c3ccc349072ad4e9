//! The `beeline` policy of `examples/custom_policy_eval.rs`, shared with
//! `examples/custom_cli.rs`: steer straight at the next gate, ignoring obstacles, and a
//! `PolicyResolver` that adds the spec `beeline` to the built-in ones. Not an example of its
//! own.

use std::sync::Arc;

use shopfloor::core::geometry::wrap_angle;
use shopfloor::core::policy::steering_actions;
use shopfloor::core::prelude::*;
use shopfloor_eval::{
    BuiltinPolicies, FnFactory, PolicyError, PolicyFactory, PolicyRequest, PolicyResolver,
};

/// Turns toward the next gate's midpoint; drives forward when facing it.
pub struct Beeline;

impl Policy for Beeline {
    fn name(&self) -> String {
        "beeline".into()
    }
    fn act(&mut self, _observation: &Observation, ctx: &PolicyContext) -> usize {
        let (forward, left, right) = steering_actions(ctx.scenario);
        let Some(gate) = ctx.map.gates.get(ctx.truth.next_gate) else {
            return forward;
        };
        let d = gate.mid - ctx.truth.pose.position();
        let err = wrap_angle(d.y.atan2(d.x) - ctx.truth.pose.theta);
        if err.abs() < 0.15 {
            forward
        } else if err > 0.0 {
            left
        } else {
            right
        }
    }
}

/// The built-in specs plus `beeline`.
pub struct WithBeeline;

impl PolicyResolver for WithBeeline {
    fn resolve(&self, request: &PolicyRequest) -> Result<Arc<dyn PolicyFactory>, PolicyError> {
        match request.spec {
            "beeline" => Ok(Arc::new(FnFactory(|| {
                Ok(Box::new(Beeline) as Box<dyn Policy>)
            }))),
            _ => BuiltinPolicies.resolve(request),
        }
    }
}
