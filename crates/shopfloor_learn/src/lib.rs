//! # shopfloor_learn
//!
//! Double DQN from fused sensors, in candle, on the CPU (paper sections 3.2, 4, 6.1 and 6.2).
//!
//! - [`net`]: the shared CNN of paper Table 1 and the fusion strategies (`pure`, `late`,
//!   `interactive`) in a [`net::FusionRegistry`] that users extend;
//! - [`ops`]: the custom ops that make an update as fast as PyTorch's;
//! - [`encode`]: observation images as quantised conv1 patches;
//! - [`params`]: named parameters initialised from a seeded ChaCha stream.

pub mod encode;
pub mod net;
pub mod ops;
pub mod params;
