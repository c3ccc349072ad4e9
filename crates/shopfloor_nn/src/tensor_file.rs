//! The tensor-file container of every shopfloor checkpoint (policies and detectors): f32
//! tensors by name in one safetensors file whose header carries typed JSON metadata under the
//! key [`METADATA_KEY`], and a pretty-printed copy of the same JSON in a sidecar beside it
//! (`x.safetensors` → `x.json`) for people.
//!
//! The metadata type names its `format` and `format_version` ([`TensorFileMeta`]); [`read`]
//! checks both before it parses the rest, so a file of another kind or version is refused with
//! a message that says so. [`write()`] commits the safetensors file with one atomic rename (the
//! tensors and the metadata together) and writes the sidecar just after; loaders read the
//! embedded copy. A truncated or corrupt file is a [`TensorFileError::Corrupt`] naming what is
//! wrong.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, SafeTensorError, SafeTensors, View};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The safetensors metadata key holding the JSON.
pub const METADATA_KEY: &str = "shopfloor";

/// Metadata of one kind of tensor file. The JSON must have the fields `format` (a string) and
/// `format_version` (an integer); the container checks them against these constants on read.
pub trait TensorFileMeta: Serialize + DeserializeOwned {
    /// The `format` of this kind of file (`shopfloor-checkpoint`, `shopfloor-detector`).
    const FORMAT: &'static str;
    /// The `format_version` this build reads and writes.
    const FORMAT_VERSION: u32;

    /// A clearer message than "wrong format" for a file of the other `format` `found`, e.g. a
    /// policy checkpoint where a detector was expected.
    fn other_format(found: &str) -> Option<String> {
        let _ = found;
        None
    }
}

/// A tensor to write: name, shape and row-major values.
pub type NamedTensor = (String, Vec<usize>, Vec<f32>);

/// Tensors read back: `name -> (shape, values)`.
pub type TensorMap = HashMap<String, (Vec<usize>, Vec<f32>)>;

/// A tensor file read from disk.
#[derive(Debug, Clone)]
pub struct TensorFile<M> {
    /// The metadata.
    pub meta: M,
    /// The tensors.
    pub tensors: TensorMap,
}

impl<M> TensorFile<M> {
    /// A tensor as a candle tensor.
    pub fn tensor(&self, name: &str) -> Option<candle_core::Tensor> {
        let (shape, data) = self.tensors.get(name)?;
        candle_core::Tensor::from_slice(data, shape.as_slice(), &candle_core::Device::Cpu).ok()
    }
}

/// Why a tensor file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum TensorFileError {
    /// No file there.
    #[error("{}: no such file", path.display())]
    Missing {
        /// The path tried.
        path: PathBuf,
    },
    /// Reading or writing failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a valid file of this kind (truncated, corrupt, another format or version).
    #[error("{}: {reason}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: ContentError,
    },
}

/// What is wrong with the bytes of a tensor file (or with what was to be written).
#[derive(Debug, thiserror::Error)]
pub enum ContentError {
    /// The file is shorter or longer than its header says.
    #[error(
        "truncated or incomplete safetensors file ({len} bytes, fewer or more than its header \
         describes): {source}"
    )]
    Truncated {
        /// The file's length, bytes.
        len: usize,
        /// What safetensors found.
        source: SafeTensorError,
    },
    /// The bytes are not a safetensors file.
    #[error("not a safetensors file: {0}")]
    NotSafetensors(SafeTensorError),
    /// A safetensors file without shopfloor's metadata.
    #[error("the safetensors header has no shopfloor metadata")]
    NoMetadata,
    /// The metadata is not JSON.
    #[error("metadata JSON: {0}")]
    MetadataJson(serde_json::Error),
    /// A file of another kind (the message says which, where the kind knows it).
    #[error("{0}")]
    OtherFormat(String),
    /// A `format_version` this build does not read.
    #[error("format_version {found:?} is not supported (this build reads {supported})")]
    Version {
        /// The version in the file (none when absent).
        found: Option<u64>,
        /// The version this build reads.
        supported: u32,
    },
    /// The metadata does not have this kind's fields.
    #[error("metadata: {0}")]
    Metadata(serde_json::Error),
    /// The tensors cannot be read.
    #[error("safetensors: {0}")]
    Tensors(SafeTensorError),
    /// A tensor that is not `f32`.
    #[error("tensor `{name}` is {dtype}, expected F32")]
    Dtype {
        /// The tensor.
        name: String,
        /// Its type.
        dtype: String,
    },
    /// A tensor holding NaN or an infinity (no writer stores one).
    #[error("tensor `{name}` is corrupt: value {index} is {value}")]
    NotFinite {
        /// The tensor.
        name: String,
        /// The value's index.
        index: usize,
        /// The value.
        value: f32,
    },
    /// The metadata could not be serialised.
    #[error("metadata: {0}")]
    Serialise(serde_json::Error),
    /// The tensors could not be serialised.
    #[error("safetensors: {0}")]
    Write(SafeTensorError),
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

