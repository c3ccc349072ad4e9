//! The detector dataset: RGB-D frames rendered by the simulator's camera from varied robot
//! poses and people placements, each labelled from ground truth (positive when a person is
//! near, see [`crate::detector`]), in safetensors shards with a `manifest.json`.
//!
//! **Scenes.** Every frame is drawn from its own ChaCha stream `detector.<split>` of
//! `(seed, frame index)`: the splits' streams are disjoint, so no scene of the test split is
//! seen in training, and a frame does not depend on how many frames come before it or on the
//! thread count. A frame places the robot at a random free pose of the scenario's floor, a few
//! people at random free spots, a few *look-alikes* and then one thing its kind asks for, in
//! view of the camera. With the paper's plain bodies (`people.appearance.body: Cylinder`),
//! look-alikes are upright cylinders and posts of person size in random colours whose hue
//! differs from the person colour (a chromaticity distance of at least 0.12, so that no shading
//! makes one a person). With `Human` bodies every person gets a look drawn from
//! `people.appearance` (sizes, clothing, skin; facing, gait phase and walking speed drawn too),
//! and look-alikes wear the people's colours: plain cylinders and boxes and two-tone stacks (a
//! wide lower block under a narrower upper one) in clothing or skin colours drawn from the same
//! ranges, so colour alone cannot tell them apart and the detector must read shape:
//!
//! | kind | label | what is placed in view |
//! |---|---|---|
//! | `near` | 1 | a person within `near_distance` |
//! | `near_clutter` | 1 | a person within `near_distance` and a look-alike beside it |
//! | `empty` | 0 | nothing (people and look-alikes may still be anywhere) |
//! | `far` | 0 | a person beyond `near_distance` (hard negative; half of them within 1.5 m of it) |
//! | `lookalike` | 0 | a person-sized look-alike within `near_distance` (hard negative) |
//!
//! With `plain_share` above 0 that share of the frames (drawn per frame from the stream
//! `detector.<split>.body`) shows plain cylinder bodies in `people.colour`, the rest the
//! scenario's own, so one detector learns both.
//!
//! Even frame indices are positives and odd ones negatives, so the classes are balanced
//! exactly. A draw whose rendered label disagrees with its kind's label is drawn again from
//! the same stream.
//!
//! **Files.** `manifest.json` (counts per split and kind, seeds and streams, shapes, the label
//! definition, the scenario's name and content hash) and `<split>-<k>.safetensors` shards with
//! `images` (u8 `[n, 4, H, W]`, see [`crate::input`]), `labels` (u8 `[n]`), `kinds` (u8 `[n]`,
//! index into [`KINDS`]), `person_depth` (f32 `[n]`, the nearest visible person pixel's
//! depth, -1 when none is in view), `person_pixels` (u16 `[n]`, the pixels of people within
//! `near_distance`) and `person_hue` (f32 `[n]`, the top's hue in degrees of the person the
//! kind placed, -1 for `empty` and `lookalike` frames and for plain or pinned bodies). Generation is deterministic: the same arguments give the
//! same bytes.

mod frames;

pub use frames::FrameGenerator;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use shopfloor_core::scenario::Scenario;

use crate::SafetyError;

/// `format` of the manifest.
pub const FORMAT: &str = "shopfloor-detector-dataset";
/// The frame kinds, by code.
pub const KINDS: [&str; 5] = ["near", "near_clutter", "empty", "far", "lookalike"];
/// The splits, in order.
pub const SPLITS: [&str; 3] = ["train", "val", "test"];
/// Manifest file name.
pub const MANIFEST: &str = "manifest.json";

