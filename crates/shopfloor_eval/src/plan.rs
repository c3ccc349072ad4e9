//! The plan of an evaluation: the resolved arms (scenario RON and hash, policy, lanes), the
//! episodes in their canonical order (arm, then seed in the listed order, then episode index),
//! the units they run in, and shards. The plan is what `manifest.json` stores; everything the
//! results depend on is in it, and nothing else (not `--jobs`, not the output folder).

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::key::ReplayKey;

/// Plot settings of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSettings {
    /// Episodes per arm drawn over the floor map (the first ones in plan order; default 10).
    #[serde(default = "default_trajectories")]
    pub trajectories: usize,
}

fn default_trajectories() -> usize {
    10
}

impl Default for PlotSettings {
    fn default() -> Self {
        Self {
            trajectories: default_trajectories(),
        }
    }
}

/// One arm, resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmPlan {
    /// Name (used in keys, rows and file names).
    pub name: String,
    /// The scenario as the experiment names it: a bundled name, or a file's display path
    /// (relative to the experiment's folder, see [`crate::paths::display_path`]).
    pub scenario: String,
    /// The scenario's own `name`.
    pub scenario_name: String,
    /// Content hash of the resolved scenario.
    pub scenario_hash: String,
    /// The resolved scenario (overrides and safety applied), as RON with every default; the
    /// paths of its map and pinned detector are display paths.
    pub scenario_ron: String,
    /// The policy spec as written, a `checkpoint:` path as its display path.
    pub policy: String,
    /// The safety setting in effect (`off`, `oracle`, `detector:PATH` with the display path).
    pub safety: String,
    /// Overrides applied, path to RON text.
    pub overrides: BTreeMap<String, String>,
    /// Seeds, in the listed order.
    pub seeds: Vec<u64>,
    /// Episodes `0..episodes_per_seed` are run for each seed.
    pub episodes_per_seed: u64,
    /// Environments stepped in lockstep per unit (1 unless the policy batches inference).
    pub lanes: usize,
    /// SHA-256 of the files the arm reads (checkpoints, detectors), by display path.
    pub files: BTreeMap<String, String>,
}

impl ArmPlan {
    /// Number of episodes of the arm.
    pub fn episode_count(&self) -> usize {
        self.seeds.len() * self.episodes_per_seed as usize
    }
}

/// Everything an evaluation's results depend on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Experiment name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The shopfloor version that made the plan.
    pub version: String,
    /// The arms, in order.
    pub arms: Vec<ArmPlan>,
    /// Index of the arm the others are compared with first.
    pub baseline: usize,
    /// Episode metrics written as their own CSV columns.
    pub metrics: Vec<String>,
    /// Plot settings.
    pub plots: PlotSettings,
    /// With arms named `GROUP.LABEL` (a benchmark suite: one group per scenario), the label
    /// every arm is compared with inside its own group, and the report's overall table per
    /// label (see [`crate::suite`]); `None` compares every arm with [`Plan::baseline`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group_baseline: Option<String>,
}

/// One episode of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EpisodeRef {
    /// Arm index.
    pub arm: usize,
    /// Seed.
    pub seed: u64,
    /// Episode index within the seed.
    pub episode: u64,
}

/// Consecutive episodes of one arm, run together in lockstep (one lane each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    /// Position among all units of the plan.
    pub index: usize,
    /// Arm index.
    pub arm: usize,
    /// First episode (position in [`Plan::episodes`]).
    pub start: usize,
    /// Number of episodes (lanes used).
    pub len: usize,
}

impl Plan {
    /// All episodes in canonical order: arm, then seed as listed, then episode index.
    pub fn episodes(&self) -> Vec<EpisodeRef> {
        let mut out = Vec::new();
        for (arm, a) in self.arms.iter().enumerate() {
            for &seed in &a.seeds {
                for episode in 0..a.episodes_per_seed {
                    out.push(EpisodeRef { arm, seed, episode });
                }
            }
        }
        out
    }

    /// The units: each arm's episodes cut into runs of `lanes`.
    pub fn units(&self) -> Vec<Unit> {
        let mut out = Vec::new();
        let mut start = 0;
        for (arm, a) in self.arms.iter().enumerate() {
            let n = a.episode_count();
            let lanes = a.lanes.max(1);
            let mut done = 0;
            while done < n {
                let len = lanes.min(n - done);
                out.push(Unit {
                    index: out.len(),
                    arm,
                    start: start + done,
                    len,
                });
                done += len;
            }
            start += n;
        }
        out
    }