/// The sidecar of a tensor file (`x.safetensors` → `x.json`).
pub fn sidecar(path: &Path) -> PathBuf {
    path.with_extension("json")
}

/// Serialises tensors and metadata to safetensors bytes (the JSON embedded in the header).
pub fn to_bytes<M: TensorFileMeta>(
    meta: &M,
    tensors: &[NamedTensor],
) -> Result<Vec<u8>, ContentError> {
    let json = serde_json::to_string(meta).map_err(ContentError::Serialise)?;
    let views: Vec<(String, F32View)> = tensors
        .iter()
        .map(|(n, s, d)| (n.clone(), F32View { shape: s, data: d }))
        .collect();
    let info = HashMap::from([(METADATA_KEY.to_string(), json)]);
    safetensors::serialize(views, Some(info)).map_err(ContentError::Write)
}

/// Writes `path` (atomically) and then its sidecar.
pub fn write<M: TensorFileMeta>(
    path: &Path,
    meta: &M,
    tensors: &[NamedTensor],
) -> Result<(), TensorFileError> {
    let bytes = to_bytes(meta, tensors).map_err(|reason| TensorFileError::Corrupt {
        path: path.to_path_buf(),
        reason,
    })?;
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| TensorFileError::Io { path: p, source }
    };
    shopfloor_core::io::write_atomic(path, &bytes).map_err(io(path))?;
    let side = sidecar(path);
    let mut json = serde_json::to_string_pretty(meta).map_err(|e| TensorFileError::Corrupt {
        path: side.clone(),
        reason: ContentError::Serialise(e),
    })?;
    json.push('\n');
    shopfloor_core::io::write_atomic(&side, json.as_bytes()).map_err(io(&side))?;
    Ok(())
}

/// Reads and checks a tensor file.
pub fn read<M: TensorFileMeta>(path: &Path) -> Result<TensorFile<M>, TensorFileError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(TensorFileError::Missing {
                path: path.to_path_buf(),
            });
        }
        Err(source) => {
            return Err(TensorFileError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
    };
    from_bytes(&bytes).map_err(|reason| TensorFileError::Corrupt {
        path: path.to_path_buf(),
        reason,
    })
}

/// Parses safetensors bytes written by [`to_bytes`]: the header, the format and version, the
/// metadata, then the tensors (all f32).
pub fn from_bytes<M: TensorFileMeta>(bytes: &[u8]) -> Result<TensorFile<M>, ContentError> {
    let (_, header) =
        SafeTensors::read_metadata(bytes).map_err(|e| header_error(bytes.len(), e))?;
    let json = header
        .metadata()
        .as_ref()
        .and_then(|m| m.get(METADATA_KEY))
        .ok_or(ContentError::NoMetadata)?;
    check_format::<M>(json)?;
    let meta: M = serde_json::from_str(json).map_err(ContentError::Metadata)?;
    let st = SafeTensors::deserialize(bytes).map_err(ContentError::Tensors)?;
    let mut tensors = HashMap::new();
    for (name, view) in st.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(ContentError::Dtype {
                name,
                dtype: format!("{:?}", view.dtype()),
            });
        }
        let data: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        // No writer stores NaN or infinite parameters; one is a corrupt file (or a diverged
        // run) that would make every output NaN without an error.
        if let Some(index) = data.iter().position(|x| !x.is_finite()) {
            return Err(ContentError::NotFinite {
                name,
                index,
                value: data[index],
            });
        }
        tensors.insert(name, (view.shape().to_vec(), data));
    }
    Ok(TensorFile { meta, tensors })
}

/// The metadata's `format` and `format_version` against `M`'s.
fn check_format<M: TensorFileMeta>(json: &str) -> Result<(), ContentError> {
    let probe: serde_json::Value =
        serde_json::from_str(json).map_err(ContentError::MetadataJson)?;
    match probe.get("format").and_then(|f| f.as_str()) {
        Some(f) if f == M::FORMAT => {}
        found => {
            return Err(ContentError::OtherFormat(
                found
                    .and_then(M::other_format)
                    .unwrap_or_else(|| format!("metadata `format` is not `{}`", M::FORMAT)),
            ));
        }
    }
    let version = probe.get("format_version").and_then(|v| v.as_u64());
    if version != Some(M::FORMAT_VERSION as u64) {
        return Err(ContentError::Version {
            found: version,
            supported: M::FORMAT_VERSION,
        });
    }
    Ok(())
}

