//! Supervised training of a detector on a dataset folder ([`crate::dataset`]): Adam on the
//! mean binary cross-entropy, mini-batches shuffled per epoch from the ChaCha stream
//! `detector.shuffle`, the checkpoint of the epoch with the best validation accuracy kept, and
//! the test split scored once at the end.
//!
//! Writes into the output folder: `training.csv` (per epoch: train loss and accuracy,
//! validation loss and accuracy), `accuracy.png` and `loss.png` (the curves, like the paper's
//! Figures 13 and 14), `test_metrics.json` (accuracy, precision, recall, F1, the confusion
//! matrix and the threshold) and `detector.safetensors` with its sidecar `detector.json`.

use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use shopfloor_core::rng::derive_rng;
use shopfloor_nn::Mode;
use shopfloor_nn::ops::{AdamParams, FusedAdam};

use crate::SafetyError;
use crate::checkpoint::{self, DetectorMeta, TestMetrics};
use crate::dataset::{Dataset, Manifest, Split, label_definition};
use crate::model::{DetectorNet, DetectorSpec, bce_with_logits};
use crate::train_state::{self, BestEpoch, Progress};

pub use crate::train_config::{EpochRow, TrainConfig};

/// What a training run produced.
#[derive(Debug, Clone)]
pub struct TrainReport {
    /// Per-epoch figures.
    pub epochs: Vec<EpochRow>,
    /// The epoch whose parameters were kept (best validation accuracy).
    pub best_epoch: usize,
    /// Test-split figures of the kept parameters.
    pub test: TestMetrics,
    /// Test-split accuracy per frame kind.
    pub by_kind: std::collections::BTreeMap<String, KindAccuracy>,
    /// The checkpoint written.
    pub checkpoint: PathBuf,
}

/// Figures of a network on a split.
pub fn evaluate(
    net: &DetectorNet,
    patches: &[Vec<u8>],
    labels: &[u8],
    threshold: f32,
) -> Result<TestMetrics, SafetyError> {
    Ok(evaluate_with_predictions(net, patches, labels, threshold)?.0)
}

/// Accuracy on the frames of one kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KindAccuracy {
    /// Frames of the kind.
    pub frames: u64,
    /// Fraction classified correctly.
    pub accuracy: f64,
}

/// Accuracy per frame kind (see [`crate::dataset::KINDS`]) of predicted probabilities.
pub fn accuracy_by_kind(
    probabilities: &[f32],
    labels: &[u8],
    kinds: &[u8],
    threshold: f32,
) -> std::collections::BTreeMap<String, KindAccuracy> {
    let mut counts: std::collections::BTreeMap<String, (u64, u64)> = Default::default();
    for ((&p, &y), &k) in probabilities.iter().zip(labels).zip(kinds) {
        let name = crate::dataset::KINDS
            .get(k as usize)
            .copied()
            .unwrap_or("unknown");
        let e = counts.entry(name.to_string()).or_default();
        e.0 += 1;
        e.1 += u64::from((p > threshold) == (y == 1));
    }
    counts
        .into_iter()
        .map(|(k, (n, c))| {
            (
                k,
                KindAccuracy {
                    frames: n,
                    accuracy: c as f64 / n.max(1) as f64,
                },
            )
        })
        .collect()
}

/// Width of the hue bins of [`accuracy_by_hue`], degrees.
pub const HUE_BIN_DEG: f64 = 30.0;

/// Accuracy on the frames whose placed person wears a top of each hue bin (`[0, 30)`,
/// `[30, 60)`, ... degrees, named by their lower edge), from a split's `person_hue`; frames
/// without a hue (-1: no person placed, or plain or pinned bodies) are left out. Empty when the
/// split records no hues.
pub fn accuracy_by_hue(
    probabilities: &[f32],
    labels: &[u8],
    hues: &[f32],
    threshold: f32,
) -> std::collections::BTreeMap<String, KindAccuracy> {
    let mut counts: std::collections::BTreeMap<u32, (u64, u64)> = Default::default();
    for ((&p, &y), &h) in probabilities.iter().zip(labels).zip(hues) {
        if !(0.0..360.0).contains(&h) {
            continue;
        }
        let bin = (f64::from(h) / HUE_BIN_DEG).floor() as u32;
        let e = counts.entry(bin).or_default();
        e.0 += 1;
        e.1 += u64::from((p > threshold) == (y == 1));
    }
    counts
        .into_iter()
        .map(|(b, (n, c))| {
            let lo = f64::from(b) * HUE_BIN_DEG;
            (
                format!("{lo:03.0}-{:03.0}", lo + HUE_BIN_DEG),
                KindAccuracy {
                    frames: n,
                    accuracy: c as f64 / n.max(1) as f64,
                },
            )
        })
        .collect()
}