    /// The replay key of an episode.
    pub fn key(&self, e: &EpisodeRef) -> ReplayKey {
        let arm = &self.arms[e.arm];
        ReplayKey {
            scenario_hash: arm.scenario_hash.clone(),
            arm: arm.name.clone(),
            seed: e.seed,
            episode: e.episode,
            version: self.version.clone(),
        }
    }

    /// Index of the arm named `name`.
    pub fn arm_index(&self, name: &str) -> Option<usize> {
        self.arms.iter().position(|a| a.name == name)
    }

    /// Position of an episode in [`Plan::episodes`], if the plan has it.
    pub fn position(&self, arm: usize, seed: u64, episode: u64) -> Option<usize> {
        let a = self.arms.get(arm)?;
        let s = a.seeds.iter().position(|&x| x == seed)?;
        if episode >= a.episodes_per_seed {
            return None;
        }
        let before: usize = self.arms[..arm].iter().map(ArmPlan::episode_count).sum();
        Some(before + s * a.episodes_per_seed as usize + episode as usize)
    }
}

/// A deterministic slice of the units: shard `index` of `count` runs the units whose index is
/// `index` modulo `count` (round robin, so every shard gets a share of every arm).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based shard index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Whether a unit belongs to this shard.
    pub fn contains(&self, unit: &Unit) -> bool {
        unit.index % self.count == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let usage = || {
            format!(
                "bad shard `{s}`: expected I/N with 0 <= I < N, e.g. 0/4 (the index is 0-based, as Slurm array and Kubernetes job indices are)"
            )
        };
        let (i, n) = s.split_once('/').ok_or_else(usage)?;
        let index: usize = i.trim().parse().map_err(|_| usage())?;
        let count: usize = n.trim().parse().map_err(|_| usage())?;
        if count == 0 || index >= count {
            return Err(usage());
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm(name: &str, seeds: Vec<u64>, per_seed: u64, lanes: usize) -> ArmPlan {
        ArmPlan {
            name: name.into(),
            scenario: "factory".into(),
            scenario_name: "factory".into(),
            scenario_hash: "0123456789abcdef".into(),
            scenario_ron: String::new(),
            policy: "scripted".into(),
            safety: "off".into(),
            overrides: BTreeMap::new(),
            seeds,
            episodes_per_seed: per_seed,
            lanes,
            files: BTreeMap::new(),
        }
    }

    fn plan() -> Plan {
        Plan {
            name: "t".into(),
            description: String::new(),
            version: "0.1.0".into(),
            arms: vec![arm("a", vec![5, 1], 2, 1), arm("b", vec![3, 4, 9], 1, 2)],
            baseline: 0,
            metrics: vec![],
            plots: PlotSettings::default(),
            group_baseline: None,
        }
    }

    #[test]
    fn canonical_order_and_positions() {
        let p = plan();
        let eps = p.episodes();
        let ids: Vec<(usize, u64, u64)> = eps.iter().map(|e| (e.arm, e.seed, e.episode)).collect();
        assert_eq!(
            ids,
            vec![
                (0, 5, 0),
                (0, 5, 1),
                (0, 1, 0),
                (0, 1, 1),
                (1, 3, 0),
                (1, 4, 0),
                (1, 9, 0)
            ]
        );
        for (i, e) in eps.iter().enumerate() {
            assert_eq!(p.position(e.arm, e.seed, e.episode), Some(i));
        }
        assert_eq!(p.position(0, 2, 0), None);
        assert_eq!(p.position(1, 3, 1), None);
    }

    #[test]
    fn units_cover_every_episode_once_within_an_arm() {
        let p = plan();
        let units = p.units();
        let spans: Vec<(usize, usize, usize)> =
            units.iter().map(|u| (u.arm, u.start, u.len)).collect();
        assert_eq!(
            spans,
            vec![
                (0, 0, 1),
                (0, 1, 1),
                (0, 2, 1),
                (0, 3, 1),
                (1, 4, 2),
                (1, 6, 1)
            ]
        );
        for shards in 1..5 {
            let mut seen = vec![0; units.len()];
            for i in 0..shards {
                let s = Shard {
                    index: i,
                    count: shards,
                };
                for u in units.iter().filter(|u| s.contains(u)) {
                    seen[u.index] += 1;
                }
            }
            assert!(seen.iter().all(|&n| n == 1));
        }
    }

    #[test]
    fn shard_syntax() {
        assert_eq!(
            "1/4".parse::<Shard>().unwrap(),
            Shard { index: 1, count: 4 }
        );
        for bad in ["4/4", "1", "a/2", "0/0", "-1/2"] {
            assert!(bad.parse::<Shard>().unwrap_err().contains("I/N"), "{bad}");
        }
    }
}
