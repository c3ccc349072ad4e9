//! Target (e): corrupted checkpoints through the real loaders: the shipped policy
//! (`assets/policy_late.safetensors`, `CheckpointPolicy::load`) and the shipped person detector
//! (`assets/detector.safetensors`, `CnnDetector::load`). A file is truncated, bit-flipped, has
//! its header length or header JSON edited (shapes, offsets, dtypes, names, a 100 GB tensor),
//! its tensors reshaped or given NaN/inf weights, or its embedded metadata edited (network sizes
//! of 2^40 units, unknown fusions, another format). Loading must never panic or allocate for
//! sizes the file does not hold; a file that cannot be right must be an error that names the
//! file and says it is corrupt. The JSON sidecar is for people: mutating it changes nothing.

use std::path::{Path, PathBuf};
use std::sync::LazyLock;
use std::sync::atomic::{AtomicU64, Ordering};

use proptest::prelude::*;
use proptest::sample::Index;
use serde_json::Value;
use shopfloor_learn::{CheckpointError, CheckpointPolicy};
use shopfloor_safety::{CnnDetector, SafetyError};

use crate::corpus::{asset, scratch};
use crate::harness::fuzz;
use crate::mutate::{Mutation, apply, mutations};
use crate::scenario_struct::{Edit, apply_edit, edit};

/// One corruption of a checkpoint file.
#[derive(Debug, Clone)]
pub enum Corruption {
    /// Cut the file at an offset (before its end).
    Truncate(Index),
    /// Flip bits anywhere.
    FlipBits(Vec<(Index, u8)>),
    /// Flip bits inside the header.
    FlipHeaderBits(Vec<(Index, u8)>),
    /// Overwrite the 8-byte header length.
    HeaderLength(u64),
    /// Give a tensor another shape (its bytes unchanged).
    Shape(Index, Vec<u64>),
    /// Give a tensor other byte offsets.
    Offsets(Index, u64, u64),
    /// Give a tensor another dtype.
    Dtype(Index, String),
    /// Remove a tensor's entry.
    DropTensor(Index),
    /// Rename a tensor.
    Rename(Index, String),
    /// Reverse a tensor's shape (same element count).
    Transpose(Index),
    /// Overwrite one weight with NaN or an infinity.
    NonFinite(Index, Index, u8),
    /// Edit the embedded metadata's JSON tree.
    Meta(Vec<Edit>),
    /// Mutate the embedded metadata's JSON text.
    MetaText(Vec<Mutation>),
    /// Mutate the sidecar JSON only.
    Sidecar(Vec<Mutation>),
}

impl Corruption {
    /// Whether no file with this corruption can be a valid checkpoint.
    fn always_bad(&self) -> bool {
        matches!(
            self,
            Corruption::Truncate(_)
                | Corruption::HeaderLength(_)
                | Corruption::DropTensor(_)
                | Corruption::Rename(..)
                | Corruption::NonFinite(..)
        )
    }
}

fn bits() -> impl Strategy<Value = Vec<(Index, u8)>> {
    prop::collection::vec((any::<Index>(), 0u8..8), 1..8)
}

fn corruption() -> impl Strategy<Value = Corruption> {
    let dims = prop::collection::vec(
        prop_oneof![
            0u64..70,
            Just(1 << 20),
            Just(25_000_000_000),
            Just(u64::MAX)
        ],
        0..4,
    );
    prop_oneof![
        2 => any::<Index>().prop_map(Corruption::Truncate),
        2 => bits().prop_map(Corruption::FlipBits),
        2 => bits().prop_map(Corruption::FlipHeaderBits),
        1 => prop_oneof![Just(0u64), Just(7), Just(1 << 40), Just(u64::MAX), any::<u64>(), 1u64..2000]
            .prop_map(Corruption::HeaderLength),
        2 => (any::<Index>(), dims).prop_map(|(i, d)| Corruption::Shape(i, d)),
        1 => (any::<Index>(), prop_oneof![0u64..1000, Just(100_000_000_000)], prop_oneof![0u64..500_000, Just(100_000_000_000), Just(u64::MAX)])
            .prop_map(|(i, a, b)| Corruption::Offsets(i, a, b)),
        1 => (any::<Index>(), prop::sample::select(vec!["F16", "BF16", "F64", "I64", "U8", "BOOL", "F8_E4M3", "XX"]))
            .prop_map(|(i, d)| Corruption::Dtype(i, d.to_string())),
        1 => any::<Index>().prop_map(Corruption::DropTensor),
        1 => (any::<Index>(), "[a-z.]{1,12}").prop_map(|(i, n)| Corruption::Rename(i, format!("x{n}"))),
        1 => any::<Index>().prop_map(Corruption::Transpose),
        2 => (any::<Index>(), any::<Index>(), 0u8..3).prop_map(|(t, k, w)| Corruption::NonFinite(t, k, w)),
        4 => prop::collection::vec(edit(), 1..=3).prop_map(Corruption::Meta),
        1 => mutations().prop_map(Corruption::MetaText),
        1 => mutations().prop_map(Corruption::Sidecar),
    ]
}

