//! Ensembles of trained policies: several networks trained on the same observation and actions
//! (e.g. the same recipe with different seeds), acting greedily on the **mean of their
//! Q-values**. One DQN run's greedy policy swings from evaluation to evaluation (a small change
//! of Q-values flips an action near a post), and runs of different seeds fail in different
//! places; averaging their Q-values removes much of both (docs/learning.md, "The generalist").
//! A run's best validation and its last parameters also differ enough to be two members (a
//! *snapshot ensemble*, [`Snapshots::KeptAndLast`]), which doubles the members for no training.
//!
//! An ensemble is one checkpoint file of kind [`CheckpointKind::Ensemble`]: member `i`'s
//! parameters are the tensors `member.<i>.online.*`, and [`CheckpointMeta::ensemble`] names
//! every member's source file, its SHA-256, its training scenario, seed and counters. The
//! top-level `network`, `observation` are the members' (they must be equal), `scenario`,
//! `config` and `progress` the first member's. [`crate::CheckpointPolicy`] loads it like any
//! policy checkpoint, so `checkpoint:PATH` works everywhere (`shopfloor run`, experiment arms,
//! replays, Python).
//!
//! ```no_run
//! use shopfloor_learn::ensemble;
//! let meta = ensemble::write(
//!     "assets/policy_ensemble.safetensors".as_ref(),
//!     &["runs/seed0".into(), "runs/seed1".into(), "runs/seed2".into()],
//! )
//! .unwrap();
//! assert_eq!(meta.ensemble.unwrap().members.len(), 3);
//! ```

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};
use shopfloor_nn::tensor_file::NamedTensor;

use crate::checkpoint::{self, CheckpointError, CheckpointKind, CheckpointMeta, describe_image};
pub use crate::checkpoint::{EnsembleMember, EnsembleMeta};

/// The prefix of the policy tensors in single-network checkpoints.
pub const POLICY_PREFIX: &str = "online.";

/// Which parameters of a run folder join an ensemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Snapshots {
    /// Its kept parameters only (`best.safetensors`, else `checkpoint.safetensors`).
    #[default]
    Kept,
    /// Its kept parameters and its last ones (`checkpoint.safetensors`): a snapshot ensemble of
    /// one run's best validation and its end, two networks for one run's training. The last is
    /// left out when it holds the same parameters (the best validation was the last).
    KeptAndLast,
}

/// The member files that `paths` mean: a file is itself; a run folder its kept parameters and,
/// with [`Snapshots::KeptAndLast`], its last ones too.
pub fn member_files(
    paths: &[PathBuf],
    snapshots: Snapshots,
) -> Result<Vec<PathBuf>, CheckpointError> {
    let mut files = Vec::with_capacity(paths.len() * 2);
    for path in paths {
        let kept = checkpoint::resolve_policy(path);
        let last = checkpoint::resolve(path);
        files.push(kept.clone());
        if snapshots == Snapshots::KeptAndLast
            && path.is_dir()
            && last != kept
            && last.is_file()
            && policy_digest(&read_member(&last)?.1) != policy_digest(&read_member(&kept)?.1)
        {
            files.push(last);
        }
    }
    Ok(files)
}

/// A checkpoint's bytes and contents, with errors that name the file.
fn read_member(file: &Path) -> Result<(Vec<u8>, checkpoint::Checkpoint), CheckpointError> {
    let bytes = std::fs::read(file).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound => CheckpointError::Missing {
            path: file.to_path_buf(),
        },
        _ => CheckpointError::Io {
            path: file.to_path_buf(),
            source,
        },
    })?;
    let ck = checkpoint::from_bytes(&bytes).map_err(|reason| CheckpointError::Corrupt {
        path: file.to_path_buf(),
        reason: reason.to_string(),
    })?;
    Ok((bytes, ck))
}

/// A digest of a checkpoint's policy parameters (`online.*`: names, shapes and values), equal
/// for two files that act alike whatever else they hold.
fn policy_digest(ck: &checkpoint::Checkpoint) -> [u8; 32] {
    let mut names: Vec<&String> = ck
        .tensors
        .keys()
        .filter(|n| n.starts_with(POLICY_PREFIX))
        .collect();
    names.sort();
    let mut h = Sha256::new();
    for name in names {
        let (shape, values) = &ck.tensors[name];
        h.update(name.as_bytes());
        for d in shape {
            h.update((*d as u64).to_le_bytes());
        }
        for v in values {
            h.update(v.to_le_bytes());
        }
    }
    h.finalize().into()
}

/// The tensor-name prefix of member `i`'s policy parameters in an ensemble file.
pub fn member_prefix(i: usize) -> String {
    format!("member.{i}.{POLICY_PREFIX}")
}

