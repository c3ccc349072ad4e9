//! `shopfloor detector dataset|train|eval`: render a labelled RGB-D dataset from a scenario,
//! train a person detector on it, and score a detector checkpoint on a dataset split
//! (see docs/safety.md).

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, Subcommand};
use shopfloor_report::Table;
use shopfloor_report::progress::bar;
use shopfloor_safety::SafetyError;
use shopfloor_safety::checkpoint::{DetectorCheckpoint, TestMetrics};
use shopfloor_safety::dataset::{Dataset, DatasetConfig, generate_resumable};
use shopfloor_safety::model::Arch;
use shopfloor_safety::train::{
    TrainConfig, accuracy_by_hue, accuracy_by_kind, evaluate_with_predictions, train_resumable,
};

use crate::BadInput;

/// Arguments of `shopfloor detector`.
#[derive(Debug, Args)]
pub struct DetectorArgs {
    #[command(subcommand)]
    command: DetectorCommand,
}

#[derive(Debug, Subcommand)]
enum DetectorCommand {
    /// Render labelled RGB-D frames (train/val/test splits by seed) into safetensors shards.
    Dataset(DatasetArgs),
    /// Train a person detector on a dataset; write curves, test metrics and a checkpoint.
    Train(TrainArgs),
    /// Score a detector checkpoint on a dataset split.
    Eval(EvalArgs),
}

#[derive(Debug, Args)]
struct DatasetArgs {
    /// Scenario file or bundled name (default factory_people).
    scenario: Option<String>,
    /// Frames in all splits together (70% train, 15% validation, 15% test by default).
    #[arg(long, default_value_t = 20_000)]
    frames: usize,
    /// Seed of the frame streams.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder (must not hold a dataset yet).
    #[arg(long)]
    out: PathBuf,
    /// A person is near within this depth, metres (default: the scenario's safety.near_distance).
    #[arg(long)]
    near_distance: Option<f64>,
    /// Fraction of frames in the validation split.
    #[arg(long, default_value_t = 0.15)]
    val_fraction: f64,
    /// Fraction of frames in the test split.
    #[arg(long, default_value_t = 0.15)]
    test_fraction: f64,
    /// Depth normalisation of the D channel, metres (default: twice the near distance).
    #[arg(long)]
    depth_range: Option<f64>,
    /// Frames per shard file.
    #[arg(long, default_value_t = 4096)]
    shard_frames: usize,
    /// Continue a dataset in --out that an interrupted run left unfinished (keeping its complete
    /// shards), or accept a finished one made with the same arguments.
    #[arg(long)]
    resume: bool,
    /// Share of frames whose people are plain cylinders (the default body) beside the
    /// scenario's own bodies, e.g. 0.25 to train one detector for both.
    #[arg(long, default_value_t = 0.0)]
    plain_share: f64,
    /// Set a scenario field for this dataset, `PATH=RON` as in an experiment's overrides (e.g.
    /// `--set 'people.appearance.clothing.hue_deg=[(0.0, 180.0), (260.0, 360.0)]'`); repeatable,
    /// recorded in the manifest.
    #[arg(long = "set", value_name = "PATH=RON")]
    set: Vec<String>,
}

#[derive(Debug, Args)]
struct TrainArgs {
    /// Dataset folder (from `shopfloor detector dataset`).
    #[arg(long)]
    data: PathBuf,
    /// Output folder: training.csv, accuracy.png, loss.png, test_metrics.json, detector.safetensors.
    #[arg(long)]
    out: PathBuf,
    /// Network: cnn (paper Table 1's CNN + FC) or resnet (residual blocks, trained from scratch).
    #[arg(long, default_value = "cnn")]
    model: Arch,
    /// Passes over the training split.
    #[arg(long, default_value_t = 20)]
    epochs: usize,
    /// Frames per mini-batch.
    #[arg(long, default_value_t = 64)]
    batch_size: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Hidden FC units.
    #[arg(long, default_value_t = 64)]
    hidden: usize,
    /// Seed of the initial parameters and the shuffling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Probability threshold for the figures (and recorded for the arbiter).
    #[arg(long, default_value_t = 0.5)]
    threshold: f32,
    /// Continue an interrupted run in --out after its last finished epoch
    /// (train_state.safetensors); gives the same files as an uninterrupted run.
    #[arg(long)]
    resume: bool,
}

