//! The resume state of a detector training run (`train_state.safetensors` in its output
//! folder), written atomically after every epoch: the network's parameters, Adam's moments and
//! step, the best epoch's parameters, and every finished epoch's row. A run killed at any point
//! and started again with `resume` continues after the last finished epoch and ends with the
//! same bytes as an uninterrupted run; the state is removed once the run's results are written.
//!
//! Floating-point figures are stored as their bit patterns so that they come back exactly.

use std::path::{Path, PathBuf};

use candle_core::Tensor;
use serde::{Deserialize, Serialize};
use shopfloor_nn::ops::FusedAdam;
use shopfloor_nn::tensor_file::{self, NamedTensor, TensorFileMeta, TensorMap};

use crate::SafetyError;
use crate::model::DetectorNet;
use crate::train_config::{EpochRow, TrainConfig};

/// File name of the state in the output folder.
pub const STATE_FILE: &str = "train_state.safetensors";
/// `format` of the state's metadata.
pub const FORMAT: &str = "shopfloor-detector-train-state";
/// Version of the format this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// An [`EpochRow`] with its figures as `f64` bit patterns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct RowBits {
    epoch: usize,
    train_loss: u64,
    train_accuracy: u64,
    val_loss: u64,
    val_accuracy: u64,
}

impl From<&EpochRow> for RowBits {
    fn from(r: &EpochRow) -> Self {
        Self {
            epoch: r.epoch,
            train_loss: r.train_loss.to_bits(),
            train_accuracy: r.train_accuracy.to_bits(),
            val_loss: r.val_loss.to_bits(),
            val_accuracy: r.val_accuracy.to_bits(),
        }
    }
}

impl From<&RowBits> for EpochRow {
    fn from(r: &RowBits) -> Self {
        Self {
            epoch: r.epoch,
            train_loss: f64::from_bits(r.train_loss),
            train_accuracy: f64::from_bits(r.train_accuracy),
            val_loss: f64::from_bits(r.val_loss),
            val_accuracy: f64::from_bits(r.val_accuracy),
        }
    }
}

/// The metadata of the state file.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct StateMeta {
    format: String,
    format_version: u32,
    shopfloor_version: String,
    /// The settings of the run (`epochs` may grow on resume).
    config: TrainConfig,
    /// SHA-256 of the dataset's `manifest.json` (which holds every shard's digest).
    dataset: String,
    /// The finished epochs' rows.
    rows: Vec<RowBits>,
    /// Adam's step count.
    adam_step: u64,
    /// The best epoch so far and its validation accuracy's bits.
    best_epoch: usize,
    best_accuracy: u64,
}

impl TensorFileMeta for StateMeta {
    const FORMAT: &'static str = FORMAT;
    const FORMAT_VERSION: u32 = FORMAT_VERSION;
}

/// The best epoch so far and a copy of its parameters (by name).
#[derive(Debug, Clone)]
pub(crate) struct BestEpoch {
    pub accuracy: f64,
    pub epoch: usize,
    pub snapshot: Vec<(String, Tensor)>,
}

/// Where a run stands after some epochs.
pub(crate) struct Progress {
    pub rows: Vec<EpochRow>,
    pub best: Option<BestEpoch>,
}

/// `out/train_state.safetensors`.
pub fn state_path(out: &Path) -> PathBuf {
    out.join(STATE_FILE)
}

fn flat(t: &Tensor) -> Result<(Vec<usize>, Vec<f32>), candle_core::Error> {
    Ok((t.dims().to_vec(), t.flatten_all()?.to_vec1::<f32>()?))
}

