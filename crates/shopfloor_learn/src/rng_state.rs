//! Saving and restoring a ChaCha stream's exact position, so a resumed run draws the same
//! exploration and replay samples as an uninterrupted one.

use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use shopfloor_core::rng::SimRng;

/// A ChaCha8 generator's key, stream and word position.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    /// The 32-byte key, hex.
    pub seed: String,
    /// The stream number.
    pub stream: u64,
    /// The position in 32-bit words, as decimal text (it is a `u128`).
    pub word_pos: String,
}

impl RngState {
    /// The state of `rng`.
    pub fn capture(rng: &SimRng) -> Self {
        Self {
            seed: hex::encode(rng.get_seed()),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// A generator at exactly this state.
    pub fn restore(&self) -> Result<SimRng, String> {
        let bytes = hex::decode(&self.seed).map_err(|e| format!("bad RNG seed: {e}"))?;
        let seed: [u8; 32] = bytes
            .try_into()
            .map_err(|_| "bad RNG seed: expected 32 bytes".to_string())?;
        let pos: u128 = self
            .word_pos
            .parse()
            .map_err(|e| format!("bad RNG position: {e}"))?;
        let mut rng = SimRng::from_seed(seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(pos);
        Ok(rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;
    use shopfloor_core::rng::derive_rng;

    #[test]
    fn restores_mid_stream() {
        let mut a = derive_rng(3, 0, "learn.explore");
        for _ in 0..17 {
            let _: f64 = a.random();
        }
        let mut b = RngState::capture(&a).restore().unwrap();
        for _ in 0..100 {
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
    }
}
