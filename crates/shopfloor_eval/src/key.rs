//! Replay keys: a compact, self-describing name for one episode of an evaluation,
//! `sf1:<scenario hash>:<arm>:<seed>:<episode>:<version>`.
//!
//! - `sf1` is the key format;
//! - the scenario hash is [`Scenario::content_hash`](shopfloor_core::scenario::Scenario::content_hash)
//!   of the arm's resolved scenario (overrides and safety setting applied);
//! - `arm` is the arm's name in the experiment (letters, digits, `_`, `-`, `.`);
//! - `seed` and `episode` are what [`Env::reset_episode`](shopfloor_core::Env::reset_episode) takes;
//! - `version` is the shopfloor version that produced the row.
//!
//! The key names the episode; the results folder's `manifest.json` holds what is needed to
//! run it again (the arm's scenario RON, policy, lanes), so `shopfloor replay KEY --from DIR`
//! works on any machine.

use std::fmt;
use std::str::FromStr;

use crate::error::EvalError;

/// The prefix naming the key format.
pub const KEY_FORMAT: &str = "sf1";

/// One episode of an evaluation, by name.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ReplayKey {
    /// Content hash of the arm's resolved scenario (16 hex digits).
    pub scenario_hash: String,
    /// The arm's name.
    pub arm: String,
    /// Seed of the episode.
    pub seed: u64,
    /// Episode index within the seed.
    pub episode: u64,
    /// The shopfloor version that ran it.
    pub version: String,
}

impl fmt::Display for ReplayKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{KEY_FORMAT}:{}:{}:{}:{}:{}",
            self.scenario_hash, self.arm, self.seed, self.episode, self.version
        )
    }
}

/// Whether `name` may be an arm name (it appears inside keys and file names).
pub fn valid_arm_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

impl FromStr for ReplayKey {
    type Err = EvalError;

    fn from_str(s: &str) -> Result<Self, EvalError> {
        let bad = |message: &str| EvalError::Key {
            key: s.to_string(),
            message: message.to_string(),
        };
        let parts: Vec<&str> = s.trim().split(':').collect();
        if parts.len() != 6 {
            return Err(bad(
                "expected sf1:<scenario hash>:<arm>:<seed>:<episode>:<version> (6 fields separated by `:`)",
            ));
        }
        if parts[0] != KEY_FORMAT {
            return Err(bad(&format!(
                "unknown key format `{}` (this shopfloor reads `{KEY_FORMAT}`)",
                parts[0]
            )));
        }
        let hash = parts[1];
        if hash.len() != 16 || !hash.chars().all(|c| c.is_ascii_hexdigit()) {
            return Err(bad("the scenario hash must be 16 hex digits"));
        }
        if !valid_arm_name(parts[2]) {
            return Err(bad("the arm name must be letters, digits, `_`, `-` or `.`"));
        }
        let seed = parts[3]
            .parse()
            .map_err(|_| bad("the seed must be an unsigned integer"))?;
        let episode = parts[4]
            .parse()
            .map_err(|_| bad("the episode index must be an unsigned integer"))?;
        if parts[5].is_empty() {
            return Err(bad("the version is empty"));
        }
        Ok(ReplayKey {
            scenario_hash: hash.to_string(),
            arm: parts[2].to_string(),
            seed,
            episode,
            version: parts[5].to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let k = ReplayKey {
            scenario_hash: "0123456789abcdef".into(),
            arm: "late-fusion_1".into(),
            seed: 42,
            episode: 7,
            version: "0.1.0".into(),
        };
        let s = k.to_string();
        assert_eq!(s, "sf1:0123456789abcdef:late-fusion_1:42:7:0.1.0");
        assert_eq!(s.parse::<ReplayKey>().unwrap(), k);
    }

    #[test]
    fn malformed_keys_say_why() {
        for (key, why) in [
            ("sf1:abc", "6 fields"),
            ("sf2:0123456789abcdef:a:1:2:0.1.0", "key format"),
            ("sf1:0123456789abcdeg:a:1:2:0.1.0", "16 hex"),
            ("sf1:0123456789abcdef:a b:1:2:0.1.0", "arm name"),
            ("sf1:0123456789abcdef:a:-1:2:0.1.0", "seed"),
            ("sf1:0123456789abcdef:a:1:x:0.1.0", "episode"),
        ] {
            let e = key.parse::<ReplayKey>().unwrap_err().to_string();
            assert!(e.contains(why), "{key}: {e}");
        }
    }
}
