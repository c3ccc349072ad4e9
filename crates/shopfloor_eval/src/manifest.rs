//! `manifest.json` of a results folder: the plan (every arm's resolved scenario RON and hash,
//! policy, seeds, lanes, file digests, with paths relative to the experiment's folder), the
//! experiment path, the shard and the CSV columns. Replays and merges read it; a resumed run
//! must find the same plan.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use crate::plan::{Plan, Shard};

/// The manifest's file name inside a results folder.
pub const MANIFEST: &str = "manifest.json";

/// The format version of the manifest.
pub const MANIFEST_FORMAT: u32 = 1;

/// What a results folder holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Format version ([`MANIFEST_FORMAT`]).
    pub format: u32,
    /// The experiment file, absolute: the plan's relative paths (checkpoints, detectors, maps,
    /// scenario files) are relative to its folder.
    pub experiment: String,
    /// The experiment file relative to the results folder, where a replay also looks when the
    /// recorded folder is gone (the tree moved); absent in manifests of older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment_from_results: Option<String>,
    /// The slice of the plan this folder holds (`None`: all of it).
    pub shard: Option<Shard>,
    /// The header of `episodes.csv`.
    pub columns: Vec<String>,
    /// The plan.
    pub plan: Plan,
}

impl Manifest {
    /// Reads `DIR/manifest.json`.
    pub fn read(dir: &Path) -> Result<Self, EvalError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| EvalError::io(&path, "cannot read results manifest", e))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| EvalError::results(&path, format!("not a shopfloor manifest: {e}")))?;
        if m.format != MANIFEST_FORMAT {
            return Err(EvalError::results(
                &path,
                format!(
                    "manifest format {} is not the {MANIFEST_FORMAT} this shopfloor reads",
                    m.format
                ),
            ));
        }
        Ok(m)
    }

    /// Writes `DIR/manifest.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<(), EvalError> {
        let path = dir.join(MANIFEST);
        let mut text = serde_json::to_string_pretty(self).expect("manifests serialise");
        text.push('\n');
        shopfloor_core::io::write_atomic(&path, text.as_bytes())
            .map_err(|e| EvalError::io(&path, "writing", e))
    }

    /// Says how `other`'s plan differs from this one (`None` when the plans are equal).
    pub fn plan_difference(&self, other: &Manifest) -> Option<String> {
        let (a, b) = (&self.plan, &other.plan);
        if a == b && self.columns == other.columns {
            return None;
        }
        let names = |p: &Plan| p.arms.iter().map(|x| x.name.clone()).collect::<Vec<_>>();
        if names(a) != names(b) {
            return Some(format!("arms {:?} vs {:?}", names(a), names(b)));
        }
        for (x, y) in a.arms.iter().zip(&b.arms) {
            if x != y {
                let field = if x.scenario_hash != y.scenario_hash {
                    "scenario"
                } else if x.policy != y.policy {
                    "policy"
                } else if x.seeds != y.seeds || x.episodes_per_seed != y.episodes_per_seed {
                    "seeds"
                } else if x.files != y.files {
                    "files (a checkpoint or detector changed)"
                } else {
                    "settings"
                };
                return Some(format!("arm `{}` differs in its {field}", x.name));
            }
        }
        if a.version != b.version {
            return Some(format!("shopfloor version {} vs {}", a.version, b.version));
        }
        Some("the experiment settings (name, baseline, metrics or plots) differ".into())
    }
}