#[derive(Debug, Args)]
struct EvalArgs {
    /// Detector checkpoint (.safetensors).
    checkpoint: PathBuf,
    /// Dataset folder.
    #[arg(long)]
    data: PathBuf,
    /// Split to score: train, val or test.
    #[arg(long, default_value = "test")]
    split: String,
    /// Probability threshold (default: the checkpoint's).
    #[arg(long)]
    threshold: Option<f32>,
    /// Also write every frame's label, kind and probability to this CSV file (error analysis).
    #[arg(long)]
    predictions: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

fn bad(e: SafetyError) -> anyhow::Error {
    match e {
        SafetyError::Io { .. } | SafetyError::Candle(_) => e.into(),
        other => BadInput(other.to_string()).into(),
    }
}

/// Runs the command.
pub fn run(args: DetectorArgs) -> anyhow::Result<()> {
    match args.command {
        DetectorCommand::Dataset(a) => dataset(a),
        DetectorCommand::Train(a) => train_cmd(a),
        DetectorCommand::Eval(a) => eval(a),
    }
}

fn dataset(a: DatasetArgs) -> anyhow::Result<()> {
    let scenario = super::load_scenario(Some(a.scenario.as_deref().unwrap_or("factory_people")))?;
    let overrides = parse_sets(&a.set)?;
    let scenario = if overrides.is_empty() {
        scenario
    } else {
        let patched =
            shopfloor_core::scenario::overrides::apply_ron_overrides(&scenario, &overrides)
                .map_err(|e| BadInput(format!("--set: {e}")))?;
        let issues = shopfloor_core::scenario::validate(&patched);
        if !issues.is_empty() {
            let lines: Vec<String> = issues.iter().map(|i| format!("  {i}")).collect();
            return Err(BadInput(format!(
                "--set makes an invalid scenario:\n{}",
                lines.join("\n")
            ))
            .into());
        }
        patched
    };
    let mut cfg = DatasetConfig::new(
        a.frames,
        a.seed,
        a.near_distance.unwrap_or(scenario.safety.near_distance),
    );
    cfg.val_fraction = a.val_fraction;
    cfg.test_fraction = a.test_fraction;
    cfg.shard_frames = a.shard_frames;
    cfg.overrides = overrides;
    cfg.plain_share = a.plain_share;
    if let Some(r) = a.depth_range {
        cfg.depth_range = r;
    }
    let sizes = cfg.split_sizes().map_err(bad)?;
    let pb = bar(sizes.iter().sum::<usize>() as u64, "frames");
    let manifest =
        generate_resumable(&scenario, &cfg, &a.out, a.resume, &|n| pb.inc(n)).map_err(bad)?;
    pb.finish_and_clear();
    let mut t = Table::new([
        "split",
        "frames",
        "positives",
        "negatives",
        "kinds",
        "shards",
    ]);
    for s in &manifest.splits {
        let kinds: Vec<String> = s.kinds.iter().map(|(k, n)| format!("{k} {n}")).collect();
        t.row([
            s.name.clone(),
            s.frames.to_string(),
            s.positives.to_string(),
            s.negatives.to_string(),
            kinds.join(", "),
            s.shards.len().to_string(),
        ]);
    }
    let mut out = std::io::stdout().lock();
    writeln!(out, "{t}")?;
    writeln!(out, "label: {}", manifest.label)?;
    writeln!(out, "dataset in {}", a.out.display())?;
    Ok(())
}

/// `PATH=RON` pairs of `--set`.
fn parse_sets(sets: &[String]) -> anyhow::Result<Vec<(String, String)>> {
    sets.iter()
        .map(|s| match s.split_once('=') {
            Some((path, ron)) if !path.trim().is_empty() => {
                Ok((path.trim().to_string(), ron.trim().to_string()))
            }
            _ => Err(BadInput(format!(
                "--set `{s}`: expected PATH=RON, e.g. people.count=3"
            ))
            .into()),
        })
        .collect()
}

/// Prints accuracy per top hue bin, when the split recorded hues.
fn print_by_hue(
    out: &mut impl Write,
    by_hue: &std::collections::BTreeMap<String, shopfloor_safety::train::KindAccuracy>,
) -> anyhow::Result<()> {
    if by_hue.is_empty() {
        return Ok(());
    }
    let mut t = Table::new(["top hue (deg)", "frames", "accuracy"]);
    for (name, a) in by_hue {
        t.row([
            name.clone(),
            a.frames.to_string(),
            format!("{:.2}%", 100.0 * a.accuracy),
        ]);
    }
    writeln!(
        out,
        "accuracy by the placed person's top hue (near, near_clutter and far frames)\n{t}"
    )?;
    Ok(())
}

fn print_metrics(out: &mut impl Write, m: &TestMetrics, what: &str) -> anyhow::Result<()> {
    let mut t = Table::new(["metric", "value"]);
    t.row(["frames", &m.frames.to_string()])
        .row(["accuracy", &format!("{:.2}%", 100.0 * m.accuracy)])
        .row(["precision", &format!("{:.2}%", 100.0 * m.precision)])
        .row(["recall", &format!("{:.2}%", 100.0 * m.recall)])
        .row(["F1", &format!("{:.4}", m.f1)])
        .row(["loss (BCE)", &format!("{:.4}", m.loss)])
        .row(["threshold", &format!("{}", m.threshold)]);
    writeln!(out, "{what}\n{t}")?;
    let mut c = Table::new(["", "predicted person", "predicted none"]);
    c.row([
        "person near",
        &m.true_positives.to_string(),
        &m.false_negatives.to_string(),
    ])
    .row([
        "no person near",
        &m.false_positives.to_string(),
        &m.true_negatives.to_string(),
    ]);
    writeln!(out, "confusion matrix\n{c}")?;
    Ok(())
}

fn train_cmd(a: TrainArgs) -> anyhow::Result<()> {
    let state = shopfloor_safety::train_state::state_path(&a.out);
    if !a.resume && state.exists() {
        return Err(BadInput(format!(
            "{} holds an interrupted detector training ({}): pass --resume to continue it, or \
             choose another --out",
            a.out.display(),
            shopfloor_safety::train_state::STATE_FILE
        ))
        .into());
    }
    let cfg = TrainConfig {
        arch: a.model,
        epochs: a.epochs,
        batch_size: a.batch_size,
        lr: a.lr,
        hidden: a.hidden,
        seed: a.seed,
        threshold: a.threshold,
    };
    // Without --resume: an interrupted and resumed run records the same command.
    let command = format!(
        "shopfloor detector train --data {} --out {} --model {} --epochs {} --batch-size {} --lr {} --hidden {} --seed {} --threshold {}",
        a.data.display(),
        a.out.display(),
        a.model,
        a.epochs,
        a.batch_size,
        a.lr,
        a.hidden,
        a.seed,
        a.threshold
    );
    let mut pb: Option<indicatif::ProgressBar> = None;
    let report = train_resumable(
        &a.data,
        &cfg,
        &a.out,
        &command,
        a.resume,
        &mut |done, total, loss| {
            let p = pb.get_or_insert_with(|| bar(total, "batches"));
            p.set_position(done);
            if done % 20 == 0 {
                p.set_message(format!("loss {loss:.4}"));
            }
        },
    )
    .map_err(bad)?;
    if let Some(p) = pb {
        p.finish_and_clear();
    }
    let mut out = std::io::stdout().lock();
    let mut t = Table::new(["epoch", "train loss", "train acc", "val loss", "val acc"]);
    for r in &report.epochs {
        t.row([
            r.epoch.to_string(),
            format!("{:.4}", r.train_loss),
            format!("{:.2}%", 100.0 * r.train_accuracy),
            format!("{:.4}", r.val_loss),
            format!("{:.2}%", 100.0 * r.val_accuracy),
        ]);
    }
    writeln!(out, "{t}")?;
    print_metrics(
        &mut out,
        &report.test,
        &format!(
            "test split (parameters of epoch {}, best validation accuracy)",
            report.best_epoch
        ),
    )?;
    let mut k = Table::new(["kind", "frames", "accuracy"]);
    for (name, a) in &report.by_kind {
        k.row([
            name.clone(),
            a.frames.to_string(),
            format!("{:.2}%", 100.0 * a.accuracy),
        ]);
    }
    writeln!(out, "test accuracy by kind\n{k}")?;
    writeln!(out, "checkpoint {}", report.checkpoint.display())?;
    Ok(())
}

fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let ckpt = DetectorCheckpoint::read(&a.checkpoint).map_err(bad)?;
    let threshold = a.threshold.unwrap_or(ckpt.meta.threshold);
    let net = ckpt.into_net().map_err(bad)?;
    let ds = Dataset::open(&a.data).map_err(bad)?;
    if ds.manifest.shape != net.spec().input {
        return Err(BadInput(format!(
            "the dataset's frames are {:?}, the detector reads {:?}",
            ds.manifest.shape,
            net.spec().input
        ))
        .into());
    }
    let split = ds.load(&a.split).map_err(bad)?;
    let patches: Vec<Vec<u8>> = (0..split.len())
        .map(|i| {
            let mut r = vec![0u8; net.encoder().encoded_len()];
            net.encode_patches(split.image(i), &mut r);
            r
        })
        .collect();
    let (m, p) =
        evaluate_with_predictions(&net, &patches, &split.labels, threshold).map_err(bad)?;
    let by_kind = accuracy_by_kind(&p, &split.labels, &split.kinds, threshold);
    let by_hue = accuracy_by_hue(&p, &split.labels, &split.person_hue, threshold);
    if let Some(path) = &a.predictions {
        let mut csv =
            String::from("frame,label,kind,probability,person_depth,person_pixels,person_hue\n");
        for (i, prob) in p.iter().enumerate() {
            let kind = shopfloor_safety::dataset::KINDS
                .get(split.kinds[i] as usize)
                .copied()
                .unwrap_or("unknown");
            let depth = split
                .person_depth
                .get(i)
                .map_or(String::new(), |d| d.to_string());
            let pixels = split
                .person_pixels
                .get(i)
                .map_or(String::new(), |n| n.to_string());
            let hue = split
                .person_hue
                .get(i)
                .map_or(String::new(), |h| h.to_string());
            csv.push_str(&format!(
                "{i},{},{kind},{prob},{depth},{pixels},{hue}\n",
                split.labels[i]
            ));
        }
        std::fs::write(path, csv).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        serde_json::to_writer_pretty(
            &mut out,
            &serde_json::json!({"metrics": m, "by_kind": by_kind, "by_hue": by_hue}),
        )?;
        writeln!(out)?;
    } else {
        print_metrics(
            &mut out,
            &m,
            &format!("{} split of {}", a.split, a.data.display()),
        )?;
        let mut k = Table::new(["kind", "frames", "accuracy"]);
        for (name, a) in &by_kind {
            k.row([
                name.clone(),
                a.frames.to_string(),
                format!("{:.2}%", 100.0 * a.accuracy),
            ]);
        }
        writeln!(out, "accuracy by kind\n{k}")?;
        print_by_hue(&mut out, &by_hue)?;
    }
    Ok(())
}