/// Figures of a network on a split and its probability for every frame.
pub fn evaluate_with_predictions(
    net: &DetectorNet,
    patches: &[Vec<u8>],
    labels: &[u8],
    threshold: f32,
) -> Result<(TestMetrics, Vec<f32>), SafetyError> {
    let mut m = TestMetrics {
        frames: labels.len() as u64,
        threshold,
        ..TestMetrics::default()
    };
    let mut loss_sum = 0.0;
    let mut all = Vec::with_capacity(labels.len());
    for (chunk, ys) in patches.chunks(256).zip(labels.chunks(256)) {
        let rows: Vec<&[u8]> = chunk.iter().map(Vec::as_slice).collect();
        let x = net.patch_tensor(&rows)?;
        let z = net.logits(&x, rows.len(), Mode::INFER)?;
        let y = label_tensor(ys)?;
        loss_sum += bce_with_logits(&z, &y)?.to_scalar::<f32>()? as f64 * ys.len() as f64;
        let p = candle_nn::ops::sigmoid(&z)?.to_vec1::<f32>()?;
        for (&p, &y) in p.iter().zip(ys) {
            match (p > threshold, y == 1) {
                (true, true) => m.true_positives += 1,
                (true, false) => m.false_positives += 1,
                (false, false) => m.true_negatives += 1,
                (false, true) => m.false_negatives += 1,
            }
        }
        all.extend(p);
    }
    let n = labels.len().max(1) as f64;
    let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    m.loss = loss_sum / n;
    m.accuracy = (m.true_positives + m.true_negatives) as f64 / n;
    m.precision = ratio(m.true_positives, m.true_positives + m.false_positives);
    m.recall = ratio(m.true_positives, m.true_positives + m.false_negatives);
    m.f1 = if m.precision + m.recall > 0.0 {
        2.0 * m.precision * m.recall / (m.precision + m.recall)
    } else {
        0.0
    };
    Ok((m, all))
}

fn label_tensor(ys: &[u8]) -> Result<Tensor, SafetyError> {
    let v: Vec<f32> = ys.iter().map(|&y| f32::from(y)).collect();
    Ok(Tensor::from_vec(v, ys.len(), &Device::Cpu)?)
}

fn to_patches(net: &DetectorNet, split: &Split) -> Vec<Vec<u8>> {
    use rayon::prelude::*;
    let len = net.encoder().encoded_len();
    (0..split.len())
        .into_par_iter()
        .map(|i| {
            let mut r = vec![0u8; len];
            net.encode_patches(split.image(i), &mut r);
            r
        })
        .collect()
}

/// Trains a detector on the dataset in `data` and writes the results into `out` (a fresh run:
/// any resume state left in `out` is discarded). `progress` is called after every batch with
/// `(batches done, batches in all, last loss)`; `command` is recorded in the checkpoint.
pub fn train(
    data: &Path,
    cfg: &TrainConfig,
    out: &Path,
    command: &str,
    progress: &mut dyn FnMut(u64, u64, f64),
) -> Result<TrainReport, SafetyError> {
    train_resumable(data, cfg, out, command, false, progress)
}

/// [`train`], saving the run's state after every epoch (`train_state.safetensors`, see
/// [`crate::train_state`]); with `resume` a run killed before it finished continues after its
/// last finished epoch and writes the same bytes as an uninterrupted run (with no state in
/// `out` it starts from the beginning). The state is removed once the results are written.
pub fn train_resumable(
    data: &Path,
    cfg: &TrainConfig,
    out: &Path,
    command: &str,
    resume: bool,
    progress: &mut dyn FnMut(u64, u64, f64),
) -> Result<TrainReport, SafetyError> {
    let run = prepare(data, cfg, out)?;

    let mut adam = FusedAdam::new(
        run.net.params().vars(),
        AdamParams {
            lr: cfg.lr,
            ..AdamParams::default()
        },
    );
    let mut state = start_progress(out, cfg, resume, &run.dataset_id, &run.net, &mut adam)?;
    let batches_per_epoch = run.train.len().div_ceil(cfg.batch_size) as u64;
    let mut batches = Batches {
        done: batches_per_epoch * state.rows.len() as u64,
        total: batches_per_epoch * cfg.epochs as u64,
        progress,
    };
    write_training_csv(out, &state.rows)?;
    for epoch in state.rows.len() + 1..=cfg.epochs {
        train_one_epoch(&run, cfg, epoch, &mut adam, &mut batches, &mut state)?;
        write_training_csv(out, &state.rows)?;
        train_state::write(out, cfg, &run.dataset_id, &run.net, &adam, &state)?;
    }
    finish(&run, cfg, out, command, state)
}

