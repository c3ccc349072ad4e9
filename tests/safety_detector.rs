//! The person detector end to end on a tiny dataset: generation is deterministic for a seed
//! and balanced, training beats chance clearly, and the checkpoint loads back into a
//! `CnnDetector` that gives the trained network's probabilities.

use std::path::Path;

use shopfloor::core::scenario::Scenario;
use shopfloor_safety::checkpoint::DetectorCheckpoint;
use shopfloor_safety::dataset::{Dataset, DatasetConfig, generate};
use shopfloor_safety::detector::{CnnDetector, Detector};
use shopfloor_safety::train::{TrainConfig, train};
use shopfloor_sensors::CameraFrame;

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().to_string(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn dataset_generation_is_deterministic_and_balanced() {
    let scenario = Scenario::bundled("factory_people").unwrap();
    let mut cfg = DatasetConfig::new(40, 5, 2.0);
    cfg.shard_frames = 10;
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let m = generate(&scenario, &cfg, a.path(), &|_| {}).unwrap();
    generate(&scenario, &cfg, b.path(), &|_| {}).unwrap();
    assert_eq!(files(a.path()), files(b.path()), "same seed, same bytes");
    for s in &m.splits {
        assert_eq!(s.positives, s.negatives, "split {} is balanced", s.name);
        assert_eq!(s.shards.iter().map(|x| x.frames).sum::<usize>(), s.frames);
    }
    assert_eq!(m.splits.iter().map(|s| s.frames).sum::<usize>(), 40);
    let mut other = cfg.clone();
    other.seed = 6;
    generate(&scenario, &other, c.path(), &|_| {}).unwrap();
    assert_ne!(
        files(a.path()),
        files(c.path()),
        "another seed, other frames"
    );
    // A second generation into the same folder is refused.
    assert!(generate(&scenario, &cfg, a.path(), &|_| {}).is_err());
    let test = Dataset::open(a.path()).unwrap().load("test").unwrap();
    assert_eq!(test.len(), m.splits[2].frames);
    assert_eq!(test.frame_len, 4 * 64 * 64);
}

#[test]
fn a_plain_share_mixes_cylinder_frames_into_a_human_dataset_by_frame() {
    use shopfloor_safety::dataset::FrameGenerator;
    let scenario = Scenario::bundled("factory_people").unwrap();
    let mut cfg = DatasetConfig::new(200, 3, 2.0);
    let human = FrameGenerator::new(&scenario, cfg.clone()).unwrap();
    cfg.plain_share = 0.5;
    let mixed = FrameGenerator::new(&scenario, cfg.clone()).unwrap();
    let (mut plain, mut drawn) = (0, 0);
    // Positive frames (even indices) place a person: a human one has a drawn top hue, a plain
    // cylinder none.
    for index in (0..80).step_by(2) {
        let m = mixed.sample("train", index).unwrap();
        assert_eq!(m.label, 1);
        if m.person_hue < 0.0 {
            plain += 1;
        } else {
            drawn += 1;
            // A frame that keeps the scenario's bodies is the frame the human generator draws.
            assert_eq!(m.image, human.sample("train", index).unwrap().image);
        }
        assert_eq!(
            m.image,
            mixed.sample("train", index).unwrap().image,
            "deterministic"
        );
    }
    assert!((10..=30).contains(&plain), "{plain} plain of 40");
    assert!(drawn > 0);
    cfg.plain_share = 1.5;
    let e = FrameGenerator::new(&scenario, cfg)
        .err()
        .expect("a share above 1 is refused");
    assert!(e.to_string().contains("plain-body share 1.5"), "{e}");
}

#[test]
fn training_on_a_small_dataset_beats_chance() {
    // The training pipeline on a task 700 frames can teach: the first release's plain bodies
    // (colour tells); the shipped detector's human silhouettes need tens of thousands of frames.
    let mut scenario = Scenario::bundled("factory_people").unwrap();
    scenario.people.appearance = Default::default();
    let data = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let mut cfg = DatasetConfig::new(700, 1, 2.0);
    cfg.val_fraction = 0.1;
    cfg.test_fraction = 0.2;
    generate(&scenario, &cfg, data.path(), &|_| {}).unwrap();
    let tc = TrainConfig {
        epochs: 12,
        batch_size: 32,
        lr: 2e-3,
        ..TrainConfig::default()
    };
    let mut calls = 0;
    let report = train(data.path(), &tc, out.path(), "test", &mut |_, _, _| {
        calls += 1
    })
    .unwrap();
    assert!(calls > 0);
    let t = report.test;
    assert_eq!(t.frames, 140);
    assert!(
        t.accuracy >= 0.75,
        "test accuracy {:.3} should beat chance (0.5) clearly",
        t.accuracy
    );
    assert_eq!(
        t.true_positives + t.false_positives + t.true_negatives + t.false_negatives,
        140
    );
    for f in [
        "training.csv",
        "accuracy.png",
        "loss.png",
        "test_metrics.json",
        "detector.safetensors",
        "detector.json",
    ] {
        assert!(out.path().join(f).is_file(), "{f} is written");
    }
    let csv = std::fs::read_to_string(out.path().join("training.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 12);

    // The checkpoint loads into a detector that reproduces the network.
    let ckpt = DetectorCheckpoint::read(&report.checkpoint).unwrap();
    let stored = ckpt
        .meta
        .test
        .expect("the checkpoint records its test figures");
    assert_eq!(
        (
            stored.true_positives,
            stored.false_positives,
            stored.true_negatives,
            stored.false_negatives
        ),
        (
            t.true_positives,
            t.false_positives,
            t.true_negatives,
            t.false_negatives
        )
    );
    assert!((stored.accuracy - t.accuracy).abs() < 1e-12);
    let net = ckpt.into_net().unwrap();
    let mut det = CnnDetector::load(&report.checkpoint).unwrap();
    let mut frame = CameraFrame::new(64, 64);
    frame
        .rgb
        .iter_mut()
        .enumerate()
        .for_each(|(i, c)| *c = (i % 251) as u8);
    frame
        .depth
        .iter_mut()
        .enumerate()
        .for_each(|(i, d)| *d = (i % 12) as f32);
    let mut bytes = Vec::new();
    shopfloor_safety::input::encode_frame(&frame, 4.0, &mut bytes);
    let p = det.probability(&frame).unwrap();
    assert_eq!(p, net.probabilities(&[&bytes]).unwrap()[0]);
    assert!(
        det.probability(&CameraFrame::new(32, 32)).is_err(),
        "a frame of another size is refused"
    );
    // A policy checkpoint or garbage is refused with a clear message.
    let junk = out.path().join("junk.safetensors");
    std::fs::write(&junk, b"not a checkpoint").unwrap();
    let err = CnnDetector::load(&junk).unwrap_err().to_string();
    assert!(err.contains("junk.safetensors"), "{err}");
}

#[test]
fn shipped_detector_rewrites_to_the_same_tensors_and_metadata() {
    // The checkpoint container writes what wrote the shipped detector: load it into a network,
    // write it back and compare. The tensor bytes and the header's tensor table must be
    // identical; the metadata is compared as JSON values, because serde_json's float parser is
    // not correctly rounded (the test figures come back one ulp off, e.g. 0.99644...445 as
    // ...444), so a parse-and-rewrite cannot reproduce those digits. Byte identity of the
    // writer itself is checked in shopfloor_nn::tensor_file's tests.
    let asset = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/detector.safetensors");
    let ckpt = DetectorCheckpoint::read(&asset).unwrap();
    let meta = ckpt.meta.clone();
    let net = ckpt.into_net().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("detector.safetensors");
    shopfloor_safety::checkpoint::write(&out, &net, &meta).unwrap();
    let split = |bytes: &[u8]| {
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
        let embedded = header["__metadata__"]["shopfloor"]
            .as_str()
            .unwrap()
            .to_string();
        header["__metadata__"]["shopfloor"] = serde_json::from_str(&embedded).unwrap();
        (header, bytes[8 + n..].to_vec())
    };
    let (old_header, old_data) = split(&std::fs::read(&asset).unwrap());
    let (new_header, new_data) = split(&std::fs::read(&out).unwrap());
    assert!(
        old_data == new_data,
        "the rewritten detector's tensor bytes differ"
    );
    assert_eq!(
        old_header, new_header,
        "the rewritten detector's header differs"
    );
}
