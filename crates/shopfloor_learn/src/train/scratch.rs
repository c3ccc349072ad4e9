//! Buffers the phases reuse between iterations, kept apart from the run's state: their
//! contents mean nothing from one use to the next, and checkpoints do not save them.

use shopfloor_core::Env;

/// Reused buffers.
#[derive(Default)]
pub(super) struct Scratch {
    /// Indexes of the slots that take the greedy action this iteration.
    pub(super) greedy: Vec<usize>,
    /// The environments of the greedy evaluations (built on first use, then reset per episode).
    pub(super) eval_envs: Vec<Env>,
}