/// A safetensors file split into its header JSON and its data.
fn split(bytes: &[u8]) -> (serde_json::Map<String, Value>, Vec<u8>) {
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    (header.as_object().unwrap().clone(), bytes[8 + n..].to_vec())
}

fn join(header: &serde_json::Map<String, Value>, data: &[u8]) -> Vec<u8> {
    let json = serde_json::to_vec(header).unwrap();
    let mut out = (json.len() as u64).to_le_bytes().to_vec();
    out.extend(json);
    out.extend(data);
    out
}

/// Tensor names of a header, sorted.
fn names(header: &serde_json::Map<String, Value>) -> Vec<String> {
    header
        .keys()
        .filter(|k| *k != "__metadata__")
        .cloned()
        .collect()
}

/// Applies `c` to a file's bytes; the sidecar text is returned changed only by `Sidecar`.
fn corrupt(bytes: &[u8], c: &Corruption) -> Vec<u8> {
    let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let (mut header, mut data) = split(bytes);
    let tensors = names(&header);
    let tensor = |i: &Index| tensors[i.index(tensors.len())].clone();
    let flip = |b: &mut [u8], list: &[(Index, u8)], range: std::ops::Range<usize>| {
        for (i, bit) in list {
            b[range.start + i.index(range.len())] ^= 1 << bit;
        }
    };
    match c {
        Corruption::Truncate(i) => return bytes[..i.index(bytes.len())].to_vec(),
        Corruption::FlipBits(list) => {
            let mut b = bytes.to_vec();
            flip(&mut b, list, 0..bytes.len());
            return b;
        }
        Corruption::FlipHeaderBits(list) => {
            let mut b = bytes.to_vec();
            flip(&mut b, list, 0..8 + header_len);
            return b;
        }
        Corruption::HeaderLength(n) => {
            let mut b = bytes.to_vec();
            let n = if *n == header_len as u64 { n + 1 } else { *n };
            b[..8].copy_from_slice(&n.to_le_bytes());
            return b;
        }
        Corruption::Shape(i, dims) => header[tensor(i).as_str()]["shape"] = serde_json::json!(dims),
        Corruption::Offsets(i, a, b) => {
            header[tensor(i).as_str()]["data_offsets"] = serde_json::json!([a, b])
        }
        Corruption::Dtype(i, d) => header[tensor(i).as_str()]["dtype"] = Value::String(d.clone()),
        Corruption::DropTensor(i) => {
            header.remove(&tensor(i));
        }
        Corruption::Rename(i, name) => {
            let v = header.remove(&tensor(i)).unwrap();
            header.insert(name.clone(), v);
        }
        Corruption::Transpose(i) => {
            let t = &mut header[tensor(i).as_str()]["shape"];
            let mut dims = t.as_array().unwrap().clone();
            dims.reverse();
            if dims.len() == 1 {
                dims.push(serde_json::json!(1));
            }
            *t = Value::Array(dims);
        }
        Corruption::NonFinite(i, k, which) => {
            let offsets = &header[tensor(i).as_str()]["data_offsets"];
            let (s, e) = (
                offsets[0].as_u64().unwrap() as usize,
                offsets[1].as_u64().unwrap() as usize,
            );
            let at = s + 4 * k.index(((e - s) / 4).max(1));
            let x = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][*which as usize];
            data[at..at + 4].copy_from_slice(&x.to_le_bytes());
        }
        Corruption::Meta(edits) => {
            let meta = &mut header["__metadata__"]["shopfloor"];
            let mut tree: Value = serde_json::from_str(meta.as_str().unwrap()).unwrap();
            for e in edits {
                apply_edit(&mut tree, e);
            }
            *meta = Value::String(tree.to_string());
        }
        Corruption::MetaText(muts) => {
            let meta = &mut header["__metadata__"]["shopfloor"];
            *meta = Value::String(apply(meta.as_str().unwrap(), muts));
        }
        Corruption::Sidecar(_) => return bytes.to_vec(),
    }
    join(&header, &data)
}

