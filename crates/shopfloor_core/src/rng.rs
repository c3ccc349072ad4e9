//! Seeded random streams. Every source of randomness (spawn, people, each sensor's noise,
//! exploration, replay sampling, ...) draws from its own ChaCha stream derived from
//! `(seed, episode, stream name)`, so turning one source on or off never changes another.
//!
//! ```
//! use shopfloor_core::rng::RngStreams;
//! use rand::RngExt;
//! let streams = RngStreams::new(7, 0);
//! let a: f64 = streams.stream("spawn").random();
//! let b: f64 = streams.stream("spawn").random();
//! assert_eq!(a, b); // the same name gives the same stream
//! ```

use bevy_ecs::prelude::Resource;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The RNG type used everywhere in shopfloor.
pub type SimRng = ChaCha8Rng;

/// SplitMix64 step, used only to spread seed material over the ChaCha key.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a of a stream name: stable across platforms and releases.
pub fn stream_id(name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.as_bytes() {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

/// A ChaCha RNG for `(seed, episode, name)`.
pub fn derive_rng(seed: u64, episode: u64, name: &str) -> SimRng {
    let mut state: u64 = 0x5EED_5EED_5EED_5EED;
    let mut key = [0u8; 32];
    let mix = [seed, episode, stream_id(name), 0x73686f70_666c6f6f];
    for (chunk, m) in key.chunks_exact_mut(8).zip(mix) {
        state ^= m;
        chunk.copy_from_slice(&splitmix(&mut state).to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

/// The seed and episode index of the current episode; hands out named streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Resource)]
pub struct RngStreams {
    /// The run's seed.
    pub seed: u64,
    /// Episode index since the seed was set.
    pub episode: u64,
}

/// A uniform draw from `range` (its lower end when the range is empty).
pub fn draw_range(rng: &mut SimRng, range: (f64, f64)) -> f64 {
    if range.1 > range.0 {
        rng.random_range(range.0..range.1)
    } else {
        range.0
    }
}

impl RngStreams {
    /// Streams for one episode.
    pub fn new(seed: u64, episode: u64) -> Self {
        Self { seed, episode }
    }

    /// A fresh RNG for the named stream of this episode. Calling it twice gives the same stream
    /// from its start, so a system keeps the RNG it took (as a component or resource).
    pub fn stream(&self, name: &str) -> SimRng {
        derive_rng(self.seed, self.episode, name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_by_every_input() {
        let draw = |s: u64, e: u64, n: &str| derive_rng(s, e, n).random::<u64>();
        let base = draw(1, 0, "spawn");
        assert_eq!(base, draw(1, 0, "spawn"));
        assert_ne!(base, draw(2, 0, "spawn"));
        assert_ne!(base, draw(1, 1, "spawn"));
        assert_ne!(base, draw(1, 0, "people"));
    }

    #[test]
    fn stream_ids_are_stable() {
        // Pinned: changing the derivation changes every recorded result.
        assert_eq!(stream_id(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(stream_id("a"), 0xaf63_dc4c_8601_ec8c);
    }
}
