//! The detector checkpoint: one safetensors file (f32 parameters by name, the metadata as JSON
//! under the header key `shopfloor`) and a JSON sidecar beside it (`detector.safetensors` →
//! `detector.json`) with the same metadata for people: the spec, the threshold, the test
//! metrics and the command that produced it. The container (header, format check, atomic
//! write) is `shopfloor_nn::tensor_file`, shared with the policy checkpoints.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shopfloor_nn::tensor_file::{self, NamedTensor, TensorFileError, TensorFileMeta, TensorMap};

use crate::SafetyError;
use crate::model::{DetectorNet, DetectorSpec};

pub use shopfloor_nn::tensor_file::sidecar;

/// `format` of the metadata.
pub const FORMAT: &str = "shopfloor-detector";
/// Version of the format this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// Test-set figures of a trained detector.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TestMetrics {
    /// Frames in the test split.
    pub frames: u64,
    /// Fraction classified correctly at `threshold`.
    pub accuracy: f64,
    /// True positives / predicted positives.
    pub precision: f64,
    /// True positives / actual positives.
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
    /// Mean binary cross-entropy.
    pub loss: f64,
    /// Confusion matrix counts.
    pub true_positives: u64,
    /// Predicted person, no person near.
    pub false_positives: u64,
    /// Predicted no person, no person near.
    pub true_negatives: u64,
    /// Predicted no person, a person near.
    pub false_negatives: u64,
    /// The probability threshold the figures use.
    pub threshold: f32,
}

/// Metadata stored in the checkpoint and its sidecar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectorMeta {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// shopfloor version that wrote it.
    pub shopfloor_version: String,
    /// The network.
    pub spec: DetectorSpec,
    /// Probability threshold recommended for the arbiter.
    pub threshold: f32,
    /// Label definition the detector was trained on.
    pub label: String,
    /// Near distance of the labels, metres.
    pub near_distance: f64,
    /// Training details (dataset, epochs, seed, ...), free-form.
    pub training: serde_json::Value,
    /// Test-set figures.
    pub test: Option<TestMetrics>,
}

impl TensorFileMeta for DetectorMeta {
    const FORMAT: &'static str = FORMAT;
    const FORMAT_VERSION: u32 = FORMAT_VERSION;

    fn other_format(found: &str) -> Option<String> {
        (found == "shopfloor-checkpoint").then(|| {
            "this is a policy checkpoint (from `shopfloor train`), not a person detector (from \
             `shopfloor detector train`)"
                .into()
        })
    }
}

/// A checkpoint read from disk.
#[derive(Debug, Clone)]
pub struct DetectorCheckpoint {
    /// The metadata.
    pub meta: DetectorMeta,
    tensors: TensorMap,
    path: PathBuf,
}

/// Writes `net` with `meta` to `path` (atomically) and its sidecar.
pub fn write(path: &Path, net: &DetectorNet, meta: &DetectorMeta) -> Result<(), SafetyError> {
    let tensors: Vec<NamedTensor> = net
        .params()
        .named_tensors("")
        .into_iter()
        .map(|(n, t)| {
            let shape = t.dims().to_vec();
            let data = t.flatten_all()?.to_vec1::<f32>()?;
            Ok((n, shape, data))
        })
        .collect::<Result<_, candle_core::Error>>()?;
    tensor_file::write(path, meta, &tensors).map_err(SafetyError::from)
}

impl From<TensorFileError> for SafetyError {
    fn from(e: TensorFileError) -> Self {
        match e {
            TensorFileError::Missing { path } => SafetyError::MissingCheckpoint { path },
            TensorFileError::Io { path, source } => SafetyError::Io { path, source },
            TensorFileError::Corrupt { path, reason } => SafetyError::Corrupt {
                path,
                reason: reason.to_string(),
            },
        }
    }
}

impl DetectorCheckpoint {
    /// Reads and checks a checkpoint file.
    pub fn read(path: &Path) -> Result<Self, SafetyError> {
        let file = tensor_file::read::<DetectorMeta>(path)?;
        Ok(Self {
            meta: file.meta,
            tensors: file.tensors,
            path: path.to_path_buf(),
        })
    }

    /// The network with the stored parameters.
    pub fn into_net(self) -> Result<DetectorNet, SafetyError> {
        let channels = self.meta.spec.input[0];
        if channels != crate::input::CHANNELS {
            return Err(SafetyError::Corrupt {
                path: self.path.clone(),
                reason: format!(
                    "its input has {channels} channels; detectors read {} (RGBD)",
                    crate::input::CHANNELS
                ),
            });
        }
        let stored = self.tensors.values().map(|(_, v)| v.len()).sum();
        let net = DetectorNet::new_bounded(self.meta.spec.clone(), 0, stored).map_err(|e| {
            SafetyError::Corrupt {
                path: self.path.clone(),
                reason: format!("its metadata describes no usable detector: {e}"),
            }
        })?;
        net.params()
            .load_from("", |name| {
                let (shape, data) = self.tensors.get(name)?;
                candle_core::Tensor::from_slice(data, shape.as_slice(), &candle_core::Device::Cpu)
                    .ok()
            })
            .map_err(|reason| SafetyError::Corrupt {
                path: self.path.clone(),
                reason,
            })?;
        Ok(net)
    }
}