/// What to generate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetConfig {
    /// Frames in all splits together.
    pub frames: usize,
    /// Seed of every split's stream.
    pub seed: u64,
    /// A person is near within this depth, metres (the scenario's `safety.near_distance`).
    pub near_distance: f64,
    /// Fraction of the frames in the validation split.
    pub val_fraction: f64,
    /// Fraction of the frames in the test split.
    pub test_fraction: f64,
    /// Frames per shard file.
    pub shard_frames: usize,
    /// Up to this many people besides the one a kind places.
    pub max_people: usize,
    /// Up to this many look-alikes besides the one a kind places.
    pub max_lookalikes: usize,
    /// Depth normalisation of the D channel, metres (see [`crate::input`]).
    pub depth_range: f64,
    /// Scenario fields the command line set (`--set PATH=RON`), recorded for the record; the
    /// scenario hash already covers their effect.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<(String, String)>,
    /// Share of frames whose people are plain cylinders in `people.colour` (the default body,
    /// `people.appearance` left out), beside frames with the scenario's own bodies; which one
    /// a frame gets is drawn from its own stream `detector.<split>.body`. 0 (the default) keeps
    /// the scenario's bodies everywhere.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub plain_share: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl DatasetConfig {
    /// Defaults for `frames` frames of `seed`: 70/15/15 split, shards of 4096, up to 3 more
    /// people and 4 look-alikes.
    pub fn new(frames: usize, seed: u64, near_distance: f64) -> Self {
        Self {
            frames,
            seed,
            near_distance,
            val_fraction: 0.15,
            test_fraction: 0.15,
            shard_frames: 4096,
            max_people: 3,
            max_lookalikes: 4,
            depth_range: 2.0 * near_distance,
            overrides: Vec::new(),
            plain_share: 0.0,
        }
    }

    /// Frames per split (train, val, test), each even so that the classes balance.
    pub fn split_sizes(&self) -> Result<[usize; 3], SafetyError> {
        let even = |x: f64| ((x / 2.0).round() as usize) * 2;
        let (vf, tf) = (self.val_fraction, self.test_fraction);
        if !(0.0..1.0).contains(&vf) || !(0.0..1.0).contains(&tf) || vf + tf >= 1.0 {
            return Err(SafetyError::Invalid(format!(
                "split fractions val {vf} and test {tf} must be in [0, 1) and leave frames for training"
            )));
        }
        let val = even(self.frames as f64 * vf).max(2);
        let test = even(self.frames as f64 * tf).max(2);
        let train = (self.frames.saturating_sub(val + test) / 2) * 2;
        if train < 2 || self.frames < 6 {
            return Err(SafetyError::Invalid(format!(
                "--frames {} is too few: every split needs at least one frame per class (use 12 or more)",
                self.frames
            )));
        }
        if !(0.0..=1.0).contains(&self.plain_share) {
            return Err(SafetyError::Invalid(format!(
                "the plain-body share {} is out of range: allowed [0, 1]",
                self.plain_share
            )));
        }
        if self.shard_frames == 0 {
            return Err(SafetyError::Invalid("shard size must be at least 1".into()));
        }
        if self.near_distance.is_nan() || self.near_distance <= 0.0 {
            return Err(SafetyError::Invalid(
                "near distance must be positive".into(),
            ));
        }
        if self.depth_range.is_nan() || self.depth_range <= self.near_distance {
            return Err(SafetyError::Invalid(format!(
                "depth range {} m must exceed the near distance {} m",
                self.depth_range, self.near_distance
            )));
        }
        Ok([train, val, test])
    }
}

/// One shard file of a split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// File name in the dataset folder.
    pub file: String,
    /// Frames in it.
    pub frames: usize,
    /// SHA-256 of the file.
    pub sha256: String,
}

/// One split in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitInfo {
    /// `train`, `val` or `test`.
    pub name: String,
    /// The ChaCha stream its frames are drawn from, with `(seed, frame index)`.
    pub stream: String,
    /// Frames.
    pub frames: usize,
    /// Frames labelled 1.
    pub positives: usize,
    /// Frames labelled 0.
    pub negatives: usize,
    /// Frames per kind.
    pub kinds: BTreeMap<String, usize>,
    /// Shard files in order.
    pub shards: Vec<ShardInfo>,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// Format version (1).
    pub format_version: u32,
    /// shopfloor version that wrote it.
    pub shopfloor_version: String,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's content hash.
    pub scenario_hash: String,
    /// What was asked for.
    pub config: DatasetConfig,
    /// `[channels, height, width]` of a frame.
    pub shape: [usize; 3],
    /// Depth normalisation of the D channel, metres (`config.depth_range`).
    pub depth_range: f64,
    /// The label definition, in words.
    pub label: String,
    /// Kind codes, in order.
    pub kinds: Vec<String>,
    /// The splits.
    pub splits: Vec<SplitInfo>,
}

