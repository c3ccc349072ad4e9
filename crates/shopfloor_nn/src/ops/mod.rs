//! Custom candle ops that make the DDQN update fast on the CPU: a fused dense layer with a
//! hand-written backward ([`lin_act`]) and a fused in-place Adam ([`FusedAdam`]).

mod adam;
mod linact;

pub use adam::{AdamParams, FusedAdam, Moments, grad_sq_norm};
pub use linact::{Activation, lin_act, lin_act_reference};