/// What a run trains on: the dataset, the digest of its manifest, the freshly initialised
/// network, and the three splits, each also encoded into the network's patches.
struct Prepared {
    ds: Dataset,
    dataset_id: String,
    net: DetectorNet,
    train: Split,
    val: Split,
    test: Split,
    train_x: Vec<Vec<u8>>,
    val_x: Vec<Vec<u8>>,
    test_x: Vec<Vec<u8>>,
}

/// Checks the settings, opens the dataset, builds the network (initialised from the seed),
/// loads and encodes the splits, and creates the output folder.
fn prepare(data: &Path, cfg: &TrainConfig, out: &Path) -> Result<Prepared, SafetyError> {
    check_config(cfg)?;
    let ds = Dataset::open(data)?;
    let dataset_id = manifest_digest(&ds.dir)?;
    let m = &ds.manifest;
    let [_, h, w] = m.shape;
    let mut spec = DetectorSpec::new(cfg.arch, w, h, m.depth_range);
    spec.hidden = cfg.hidden;
    let net = DetectorNet::new(spec, cfg.seed)?;
    let (train, val, test) = (ds.load("train")?, ds.load("val")?, ds.load("test")?);
    let (train_x, val_x, test_x) = (
        to_patches(&net, &train),
        to_patches(&net, &val),
        to_patches(&net, &test),
    );
    std::fs::create_dir_all(out).map_err(SafetyError::io(out))?;
    Ok(Prepared {
        ds,
        dataset_id,
        net,
        train,
        val,
        test,
        train_x,
        val_x,
        test_x,
    })
}

/// Where the run starts: with `resume`, the finished epochs of the state in `out` (restoring
/// `net` and `adam` from it; none when there is no state), else none (any state left in `out`
/// is removed).
fn start_progress(
    out: &Path,
    cfg: &TrainConfig,
    resume: bool,
    dataset_id: &str,
    net: &DetectorNet,
    adam: &mut FusedAdam,
) -> Result<Progress, SafetyError> {
    let state_path = train_state::state_path(out);
    let restored = if resume {
        shopfloor_core::io::remove_stale_temps(out).map_err(SafetyError::io(out))?;
        train_state::restore(out, cfg, dataset_id, net, adam)?
    } else {
        remove_if_present(&state_path)?;
        None
    };
    Ok(restored.unwrap_or(Progress {
        rows: Vec::new(),
        best: None,
    }))
}

/// Trains epoch `epoch`, scores it on the validation split and adds its row to `state`,
/// keeping a copy of the parameters when its validation accuracy is the best so far.
fn train_one_epoch(
    run: &Prepared,
    cfg: &TrainConfig,
    epoch: usize,
    adam: &mut FusedAdam,
    batches: &mut Batches,
    state: &mut Progress,
) -> Result<(), SafetyError> {
    let (net, train) = (&run.net, &run.train);
    let (loss_sum, correct) = run_epoch(net, adam, &run.train_x, train, cfg, epoch, batches)?;
    let v = evaluate(net, &run.val_x, &run.val.labels, cfg.threshold)?;
    state.rows.push(EpochRow {
        epoch,
        train_loss: loss_sum / train.len() as f64,
        train_accuracy: correct as f64 / train.len() as f64,
        val_loss: v.loss,
        val_accuracy: v.accuracy,
    });
    if state.best.as_ref().is_none_or(|b| v.accuracy > b.accuracy) {
        let snapshot = snapshot_params(net)?;
        state.best = Some(BestEpoch {
            accuracy: v.accuracy,
            epoch,
            snapshot,
        });
    }
    Ok(())
}

/// A copy of the network's parameters, by name.
fn snapshot_params(net: &DetectorNet) -> Result<Vec<(String, Tensor)>, SafetyError> {
    Ok(net
        .params()
        .named_tensors("")
        .into_iter()
        .map(|(n, t)| Ok((n, t.copy()?)))
        .collect::<Result<Vec<_>, candle_core::Error>>()?)
}

/// Sets the network's parameters to a copy taken by [`snapshot_params`].
fn load_snapshot(net: &DetectorNet, snapshot: &[(String, Tensor)]) -> Result<(), SafetyError> {
    net.params()
        .load_from("", |name| {
            snapshot
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t.clone())
        })
        .map_err(SafetyError::Invalid)
}