/// A rendered, labelled frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// `4 x H x W` detector bytes.
    pub image: Vec<u8>,
    /// 1 when a person is near.
    pub label: u8,
    /// Index into [`KINDS`].
    pub kind: u8,
    /// Nearest visible person pixel's depth, -1 when none.
    pub person_depth: f32,
    /// Pixels of people within the near distance.
    pub person_pixels: u16,
    /// Top hue of the person the kind placed, degrees; -1 when none or not drawn.
    pub person_hue: f32,
}

/// A split loaded into memory.
#[derive(Debug, Clone, Default)]
pub struct Split {
    /// Frames, `frame_len` bytes each, back to back.
    pub images: Vec<u8>,
    /// Labels.
    pub labels: Vec<u8>,
    /// Kinds.
    pub kinds: Vec<u8>,
    /// Nearest visible person pixel's depth per frame, -1 when none.
    pub person_depth: Vec<f32>,
    /// Pixels of people within the near distance, per frame.
    pub person_pixels: Vec<u16>,
    /// Top hue of the placed person per frame, degrees, -1 when none (empty for datasets
    /// written before hues were recorded).
    pub person_hue: Vec<f32>,
    /// Bytes per frame.
    pub frame_len: usize,
}

impl Split {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.labels.len()
    }
    /// Whether it has no frames.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
    /// Frame `i`'s bytes.
    pub fn image(&self, i: usize) -> &[u8] {
        &self.images[i * self.frame_len..(i + 1) * self.frame_len]
    }
}

/// The label definition written into manifests and checkpoints.
pub fn label_definition(near_distance: f64) -> String {
    format!(
        "1 when at least one pixel is labelled Person with depth <= {near_distance} m \
         (a visible person near the camera), else 0"
    )
}

