//! The detector checkpoint: one safetensors file (f32 parameters by name, the metadata as JSON
//! under the header key `shopfloor`) and a JSON sidecar beside it (`detector.safetensors` →
//! `detector.json`) with the same metadata for people: the spec, the threshold, the test
//! metrics and the command that produced it.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, SafeTensors, View};
use serde::{Deserialize, Serialize};

use crate::SafetyError;
use crate::model::{DetectorNet, DetectorSpec};

/// `format` of the metadata.
pub const FORMAT: &str = "shopfloor-detector";
/// Version of the format this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
const METADATA_KEY: &str = "shopfloor";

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

/// A checkpoint read from disk.
#[derive(Debug, Clone)]
pub struct DetectorCheckpoint {
    /// The metadata.
    pub meta: DetectorMeta,
    tensors: HashMap<String, (Vec<usize>, Vec<f32>)>,
    path: PathBuf,
}

struct F32View<'a> {
    shape: &'a [usize],
    data: &'a [f32],
}

impl View for F32View<'_> {
    fn dtype(&self) -> Dtype {
        Dtype::F32
    }
    fn shape(&self) -> &[usize] {
        self.shape
    }
    fn data(&self) -> Cow<'_, [u8]> {
        let mut b = Vec::with_capacity(self.data.len() * 4);
        for x in self.data {
            b.extend_from_slice(&x.to_le_bytes());
        }
        Cow::Owned(b)
    }
    fn data_len(&self) -> usize {
        self.data.len() * 4
    }
}

/// The sidecar of a checkpoint file (`x.safetensors` → `x.json`).
pub fn sidecar(path: &Path) -> PathBuf {
    path.with_extension("json")
}

/// Writes `net` with `meta` to `path` (atomically) and its sidecar.
pub fn write(path: &Path, net: &DetectorNet, meta: &DetectorMeta) -> Result<(), SafetyError> {
    let tensors: Vec<(String, Vec<usize>, Vec<f32>)> = net
        .params()
        .named_tensors("")
        .into_iter()
        .map(|(n, t)| {
            let shape = t.dims().to_vec();
            let data = t.flatten_all()?.to_vec1::<f32>()?;
            Ok((n, shape, data))
        })
        .collect::<Result<_, candle_core::Error>>()?;
    let json = serde_json::to_string(meta).expect("detector metadata serialises");
    let views: Vec<(String, F32View)> = tensors
        .iter()
        .map(|(n, s, d)| (n.clone(), F32View { shape: s, data: d }))
        .collect();
    let info = HashMap::from([(METADATA_KEY.to_string(), json)]);
    let bytes = safetensors::serialize(views, Some(info)).map_err(|e| SafetyError::Corrupt {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    shopfloor_core::io::write_atomic(path, &bytes).map_err(SafetyError::io(path))?;
    let side = sidecar(path);
    let mut pretty = serde_json::to_string_pretty(meta).expect("detector metadata serialises");
    pretty.push('\n');
    shopfloor_core::io::write_atomic(&side, pretty.as_bytes()).map_err(SafetyError::io(&side))?;
    Ok(())
}

impl DetectorCheckpoint {
    /// Reads and checks a checkpoint file.
    pub fn read(path: &Path) -> Result<Self, SafetyError> {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(SafetyError::MissingCheckpoint {
                    path: path.to_path_buf(),
                });
            }
            Err(source) => {
                return Err(SafetyError::Io {
                    path: path.to_path_buf(),
                    source,
                });
            }
        };
        Self::from_bytes(&bytes, path).map_err(|reason| SafetyError::Corrupt {
            path: path.to_path_buf(),
            reason,
        })
    }

    fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, String> {
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| format!("not a safetensors file: {e}"))?;
        let json = header
            .metadata()
            .as_ref()
            .and_then(|m| m.get(METADATA_KEY))
            .ok_or("the safetensors header has no shopfloor metadata")?;
        let probe: serde_json::Value =
            serde_json::from_str(json).map_err(|e| format!("metadata JSON: {e}"))?;
        match probe.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some("shopfloor-checkpoint") => {
                return Err(
                    "this is a policy checkpoint (from `shopfloor train`), not a person \
                            detector (from `shopfloor detector train`)"
                        .into(),
                );
            }
            _ => return Err(format!("metadata `format` is not `{FORMAT}`")),
        }
        let version = probe.get("format_version").and_then(|v| v.as_u64());
        if version != Some(FORMAT_VERSION as u64) {
            return Err(format!(
                "format_version {version:?} is not supported (this build reads {FORMAT_VERSION})"
            ));
        }
        let meta: DetectorMeta =
            serde_json::from_str(json).map_err(|e| format!("metadata: {e}"))?;
        let st = SafeTensors::deserialize(bytes).map_err(|e| format!("safetensors: {e}"))?;
        let mut tensors = HashMap::new();
        for (name, view) in st.tensors() {
            if view.dtype() != Dtype::F32 {
                return Err(format!(
                    "tensor `{name}` is {:?}, expected F32",
                    view.dtype()
                ));
            }
            let data: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            tensors.insert(name, (view.shape().to_vec(), data));
        }
        Ok(Self {
            meta,
            tensors,
            path: path.to_path_buf(),
        })
    }

    /// The network with the stored parameters.
    pub fn into_net(self) -> Result<DetectorNet, SafetyError> {
        let net = DetectorNet::new(self.meta.spec.clone(), 0)?;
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