/// After the last epoch: loads the best epoch's parameters, scores them on the test split,
/// writes the curves, the test figures and the checkpoint, and removes the resume state.
fn finish(
    run: &Prepared,
    cfg: &TrainConfig,
    out: &Path,
    command: &str,
    state: Progress,
) -> Result<TrainReport, SafetyError> {
    let (net, test) = (&run.net, &run.test);
    let Progress { rows, best } = state;
    let BestEpoch {
        epoch: best_epoch,
        snapshot,
        ..
    } = best.expect("at least one epoch ran");
    load_snapshot(net, &snapshot)?;
    let (test_m, test_p) =
        evaluate_with_predictions(net, &run.test_x, &test.labels, cfg.threshold)?;
    let by_kind = accuracy_by_kind(&test_p, &test.labels, &test.kinds, cfg.threshold);

    plot(out, &rows)?;
    write_test_metrics(out, &test_m, &by_kind, best_epoch)?;
    let meta = detector_meta(net, cfg, command, &run.ds.manifest, best_epoch, test_m);
    let ckpt = out.join("detector.safetensors");
    checkpoint::write(&ckpt, net, &meta)?;
    remove_if_present(&train_state::state_path(out))?;
    Ok(TrainReport {
        epochs: rows,
        best_epoch,
        test: test_m,
        by_kind,
        checkpoint: ckpt,
    })
}

/// The progress callback and its batch counts.
struct Batches<'a> {
    done: u64,
    total: u64,
    progress: &'a mut dyn FnMut(u64, u64, f64),
}

/// One pass over the training split in the epoch's shuffled order; returns the summed loss
/// (weighted by batch size) and the frames classified correctly while learning.
fn run_epoch(
    net: &DetectorNet,
    adam: &mut FusedAdam,
    train_x: &[Vec<u8>],
    train: &Split,
    cfg: &TrainConfig,
    epoch: usize,
    batches: &mut Batches,
) -> Result<(f64, usize), SafetyError> {
    let mut order: Vec<usize> = (0..train.len()).collect();
    order.shuffle(&mut derive_rng(cfg.seed, epoch as u64, "detector.shuffle"));
    let (mut loss_sum, mut correct) = (0.0, 0usize);
    for idx in order.chunks(cfg.batch_size) {
        let rows_b: Vec<&[u8]> = idx.iter().map(|&i| train_x[i].as_slice()).collect();
        let ys: Vec<u8> = idx.iter().map(|&i| train.labels[i]).collect();
        let x = net.patch_tensor(&rows_b)?;
        let y = label_tensor(&ys)?;
        let z = net.logits(&x, idx.len(), Mode::TRAIN)?;
        let loss = bce_with_logits(&z, &y)?;
        let grads = loss.backward()?;
        adam.step(&grads, None)?;
        let l = loss.to_scalar::<f32>()? as f64;
        loss_sum += l * idx.len() as f64;
        let zs = z.to_vec1::<f32>()?;
        correct += zs
            .iter()
            .zip(&ys)
            .filter(|(z, y)| (**z > 0.0) == (**y == 1))
            .count();
        batches.done += 1;
        (batches.progress)(batches.done, batches.total, l);
    }
    Ok((loss_sum, correct))
}

/// SHA-256 of the dataset's manifest (which lists every shard's digest): what a resumed run
/// checks it trains on.
fn manifest_digest(dir: &Path) -> Result<String, SafetyError> {
    let path = dir.join(crate::dataset::MANIFEST);
    let bytes = std::fs::read(&path).map_err(SafetyError::io(&path))?;
    Ok(hex::encode(Sha256::digest(&bytes)))
}

fn remove_if_present(path: &Path) -> Result<(), SafetyError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(SafetyError::io(path)(e)),
        _ => Ok(()),
    }
}

/// Writes `training.csv` (atomically): the header and one line per finished epoch.
fn write_training_csv(out: &Path, rows: &[EpochRow]) -> Result<(), SafetyError> {
    let mut csv = String::from("epoch,train_loss,train_accuracy,val_loss,val_accuracy\n");
    for r in rows {
        csv.push_str(&format!(
            "{},{},{},{},{}\n",
            r.epoch, r.train_loss, r.train_accuracy, r.val_loss, r.val_accuracy
        ));
    }
    let path = out.join("training.csv");
    shopfloor_core::io::write_atomic(&path, csv.as_bytes()).map_err(SafetyError::io(&path))
}