fn write_shard(path: &Path, samples: &[Sample], shape: [usize; 3]) -> Result<String, SafetyError> {
    let n = samples.len();
    let images: Vec<u8> = samples
        .iter()
        .flat_map(|s| s.image.iter().copied())
        .collect();
    let labels: Vec<u8> = samples.iter().map(|s| s.label).collect();
    let kinds: Vec<u8> = samples.iter().map(|s| s.kind).collect();
    let depth: Vec<u8> = samples
        .iter()
        .flat_map(|s| s.person_depth.to_le_bytes())
        .collect();
    let pixels: Vec<u8> = samples
        .iter()
        .flat_map(|s| s.person_pixels.to_le_bytes())
        .collect();
    let hues: Vec<u8> = samples
        .iter()
        .flat_map(|s| s.person_hue.to_le_bytes())
        .collect();
    let corrupt = |e: safetensors::SafeTensorError| SafetyError::Corrupt {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let views = vec![
        (
            "images",
            TensorView::new(Dtype::U8, vec![n, shape[0], shape[1], shape[2]], &images)
                .map_err(corrupt)?,
        ),
        (
            "labels",
            TensorView::new(Dtype::U8, vec![n], &labels).map_err(corrupt)?,
        ),
        (
            "kinds",
            TensorView::new(Dtype::U8, vec![n], &kinds).map_err(corrupt)?,
        ),
        (
            "person_depth",
            TensorView::new(Dtype::F32, vec![n], &depth).map_err(corrupt)?,
        ),
        (
            "person_pixels",
            TensorView::new(Dtype::U16, vec![n], &pixels).map_err(corrupt)?,
        ),
        (
            "person_hue",
            TensorView::new(Dtype::F32, vec![n], &hues).map_err(corrupt)?,
        ),
    ];
    let bytes = safetensors::serialize(views, None).map_err(corrupt)?;
    shopfloor_core::io::write_atomic(path, &bytes).map_err(SafetyError::io(path))?;
    Ok(hex::encode(Sha256::digest(&bytes)))
}

/// Generates the dataset into `out` (created; must not hold a manifest already), calling
/// `progress(frames_done)` as frames finish. Returns the manifest.
pub fn generate(
    scenario: &Scenario,
    cfg: &DatasetConfig,
    out: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Manifest, SafetyError> {
    generate_resumable(scenario, cfg, out, false, progress)
}

/// [`generate`], shard by shard, recording each finished shard in `dataset_progress.json`
/// ([`PROGRESS`]); the manifest is written last. With `resume`, a folder left by an interrupted
/// run of the same arguments keeps its complete shards (their digests checked) and gets the
/// rest, and a finished dataset of the same arguments is returned as it is; either way the
/// files are the bytes an uninterrupted run writes.
pub fn generate_resumable(
    scenario: &Scenario,
    cfg: &DatasetConfig,
    out: &Path,
    resume: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Manifest, SafetyError> {
    let sizes = cfg.split_sizes()?;
    let manifest_path = out.join(MANIFEST);
    if manifest_path.exists() {
        return finished_dataset(scenario, cfg, out, resume);
    }
    std::fs::create_dir_all(out).map_err(SafetyError::io(out))?;
    let generator = FrameGenerator::new(scenario, cfg.clone())?;
    let cam = &scenario.sensors.camera;
    let shape = [
        crate::input::CHANNELS,
        cam.height as usize,
        cam.width as usize,
    ];
    let mut done = GenerationProgress {
        scenario_hash: scenario.content_hash(),
        config: cfg.clone(),
        shape,
        shards: BTreeMap::new(),
    };
    let progress_path = out.join(PROGRESS);
    if resume {
        shopfloor_core::io::remove_stale_temps(out).map_err(SafetyError::io(out))?;
        if let Some(found) = GenerationProgress::read(&progress_path)?
            && (&found.scenario_hash, &found.config, found.shape)
                == (&done.scenario_hash, &done.config, done.shape)
        {
            done.shards = found.shards;
        }
    }
    let writer = ShardWriter {
        generator: &generator,
        out,
        progress_path: &progress_path,
        shape,
        shard_frames: cfg.shard_frames,
        progress,
    };
    let mut splits = Vec::new();
    for (name, &n) in SPLITS.iter().zip(&sizes) {
        splits.push(writer.split(name, n, &mut done)?);
    }
    let manifest = Manifest {
        format: FORMAT.into(),
        format_version: 1,
        shopfloor_version: shopfloor_core::VERSION.into(),
        scenario: scenario.name.clone(),
        scenario_hash: scenario.content_hash(),
        config: cfg.clone(),
        shape,
        depth_range: cfg.depth_range,
        label: label_definition(cfg.near_distance),
        kinds: KINDS.iter().map(|k| k.to_string()).collect(),
        splits,
    };
    let mut json = serde_json::to_string_pretty(&manifest).expect("manifests serialise");
    json.push('\n');
    shopfloor_core::io::write_atomic(&manifest_path, json.as_bytes())
        .map_err(SafetyError::io(&manifest_path))?;
    match std::fs::remove_file(&progress_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(SafetyError::io(&progress_path)(e));
        }
        _ => {}
    }
    Ok(manifest)
}

/// Writes a split's shards (or keeps those a resumed run finished), noting each in the
/// progress file as it lands.
struct ShardWriter<'a> {
    generator: &'a FrameGenerator,
    out: &'a Path,
    progress_path: &'a Path,
    shape: [usize; 3],
    shard_frames: usize,
    progress: &'a (dyn Fn(u64) + Sync),
}

impl ShardWriter<'_> {
    /// The `n` frames of split `name`, in shards of `shard_frames`.
    fn split(
        &self,
        name: &str,
        n: usize,
        done: &mut GenerationProgress,
    ) -> Result<SplitInfo, SafetyError> {
        let mut shards = Vec::new();
        let (mut positives, mut kinds) = (0, BTreeMap::new());
        for (k, start) in (0..n).step_by(self.shard_frames).enumerate() {
            let file = format!("{name}-{k:03}.safetensors");
            let end = (start + self.shard_frames).min(n);
            let record = match done.complete(self.out, &file)? {
                Some(r) => {
                    (self.progress)((end - start) as u64);
                    r
                }
                None => {
                    let r = make_shard(
                        self.generator,
                        name,
                        start..end,
                        &self.out.join(&file),
                        self.shape,
                        self.progress,
                    )?;
                    done.shards.insert(file.clone(), r.clone());
                    done.write(self.progress_path)?;
                    r
                }
            };
            positives += record.positives;
            for (kind, c) in &record.kinds {
                *kinds.entry(kind.clone()).or_insert(0) += c;
            }
            shards.push(ShardInfo {
                file,
                frames: end - start,
                sha256: record.sha256,
            });
        }
        Ok(SplitInfo {
            name: name.to_string(),
            stream: format!("detector.{name}"),
            frames: n,
            positives,
            negatives: n - positives,
            kinds,
            shards,
        })
    }
}

