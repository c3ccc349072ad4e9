//! Person detector inference per camera frame (batch 1, what the arbiter runs every step): the
//! shipped CNN (`assets/detector.safetensors` when present, else a freshly initialised network
//! of the same shape), the ResNet-style option, and the ground-truth oracle; plus env steps per
//! second on `factory_people` with the arbiter off, with the oracle and with the CNN.
//!
//! Run with `cargo bench --bench detector`.

use std::path::Path;
use std::sync::Arc;

use bevy_ecs::prelude::With;
use criterion::{Criterion, criterion_group, criterion_main};
use shopfloor::core::prelude::*;
use shopfloor::core::scenario::SafetyMode;
use shopfloor_safety::detector::{CnnDetector, Detector, OracleDetector};
use shopfloor_safety::model::{Arch, DetectorNet, DetectorSpec};
use shopfloor_sensors::CameraFrame;

const SHIPPED: &str = "assets/detector.safetensors";

/// A frame the robot sees at the start of a factory_people episode.
fn frame() -> CameraFrame {
    let s = Scenario::bundled("factory_people").unwrap();
    let mut env = shopfloor::default_plugins().build(s).unwrap();
    env.reset(Some(0));
    let world = env.world_mut();
    let mut q = world.query_filtered::<&CameraFrame, With<Robot>>();
    q.single(world).unwrap().clone()
}

fn cnn() -> CnnDetector {
    if Path::new(SHIPPED).is_file() {
        CnnDetector::load(Path::new(SHIPPED)).unwrap()
    } else {
        let net = DetectorNet::new(DetectorSpec::new(Arch::Cnn, 64, 64, 4.0), 0).unwrap();
        CnnDetector::from_net(Arc::new(net))
    }
}

fn inference(c: &mut Criterion) {
    let f = frame();
    let mut g = c.benchmark_group("detector_inference_batch1");
    let mut d = cnn();
    g.bench_function("cnn", |b| b.iter(|| d.probability(&f).unwrap()));
    let net = DetectorNet::new(DetectorSpec::new(Arch::ResNet, 64, 64, 4.0), 0).unwrap();
    let mut r = CnnDetector::from_net(Arc::new(net));
    g.bench_function("resnet", |b| b.iter(|| r.probability(&f).unwrap()));
    let mut o = OracleDetector { near_distance: 2.0 };
    g.bench_function("oracle", |b| b.iter(|| o.probability(&f).unwrap()));
    g.finish();
}

fn env_steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("factory_people_step");
    let mut modes = vec![("off", SafetyMode::Off), ("oracle", SafetyMode::Oracle)];
    if Path::new(SHIPPED).is_file() {
        modes.push(("cnn", SafetyMode::Detector(SHIPPED.into())));
    }
    for (name, mode) in modes {
        let mut s = Scenario::bundled("factory_people").unwrap();
        s.safety.mode = mode;
        let mut env = shopfloor::default_plugins().build(s).unwrap();
        env.reset(Some(0));
        let mut seed = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                if env.is_done() {
                    seed += 1;
                    env.reset(Some(seed));
                }
                env.step(0).unwrap().reward
            })
        });
    }
    g.finish();
}

criterion_group!(benches, inference, env_steps);
criterion_main!(benches);
