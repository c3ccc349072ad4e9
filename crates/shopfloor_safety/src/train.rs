//! Supervised training of a detector on a dataset folder ([`crate::dataset`]): Adam on the
//! mean binary cross-entropy, mini-batches shuffled per epoch from the ChaCha stream
//! `detector.shuffle`, the checkpoint of the epoch with the best validation accuracy kept, and
//! the test split scored once at the end.
//!
//! Writes into the output folder: `training.csv` (per epoch: train loss and accuracy,
//! validation loss and accuracy), `accuracy.png` and `loss.png` (the curves, like the paper's
//! Figures 13 and 14), `test_metrics.json` (accuracy, precision, recall, F1, the confusion
//! matrix and the threshold) and `detector.safetensors` with its sidecar `detector.json`.

use std::io::Write;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use shopfloor_core::rng::derive_rng;
use shopfloor_nn::Mode;
use shopfloor_nn::ops::{AdamParams, FusedAdam};

use crate::SafetyError;
use crate::checkpoint::{self, DetectorMeta, TestMetrics};
use crate::dataset::{Dataset, Manifest, Split, label_definition};
use crate::model::{Arch, DetectorNet, DetectorSpec, bce_with_logits};

/// Training settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// The network.
    pub arch: Arch,
    /// Passes over the training split.
    pub epochs: usize,
    /// Frames per mini-batch.
    pub batch_size: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Units of the hidden FC layer.
    pub hidden: usize,
    /// Seed of the initial parameters and the shuffling.
    pub seed: u64,
    /// Probability threshold for the accuracy figures and the arbiter.
    pub threshold: f32,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            arch: Arch::Cnn,
            epochs: 20,
            batch_size: 64,
            lr: 1e-3,
            hidden: 64,
            seed: 0,
            threshold: 0.5,
        }
    }
}

/// One row of `training.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochRow {
    /// Epoch, from 1.
    pub epoch: usize,
    /// Mean training loss over the epoch's batches.
    pub train_loss: f64,
    /// Training accuracy over the epoch (while it was learning).
    pub train_accuracy: f64,
    /// Validation loss after the epoch.
    pub val_loss: f64,
    /// Validation accuracy after the epoch.
    pub val_accuracy: f64,
}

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

/// The epoch with the best validation accuracy so far and a copy of its parameters.
struct BestEpoch {
    accuracy: f64,
    epoch: usize,
    snapshot: Vec<(String, Tensor)>,
}

/// Trains a detector on the dataset in `data` and writes the results into `out`. `progress`
/// is called after every batch with `(batches done, batches in all, last loss)`; `command`
/// is recorded in the checkpoint.
pub fn train(
    data: &Path,
    cfg: &TrainConfig,
    out: &Path,
    command: &str,
    progress: &mut dyn FnMut(u64, u64, f64),
) -> Result<TrainReport, SafetyError> {
    check_config(cfg)?;
    let ds = Dataset::open(data)?;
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

    let mut adam = FusedAdam::new(
        net.params().vars(),
        AdamParams {
            lr: cfg.lr,
            ..AdamParams::default()
        },
    );
    let batches_per_epoch = train.len().div_ceil(cfg.batch_size) as u64;
    let total = batches_per_epoch * cfg.epochs as u64;
    let mut done = 0;
    let mut rows = Vec::new();
    let mut best: Option<BestEpoch> = None;
    let csv_path = out.join("training.csv");
    let mut csv = std::fs::File::create(&csv_path).map_err(SafetyError::io(&csv_path))?;
    writeln!(csv, "epoch,train_loss,train_accuracy,val_loss,val_accuracy")
        .map_err(SafetyError::io(&csv_path))?;
    let mut order: Vec<usize> = (0..train.len()).collect();
    for epoch in 1..=cfg.epochs {
        order.sort_unstable();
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
            done += 1;
            progress(done, total, l);
        }
        let v = evaluate(&net, &val_x, &val.labels, cfg.threshold)?;
        let row = EpochRow {
            epoch,
            train_loss: loss_sum / train.len() as f64,
            train_accuracy: correct as f64 / train.len() as f64,
            val_loss: v.loss,
            val_accuracy: v.accuracy,
        };
        writeln!(
            csv,
            "{},{},{},{},{}",
            row.epoch, row.train_loss, row.train_accuracy, row.val_loss, row.val_accuracy
        )
        .map_err(SafetyError::io(&csv_path))?;
        rows.push(row);
        if best.as_ref().is_none_or(|b| v.accuracy > b.accuracy) {
            let snapshot = net
                .params()
                .named_tensors("")
                .into_iter()
                .map(|(n, t)| Ok((n, t.copy()?)))
                .collect::<Result<Vec<_>, candle_core::Error>>()?;
            best = Some(BestEpoch {
                accuracy: v.accuracy,
                epoch,
                snapshot,
            });
        }
    }
    let BestEpoch {
        epoch: best_epoch,
        snapshot,
        ..
    } = best.expect("at least one epoch ran");
    net.params()
        .load_from("", |name| {
            snapshot
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t.clone())
        })
        .map_err(SafetyError::Invalid)?;
    let (test_m, test_p) = evaluate_with_predictions(&net, &test_x, &test.labels, cfg.threshold)?;
    let by_kind = accuracy_by_kind(&test_p, &test.labels, &test.kinds, cfg.threshold);

    plot(out, &rows)?;
    write_test_metrics(out, &test_m, &by_kind, best_epoch)?;
    let meta = detector_meta(&net, cfg, command, m, best_epoch, test_m);
    let ckpt = out.join("detector.safetensors");
    checkpoint::write(&ckpt, &net, &meta)?;
    Ok(TrainReport {
        epochs: rows,
        best_epoch,
        test: test_m,
        by_kind,
        checkpoint: ckpt,
    })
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
        training: serde_json::json!({
            "command": command,
            "config": cfg,
            "best_epoch": best_epoch,
            "dataset": {
                "scenario": m.scenario,
                "scenario_hash": m.scenario_hash,
                "seed": m.config.seed,
                "frames": m.splits.iter().map(|s| (s.name.clone(), s.frames)).collect::<std::collections::BTreeMap<_, _>>(),
            },
            "pretrained": false,
        }),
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
    let fail = |p: PathBuf| {
        move |e: anyhow::Error| SafetyError::Invalid(format!("plotting {}: {e:#}", p.display()))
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