/// The manifest already in `out`: with `resume`, a dataset of the same scenario and
/// arguments is done; anything else is refused.
fn finished_dataset(
    scenario: &Scenario,
    cfg: &DatasetConfig,
    out: &Path,
    resume: bool,
) -> Result<Manifest, SafetyError> {
    if resume {
        let found = Dataset::open(out)?.manifest;
        if found.scenario_hash == scenario.content_hash() && &found.config == cfg {
            return Ok(found);
        }
        return Err(SafetyError::Invalid(format!(
            "{} holds a dataset made from another scenario or with other arguments; choose \
             another --out or delete it",
            out.display()
        )));
    }
    Err(SafetyError::Invalid(format!(
        "{} already holds a dataset; choose another --out or delete it",
        out.display()
    )))
}

/// Renders frames `range` of `split` into the shard file `path`.
fn make_shard(
    generator: &FrameGenerator,
    split: &str,
    range: std::ops::Range<usize>,
    path: &Path,
    shape: [usize; 3],
    progress: &(dyn Fn(u64) + Sync),
) -> Result<ShardRecord, SafetyError> {
    let samples: Vec<Sample> = (range.start as u64..range.end as u64)
        .into_par_iter()
        .map(|i| {
            let s = generator.sample(split, i);
            progress(1);
            s
        })
        .collect::<Result<_, _>>()?;
    let mut kinds = BTreeMap::new();
    for s in &samples {
        *kinds.entry(KINDS[s.kind as usize].to_string()).or_insert(0) += 1;
    }
    Ok(ShardRecord {
        sha256: write_shard(path, &samples, shape)?,
        positives: samples.iter().filter(|s| s.label == 1).count(),
        kinds,
    })
}

/// Name of the file that records the finished shards of a dataset being generated (removed
/// once the manifest is written).
pub const PROGRESS: &str = "dataset_progress.json";

/// A finished shard, as the progress file records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ShardRecord {
    sha256: String,
    positives: usize,
    kinds: BTreeMap<String, usize>,
}

/// `dataset_progress.json`: what is being generated and the shards finished so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct GenerationProgress {
    scenario_hash: String,
    config: DatasetConfig,
    shape: [usize; 3],
    shards: BTreeMap<String, ShardRecord>,
}