/// Writes the state after an epoch (atomically).
pub(crate) fn write(
    out: &Path,
    cfg: &TrainConfig,
    dataset: &str,
    net: &DetectorNet,
    adam: &FusedAdam,
    progress: &Progress,
) -> Result<(), SafetyError> {
    let mut tensors: Vec<NamedTensor> = Vec::new();
    for (name, t) in net.params().named_tensors("net.") {
        let (shape, data) = flat(&t)?;
        tensors.push((name, shape, data));
    }
    if let Some(b) = &progress.best {
        for (name, t) in &b.snapshot {
            let (shape, data) = flat(t)?;
            tensors.push((format!("best.{name}"), shape, data));
        }
    }
    for (i, (m, v)) in adam.moments().iter().enumerate() {
        tensors.push((format!("adam.m.{i:04}"), vec![m.len()], m.clone()));
        tensors.push((format!("adam.v.{i:04}"), vec![v.len()], v.clone()));
    }
    let meta = StateMeta {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        shopfloor_version: shopfloor_core::VERSION.into(),
        config: cfg.clone(),
        dataset: dataset.to_string(),
        rows: progress.rows.iter().map(RowBits::from).collect(),
        adam_step: adam.steps(),
        best_epoch: progress.best.as_ref().map_or(0, |b| b.epoch),
        best_accuracy: progress.best.as_ref().map_or(0, |b| b.accuracy.to_bits()),
    };
    let path = state_path(out);
    let bytes = tensor_file::to_bytes(&meta, &tensors).map_err(|reason| SafetyError::Corrupt {
        path: path.clone(),
        reason: reason.to_string(),
    })?;
    shopfloor_core::io::write_atomic(&path, &bytes).map_err(SafetyError::io(&path))
}

/// Restores `net` and `adam` from the state in `out` and returns the finished epochs, or
/// `None` when there is no state (the run starts from the beginning).
pub(crate) fn restore(
    out: &Path,
    cfg: &TrainConfig,
    dataset: &str,
    net: &DetectorNet,
    adam: &mut FusedAdam,
) -> Result<Option<Progress>, SafetyError> {
    let path = state_path(out);
    if !path.exists() {
        return Ok(None);
    }
    let file = tensor_file::read::<StateMeta>(&path)?;
    let meta = &file.meta;
    let corrupt = |reason: String| SafetyError::Corrupt {
        path: path.clone(),
        reason,
    };
    let mut saved = meta.config.clone();
    saved.epochs = cfg.epochs;
    if &saved != cfg {
        return Err(SafetyError::Invalid(format!(
            "{}: the interrupted run was trained with other settings ({}); only --epochs may \
             change on --resume (or choose another --out)",
            path.display(),
            serde_json::to_string(&meta.config).unwrap_or_default()
        )));
    }
    if meta.rows.len() > cfg.epochs {
        return Err(SafetyError::Invalid(format!(
            "{}: {} epochs are already done, more than --epochs {}",
            path.display(),
            meta.rows.len(),
            cfg.epochs
        )));
    }
    if meta.dataset != dataset {
        return Err(SafetyError::Invalid(format!(
            "{}: the dataset changed since the interrupted run (its manifest differs); choose \
             another --out",
            path.display()
        )));
    }
    let lookup = |tensors: &TensorMap, name: &str| {
        let (shape, data) = tensors.get(name)?;
        Tensor::from_slice(data, shape.as_slice(), &candle_core::Device::Cpu).ok()
    };
    net.params()
        .load_from("net.", |n| lookup(&file.tensors, n))
        .map_err(corrupt)?;
    let mut moments = Vec::new();
    for i in 0..net.params().len() {
        let get = |k: String| {
            file.tensors
                .get(&k)
                .map(|(_, d)| d.clone())
                .ok_or_else(|| corrupt(format!("tensor `{k}` is missing")))
        };
        moments.push((
            get(format!("adam.m.{i:04}"))?,
            get(format!("adam.v.{i:04}"))?,
        ));
    }
    adam.restore(meta.adam_step, moments)
        .map_err(|e| corrupt(e.to_string()))?;
    let best = if meta.rows.is_empty() {
        None
    } else {
        let mut snapshot = Vec::new();
        for (name, _) in net.params().iter() {
            let t = lookup(&file.tensors, &format!("best.{name}"))
                .ok_or_else(|| corrupt(format!("tensor `best.{name}` is missing")))?;
            snapshot.push((name.to_string(), t));
        }
        Some(BestEpoch {
            accuracy: f64::from_bits(meta.best_accuracy),
            epoch: meta.best_epoch,
            snapshot,
        })
    };
    Ok(Some(Progress {
        rows: meta.rows.iter().map(EpochRow::from).collect(),
        best,
    }))
}