/// A header that cannot be read: a file cut short, or not safetensors at all.
fn header_error(len: usize, e: SafeTensorError) -> ContentError {
    match e {
        SafeTensorError::HeaderTooSmall
        | SafeTensorError::InvalidHeaderLength
        | SafeTensorError::MetadataIncompleteBuffer => ContentError::Truncated { len, source: e },
        _ => ContentError::NotSafetensors(e),
    }
}

#[cfg(test)]
mod tests {
    use serde::Deserialize;

    use super::*;

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct ExampleMeta {
        format: String,
        format_version: u32,
        note: String,
    }

    impl TensorFileMeta for ExampleMeta {
        const FORMAT: &'static str = "shopfloor-example";
        const FORMAT_VERSION: u32 = 1;
        fn other_format(found: &str) -> Option<String> {
            (found == "shopfloor-other").then(|| "an other file, not an example".into())
        }
    }

    fn example() -> (ExampleMeta, Vec<NamedTensor>) {
        let meta = ExampleMeta {
            format: ExampleMeta::FORMAT.into(),
            format_version: 1,
            note: "two tensors".into(),
        };
        let tensors = vec![
            ("b.bias".to_string(), vec![3], vec![0.5, -1.0, 2.25]),
            (
                "a.weight".to_string(),
                vec![2, 2],
                vec![1.0, f32::MIN_POSITIVE, -0.0, 1e-7],
            ),
        ];
        (meta, tensors)
    }

    /// The bytes the two checkpoint writers this container replaced (learn's and safety's, the
    /// same code) gave for [`example`], compared against a verbatim copy of them before they
    /// were removed: a change here changes every checkpoint file.
    const EXAMPLE_BYTES_SHA256: &str =
        "3803a3f4840d8b52c02651c88e07d6cf6aede1068285afa06a5c5284cfc68cd9";

    #[test]
    fn bytes_match_the_writers_it_replaced() {
        use sha2::Digest;
        let (meta, tensors) = example();
        let bytes = to_bytes(&meta, &tensors).unwrap();
        assert_eq!(
            hex::encode(sha2::Sha256::digest(&bytes)),
            EXAMPLE_BYTES_SHA256,
            "the container's bytes changed: checkpoints would no longer be byte-identical"
        );
    }

    #[test]
    fn round_trip_and_sidecar() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.safetensors");
        let (meta, tensors) = example();
        write(&path, &meta, &tensors).unwrap();
        let back: TensorFile<ExampleMeta> = read(&path).unwrap();
        assert_eq!(back.meta, meta);
        for (name, shape, data) in &tensors {
            assert_eq!(back.tensors[name], (shape.clone(), data.clone()));
        }
        let side = std::fs::read_to_string(sidecar(&path)).unwrap();
        assert_eq!(side, serde_json::to_string_pretty(&meta).unwrap() + "\n");
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let (meta, tensors) = example();
        let bytes = to_bytes(&meta, &tensors).unwrap();
        let kind = |b: &[u8]| from_bytes::<ExampleMeta>(b).unwrap_err();
        let err = |b: &[u8]| kind(b).to_string();
        assert!(matches!(
            kind(&bytes[..5]),
            ContentError::Truncated { len: 5, .. }
        ));
        assert!(matches!(
            kind(b"not a tensor file at all"),
            ContentError::NotSafetensors(_)
        ));
        assert!(err(&bytes[..bytes.len() - 3]).contains("truncated"));
        assert!(err(&bytes[..5]).contains("truncated"));
        assert!(err(b"not a tensor file at all").contains("not a safetensors file"));

        let mut other = meta.clone();
        other.format = "shopfloor-other".into();
        let b = to_bytes(&other, &tensors).unwrap();
        assert_eq!(err(&b), "an other file, not an example");
        other.format = "something-else".into();
        let b = to_bytes(&other, &tensors).unwrap();
        assert!(err(&b).contains("`format` is not `shopfloor-example`"));
        let mut newer = meta;
        newer.format_version = 2;
        let b = to_bytes(&newer, &tensors).unwrap();
        assert!(err(&b).contains("format_version Some(2) is not supported"));
        assert!(matches!(
            kind(&b),
            ContentError::Version {
                found: Some(2),
                supported: 1
            }
        ));

        let mut nan = tensors.clone();
        nan[0].2[1] = f32::NAN;
        let b = to_bytes(&example().0, &nan).unwrap();
        assert_eq!(err(&b), "tensor `b.bias` is corrupt: value 1 is NaN");
        assert!(matches!(kind(&b), ContentError::NotFinite { index: 1, .. }));

        let dir = tempfile::tempdir().unwrap();
        let missing = read::<ExampleMeta>(&dir.path().join("nope.safetensors"));
        assert!(matches!(missing, Err(TensorFileError::Missing { .. })));
    }
}