static POLICY: LazyLock<Vec<u8>> = LazyLock::new(|| asset("policy_late.safetensors"));
static POLICY_JSON: LazyLock<String> =
    LazyLock::new(|| String::from_utf8(asset("policy_late.json")).unwrap());
static DETECTOR: LazyLock<Vec<u8>> = LazyLock::new(|| asset("detector.safetensors"));
static DETECTOR_JSON: LazyLock<String> =
    LazyLock::new(|| String::from_utf8(asset("detector.json")).unwrap());

/// Writes the corrupted file and its sidecar under a fresh name; returns the file's path.
fn write_case(tag: &str, bytes: &[u8], sidecar: &str, c: &Corruption) -> PathBuf {
    static N: AtomicU64 = AtomicU64::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let path = scratch(tag, &format!("case{n}.safetensors"));
    std::fs::write(&path, corrupt(bytes, c)).unwrap();
    let side = match c {
        Corruption::Sidecar(m) => apply(sidecar, m),
        _ => sidecar.to_string(),
    };
    std::fs::write(path.with_extension("json"), side).unwrap();
    path
}

fn cleanup(path: &Path) {
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(path.with_extension("json"));
}

/// The rule both loaders share: an error names the file and says it is corrupt; a corruption
/// no valid file can have is an error; a sidecar change is not.
fn judge(c: &Corruption, path: &Path, result: Result<(), (String, bool)>) -> Result<(), String> {
    match result {
        Ok(()) if c.always_bad() => Err(format!("{c:?} loaded without an error")),
        Ok(()) => Ok(()),
        Err((m, _)) if matches!(c, Corruption::Sidecar(_)) => {
            Err(format!("a mutated sidecar broke loading: {m}"))
        }
        Err((m, corrupt)) => {
            if !m.contains(&path.display().to_string()) {
                Err(format!("the error does not name the file: {m}"))
            } else if !corrupt {
                Err(format!("the error is not a corrupt-file error: {m}"))
            } else {
                Ok(())
            }
        }
    }
}

fn policy_case(c: Corruption) -> Result<(), String> {
    let path = write_case("policy", &POLICY, &POLICY_JSON, &c);
    let result = CheckpointPolicy::load(&path).map(|_| ()).map_err(|e| {
        let corrupt = matches!(
            e,
            CheckpointError::Corrupt { .. } | CheckpointError::Net { .. }
        );
        (e.to_string(), corrupt)
    });
    cleanup(&path);
    judge(&c, &path, result)
}

fn detector_case(c: Corruption) -> Result<(), String> {
    let path = write_case("detector", &DETECTOR, &DETECTOR_JSON, &c);
    let result = CnnDetector::load(&path).map(|_| ()).map_err(|e| {
        let corrupt = matches!(e, SafetyError::Corrupt { .. });
        (e.to_string(), corrupt)
    });
    cleanup(&path);
    judge(&c, &path, result)
}

#[test]
fn corrupted_policy_checkpoints() {
    fuzz("checkpoint_policy", 200, corruption(), policy_case);
}

#[test]
fn corrupted_detector_checkpoints() {
    fuzz("checkpoint_detector", 200, corruption(), detector_case);
}

#[test]
fn shipped_checkpoints_load() {
    CheckpointPolicy::load(crate::corpus::root().join("assets/policy_late.safetensors")).unwrap();
    CnnDetector::load(&crate::corpus::root().join("assets/detector.safetensors")).unwrap();
}