/// Refuses settings training cannot use.
fn check_config(cfg: &TrainConfig) -> Result<(), SafetyError> {
    if cfg.epochs == 0 || cfg.batch_size == 0 {
        return Err(SafetyError::Invalid(
            "--epochs and --batch-size must be at least 1".into(),
        ));
    }
    if !(cfg.lr > 0.0 && cfg.lr.is_finite()) {
        return Err(SafetyError::Invalid(format!(
            "--lr {} must be positive",
            cfg.lr
        )));
    }
    if !(0.0..=1.0).contains(&cfg.threshold) {
        return Err(SafetyError::Invalid(format!(
            "--threshold {} must be in [0, 1]",
            cfg.threshold
        )));
    }
    Ok(())
}

/// Writes `test_metrics.json`: the kept parameters' test figures, overall and per frame kind.
fn write_test_metrics(
    out: &Path,
    test: &TestMetrics,
    by_kind: &std::collections::BTreeMap<String, KindAccuracy>,
    best_epoch: usize,
) -> Result<(), SafetyError> {
    let metrics_path = out.join("test_metrics.json");
    let mut json = serde_json::to_string_pretty(&serde_json::json!({
        "test": test,
        "by_kind": by_kind,
        "best_epoch": best_epoch,
    }))
    .expect("metrics serialise");
    json.push('\n');
    shopfloor_core::io::write_atomic(&metrics_path, json.as_bytes())
        .map_err(SafetyError::io(&metrics_path))
}

/// The checkpoint's metadata: the network, the threshold, the label, and how it was trained.
fn detector_meta(
    net: &DetectorNet,
    cfg: &TrainConfig,
    command: &str,
    m: &Manifest,
    best_epoch: usize,
    test: TestMetrics,
) -> DetectorMeta {
    DetectorMeta {
        format: checkpoint::FORMAT.into(),
        format_version: checkpoint::FORMAT_VERSION,
        shopfloor_version: shopfloor_core::VERSION.into(),
        spec: net.spec().clone(),
        threshold: cfg.threshold,
        label: label_definition(m.config.near_distance),
        near_distance: m.config.near_distance,
        training: with_plain_share(
            serde_json::json!({
                "command": command,
                "config": cfg,
                "best_epoch": best_epoch,
                "dataset": {
                    "scenario": m.scenario,
                    "scenario_hash": m.scenario_hash,
                    "seed": m.config.seed,
                    "overrides": m.config.overrides,
                    "frames": m.splits.iter().map(|s| (s.name.clone(), s.frames)).collect::<std::collections::BTreeMap<_, _>>(),
                },
                "pretrained": false,
            }),
            m.config.plain_share,
        ),
        test: Some(test),
    }
}

fn plot(out: &Path, rows: &[EpochRow]) -> Result<(), SafetyError> {
    use shopfloor_report::plot::{Line, PALETTE, line_chart};
    let line = |label: &str, f: &dyn Fn(&EpochRow) -> f64, colour| Line {
        label: label.into(),
        points: rows.iter().map(|r| (r.epoch as f64, f(r))).collect(),
        colour,
        width: 2,
    };
    let (blue, orange) = (PALETTE[0], PALETTE[1]);
    // A plot that cannot be written is an I/O failure (exit code 1), like any other file.
    let fail = |p: PathBuf| {
        move |e: shopfloor_report::plot::PlotError| SafetyError::Io {
            source: std::io::Error::other(format!("plotting: {e:#}")),
            path: p,
        }
    };
    let acc = out.join("accuracy.png");
    line_chart(
        &acc,
        "Person detector accuracy",
        "epoch",
        "accuracy",
        &[
            line("train", &|r| r.train_accuracy, blue),
            line("validation", &|r| r.val_accuracy, orange),
        ],
    )
    .map_err(fail(acc.clone()))?;
    let loss = out.join("loss.png");
    line_chart(
        &loss,
        "Person detector loss (binary cross-entropy)",
        "epoch",
        "loss",
        &[
            line("train", &|r| r.train_loss, blue),
            line("validation", &|r| r.val_loss, orange),
        ],
    )
    .map_err(fail(loss.clone()))?;
    Ok(())
}

/// Records a dataset's plain-body share in the training metadata (only when it had one, so
/// detectors trained on one body keep their bytes).
fn with_plain_share(mut training: serde_json::Value, share: f64) -> serde_json::Value {
    if share > 0.0 {
        training["dataset"]["plain_share"] = serde_json::json!(share);
    }
    training
}