impl GenerationProgress {
    /// The progress file at `path`, if there is one it can read.
    fn read(path: &Path) -> Result<Option<Self>, SafetyError> {
        match std::fs::read_to_string(path) {
            Ok(text) => Ok(serde_json::from_str(&text).ok()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(SafetyError::io(path)(e)),
        }
    }

    fn write(&self, path: &Path) -> Result<(), SafetyError> {
        let json = serde_json::to_string(self).expect("progress serialises");
        shopfloor_core::io::write_atomic(path, json.as_bytes()).map_err(SafetyError::io(path))
    }

    /// The record of shard `file` if it is finished and the file on disk still has its digest.
    fn complete(&self, out: &Path, file: &str) -> Result<Option<ShardRecord>, SafetyError> {
        let Some(r) = self.shards.get(file) else {
            return Ok(None);
        };
        let path = out.join(file);
        match std::fs::read(&path) {
            Ok(bytes) if hex::encode(Sha256::digest(&bytes)) == r.sha256 => Ok(Some(r.clone())),
            Ok(_) => Ok(None),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(SafetyError::io(&path)(e)),
        }
    }
}

/// A dataset folder.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The folder.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
}

impl Dataset {
    /// Opens a dataset folder (reads and checks its manifest).
    pub fn open(dir: &Path) -> Result<Self, SafetyError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                SafetyError::Invalid(format!(
                    "{} is not a detector dataset (no {MANIFEST}); make one with `shopfloor detector dataset`",
                    dir.display()
                ))
            } else {
                SafetyError::Io { path: path.clone(), source: e }
            }
        })?;
        let manifest: Manifest = serde_json::from_str(&text).map_err(|e| SafetyError::Corrupt {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        if manifest.format != FORMAT {
            return Err(SafetyError::Corrupt {
                path,
                reason: format!("`format` is `{}`, expected `{FORMAT}`", manifest.format),
            });
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
        })
    }

    /// Loads a split (`train`, `val`, `test`), checking every shard's digest and shapes.
    pub fn load(&self, split: &str) -> Result<Split, SafetyError> {
        let info = self
            .manifest
            .splits
            .iter()
            .find(|s| s.name == split)
            .ok_or_else(|| SafetyError::Invalid(format!("the dataset has no `{split}` split")))?;
        let [c, h, w] = self.manifest.shape;
        let frame_len = c * h * w;
        let mut out = Split {
            frame_len,
            ..Split::default()
        };
        for shard in &info.shards {
            let path = self.dir.join(&shard.file);
            let bytes = std::fs::read(&path).map_err(SafetyError::io(&path))?;
            let corrupt = |reason: String| SafetyError::Corrupt {
                path: path.clone(),
                reason,
            };
            if hex::encode(Sha256::digest(&bytes)) != shard.sha256 {
                return Err(corrupt(
                    "its SHA-256 differs from the manifest's (the file changed)".into(),
                ));
            }
            let st = SafeTensors::deserialize(&bytes).map_err(|e| corrupt(e.to_string()))?;
            let get = |name: &str, shape: &[usize]| -> Result<Vec<u8>, SafetyError> {
                let t = st
                    .tensor(name)
                    .map_err(|e| corrupt(format!("{name}: {e}")))?;
                if t.dtype() != Dtype::U8 || t.shape() != shape {
                    return Err(corrupt(format!(
                        "{name} is {:?} {:?}, expected U8 {shape:?}",
                        t.dtype(),
                        t.shape()
                    )));
                }
                Ok(t.data().to_vec())
            };
            let n = shard.frames;
            out.images.extend(get("images", &[n, c, h, w])?);
            out.labels.extend(get("labels", &[n])?);
            out.kinds.extend(get("kinds", &[n])?);
            if let Ok(t) = st.tensor("person_depth") {
                out.person_depth.extend(
                    t.data()
                        .chunks_exact(4)
                        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                );
            }
            if let Ok(t) = st.tensor("person_pixels") {
                out.person_pixels.extend(
                    t.data()
                        .chunks_exact(2)
                        .map(|c| u16::from_le_bytes([c[0], c[1]])),
                );
            }
            if let Ok(t) = st.tensor("person_hue") {
                out.person_hue.extend(
                    t.data()
                        .chunks_exact(4)
                        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                );
            }
        }
        if out.labels.iter().any(|&l| l > 1) {
            return Err(SafetyError::Invalid(format!(
                "split `{split}` has labels other than 0 and 1"
            )));
        }
        Ok(out)
    }
}