/// The ensemble of the policies at `paths` (checkpoint files or run folders, which mean their
/// kept parameters; [`member_files`] expands folders to more snapshots): its JSON and tensors.
/// Every member must be a policy or training checkpoint (not itself an ensemble) with the same
/// network and observation as the first, no two the same file or the same parameters; at least
/// two.
pub fn build(paths: &[PathBuf]) -> Result<(CheckpointMeta, Vec<NamedTensor>), CheckpointError> {
    let Some(first_path) = paths.first() else {
        return Err(too_few(Path::new("")));
    };
    if paths.len() < 2 {
        return Err(too_few(first_path));
    }
    let mut first: Option<CheckpointMeta> = None;
    let mut members = Vec::with_capacity(paths.len());
    let mut digests: Vec<[u8; 32]> = Vec::with_capacity(paths.len());
    let mut tensors = Vec::new();
    for (i, path) in paths.iter().enumerate() {
        let file = checkpoint::resolve_policy(path);
        let (bytes, ck) = read_member(&file)?;
        if ck.meta.kind == CheckpointKind::Ensemble {
            return Err(CheckpointError::Mismatch {
                path: file,
                reason: "it is already an ensemble: list its members' files instead".into(),
            });
        }
        if let Some(reason) = first.as_ref().and_then(|first| differs(first, &ck.meta)) {
            return Err(CheckpointError::Mismatch {
                path: file,
                reason: format!(
                    "member {i} does not fit member 0 ({}): {reason}",
                    paths[0].display()
                ),
            });
        }
        let mut names: Vec<&String> = ck
            .tensors
            .keys()
            .filter(|n| n.starts_with(POLICY_PREFIX))
            .collect();
        if names.is_empty() {
            return Err(CheckpointError::Corrupt {
                path: file,
                reason: format!("no `{POLICY_PREFIX}*` tensors"),
            });
        }
        names.sort();
        let prefix = member_prefix(i);
        for name in names {
            let (shape, values) = &ck.tensors[name];
            tensors.push((
                format!("{prefix}{}", &name[POLICY_PREFIX.len()..]),
                shape.clone(),
                values.clone(),
            ));
        }
        let sha256 = hex::encode(Sha256::digest(&bytes));
        if let Some(j) = members
            .iter()
            .position(|m: &EnsembleMember| m.sha256 == sha256)
        {
            return Err(CheckpointError::Mismatch {
                path: file,
                reason: format!("member {i} is the same file as member {j}"),
            });
        }
        let params = policy_digest(&ck);
        if let Some(j) = digests.iter().position(|d| *d == params) {
            return Err(CheckpointError::Mismatch {
                path: file,
                reason: format!(
                    "member {i} holds the same parameters as member {j}, so it would count twice"
                ),
            });
        }
        digests.push(params);
        members.push(EnsembleMember {
            source: path.display().to_string(),
            sha256,
            scenario: ck.meta.scenario.clone(),
            seed: ck.meta.config.seed,
            progress: ck.meta.progress,
        });
        first.get_or_insert(ck.meta);
    }
    let first = first.expect("at least two members were read");
    let meta = CheckpointMeta {
        format: checkpoint::FORMAT.into(),
        format_version: checkpoint::FORMAT_VERSION,
        shopfloor_version: shopfloor_core::VERSION.into(),
        kind: CheckpointKind::Ensemble,
        training: None,
        ensemble: Some(EnsembleMeta { members }),
        ..first
    };
    Ok((meta, tensors))
}

/// Builds the ensemble of `paths` ([`build`]) and writes it to `out` atomically, with its sidecar.
pub fn write(out: &Path, paths: &[PathBuf]) -> Result<CheckpointMeta, CheckpointError> {
    let (meta, tensors) = build(paths)?;
    checkpoint::write(out, &meta, &tensors)?;
    Ok(meta)
}

/// The number of networks a checkpoint holds: its members for an ensemble, else 1.
pub fn member_count(meta: &CheckpointMeta) -> usize {
    meta.ensemble.as_ref().map_or(1, |e| e.members.len())
}

fn too_few(path: &Path) -> CheckpointError {
    CheckpointError::Mismatch {
        path: path.to_path_buf(),
        reason: "an ensemble needs at least two member checkpoints".into(),
    }
}

/// Why a member cannot join an ensemble whose first member is `first`: every member must read
/// the same observation (image, vector fields, actions, and the observation section a scenario
/// adopts from the checkpoint) with the same network.
fn differs(first: &CheckpointMeta, other: &CheckpointMeta) -> Option<String> {
    let (a, b) = (&first.observation, &other.observation);
    if a.image_shape != b.image_shape {
        return Some(format!(
            "it reads {}, member 0 {}",
            describe_image(b.image_shape),
            describe_image(a.image_shape)
        ));
    }
    if a.vector_names != b.vector_names {
        return Some(format!(
            "its vector is [{}], member 0's [{}]",
            b.vector_names.join(", "),
            a.vector_names.join(", ")
        ));
    }
    if a.actions != b.actions {
        return Some(format!(
            "its actions are [{}], member 0's [{}]",
            b.actions.join(", "),
            a.actions.join(", ")
        ));
    }
    if a.spec != b.spec {
        return Some(format!(
            "it was trained with the observation section {:?}, member 0 with {:?}",
            b.spec, a.spec
        ));
    }
    if first.network != other.network {
        return Some(format!(
            "its network is {:?}, member 0's {:?}",
            other.network, first.network
        ));
    }
    None
}
