//! How a forward pass runs ([`Mode`]) and how a parameter is read for it ([`param`]).

use candle_core::{Tensor, Var};

/// How a forward pass runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mode {
    /// Record the graph for backpropagation into the parameters. Without it the weights are
    /// read through detached views, so nothing is recorded (candle has no `no_grad` scope).
    pub grad: bool,
    /// Use stock candle layers (`conv2d`, `matmul` + `broadcast_add`) on NCHW images instead of
    /// the fast matmul formulation on patches.
    pub reference: bool,
}

impl Mode {
    /// Fast path, recording gradients.
    pub const TRAIN: Mode = Mode {
        grad: true,
        reference: false,
    };
    /// Fast path, no gradients (acting, targets).
    pub const INFER: Mode = Mode {
        grad: false,
        reference: false,
    };
}

/// Reads a parameter for a forward pass: the variable itself when recording gradients, a
/// detached view (same storage, no graph) otherwise.
pub fn param(v: &Var, mode: Mode) -> Tensor {
    if mode.grad {
        v.as_tensor().clone()
    } else {
        v.as_detached_tensor()
    }
}
