//! The networks of `shopfloor_learn`: output shapes of every fusion strategy, the fast path
//! against the stock-layer reference (forward and gradients), interactive fusion's gradients
//! into the vector branch (finite differences), the DDQN loss on a hand-made batch, and
//! checkpoint round trips and errors.

use candle_core::{Device, Tensor};
use shopfloor_learn::checkpoint::{self, CheckpointError, Progress};
use shopfloor_learn::config::{Algo, TrainConfig};
use shopfloor_learn::net::{FusionRegistry, Mode, NetError, NetSpec, NetworkConfig, QNet};
use shopfloor_learn::replay::Batch;
use shopfloor_learn::{Agent, AgentOptions, CheckpointPolicy, td_targets};

const IMAGE: [usize; 3] = [3, 64, 64];

fn spec(fusion: &str, image: Option<[usize; 3]>, vector_len: usize) -> NetSpec {
    NetSpec {
        fusion: fusion.into(),
        image,
        vector_len,
        actions: 3,
        layers: NetworkConfig {
            hidden: 512,
            vector_hidden: 64,
        },
    }
}

/// Deterministic pseudo-random observations: images in [0, 1], vectors in [-1, 1].
fn observations(
    n: usize,
    image_len: usize,
    vector_len: usize,
    salt: u64,
) -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let mut state = 0x9E37_79B9_7F4A_7C15u64 ^ salt;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 40) as f32) / ((1u64 << 24) as f32)
    };
    let images = (0..n)
        .map(|_| (0..image_len).map(|_| next()).collect())
        .collect();
    let vectors = (0..n)
        .map(|_| (0..vector_len).map(|_| next() * 2.0 - 1.0).collect())
        .collect();
    (images, vectors)
}

fn refs(v: &[Vec<f32>]) -> Vec<&[f32]> {
    v.iter().map(|x| x.as_slice()).collect()
}

fn max_rel(a: &Tensor, b: &Tensor) -> f32 {
    let a = a.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let b = b.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let scale = a.iter().fold(0f32, |m, v| m.max(v.abs())).max(1e-12);
    a.iter()
        .zip(&b)
        .fold(0f32, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[test]
fn every_strategy_gives_one_q_value_per_action() {
    let reg = FusionRegistry::builtin();
    for fusion in ["pure", "late", "interactive"] {
        let net = reg.build(&spec(fusion, Some(IMAGE), 15), 1).unwrap();
        for b in [1, 5] {
            let (img, vec) = observations(b, 3 * 64 * 64, 15, b as u64);
            let q = net.q_values(&refs(&img), &refs(&vec)).unwrap();
            assert_eq!(q.len(), b, "{fusion}");
            assert!(
                q.iter()
                    .all(|r| r.len() == 3 && r.iter().all(|v| v.is_finite())),
                "{fusion}"
            );
        }
    }
    // Late fusion also runs on the vector alone (the corridor scenario has no camera).
    let late = reg.build(&spec("late", None, 5), 1).unwrap();
    let q = late.q_values(&[], &[&[0.1, 0.2, 0.3, 0.4, 0.5]]).unwrap();
    assert_eq!(q[0].len(), 3);
    // Pure and interactive fusion need the image and say so.
    for fusion in ["pure", "interactive"] {
        match reg.build(&spec(fusion, None, 5), 1) {
            Err(NetError::MissingImage { fusion: f }) => assert_eq!(f, fusion),
            other => panic!("{fusion}: expected MissingImage, got {other:?}"),
        }
    }
    let err = reg
        .build(&spec("early", None, 5), 1)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unknown fusion strategy `early`") && err.contains("late"),
        "{err}"
    );
}

#[test]
fn parameter_counts_match_the_paper_network() {
    // conv 1216 + 4640 + 4128, FC1 8*64+64, FC 192*512+512, out 512*3+3 (as in the PyTorch bench).
    let net = FusionRegistry::builtin()
        .build(&spec("late", Some(IMAGE), 8), 0)
        .unwrap();
    assert_eq!(
        net.params().num_scalars(),
        1216 + 4640 + 4128 + 576 + 98_816 + 1539
    );
}

fn loss_of(q: &Tensor) -> Tensor {
    let w = Tensor::from_vec(
        (0..q.elem_count())
            .map(|i| ((i % 7) as f32 - 3.0) / 3.0)
            .collect::<Vec<_>>(),
        q.dims(),
        &Device::Cpu,
    )
    .unwrap();
    (q * w).unwrap().sum_all().unwrap()
}

#[test]
fn fast_path_matches_stock_layers_forward_and_backward() {
    let reg = FusionRegistry::builtin();
    for fusion in ["pure", "late", "interactive"] {
        let net = reg.build(&spec(fusion, Some(IMAGE), 15), 3).unwrap();
        for b in [1, 32] {
            let (img, vec) = observations(b, 3 * 64 * 64, 15, 7 + b as u64);
            let fast_in = net.input(&refs(&img), &refs(&vec), false).unwrap();
            let ref_in = net.input(&refs(&img), &refs(&vec), true).unwrap();
            let qf = net.forward(&fast_in, Mode::TRAIN).unwrap();
            let qr = net
                .forward(
                    &ref_in,
                    Mode {
                        grad: true,
                        reference: true,
                    },
                )
                .unwrap();
            let e = max_rel(&qf, &qr);
            assert!(e < 1e-5, "{fusion} B={b}: forward differs by {e}");
            let gf = loss_of(&qf).backward().unwrap();
            let gr = loss_of(&qr).backward().unwrap();
            for (name, var) in net.params().iter() {
                let (a, r) = (gf.get(var.as_tensor()), gr.get(var.as_tensor()));
                let (a, r) = (
                    a.unwrap_or_else(|| panic!("{fusion}: no gradient for {name}")),
                    r.unwrap(),
                );
                let e = max_rel(a, r);
                assert!(
                    e < 1e-4,
                    "{fusion} B={b}: gradient of {name} differs by {e}"
                );
            }
        }
    }
}

#[test]
fn interactive_fusion_gradients_reach_the_vector_branch() {
    let net = FusionRegistry::builtin()
        .build(&spec("interactive", Some(IMAGE), 15), 11)
        .unwrap();
    let (img, vec) = observations(4, 3 * 64 * 64, 15, 99);
    let input = net.input(&refs(&img), &refs(&vec), false).unwrap();
    let loss = |net: &QNet| {
        loss_of(&net.forward(&input, Mode::TRAIN).unwrap())
            .to_scalar::<f32>()
            .unwrap() as f64
    };
    let grads = loss_of(&net.forward(&input, Mode::TRAIN).unwrap())
        .backward()
        .unwrap();
    // The vector branch: FC1 on the vector and a multiplier head of each conv layer.
    for name in ["fv.weight", "fv.bias", "m1.weight", "m2.bias", "m3.weight"] {
        let var = net.params().get(name).unwrap();
        let g = grads
            .get(var.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let values = var
            .as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        // The three largest analytic components (so the check is not trivially 0 = 0).
        let mut order: Vec<usize> = (0..g.len()).collect();
        order.sort_by(|&a, &b| g[b].abs().total_cmp(&g[a].abs()));
        assert!(
            g[order[0]].abs() > 1e-4,
            "{name}: no gradient reaches the vector branch"
        );
        for &i in &order[..3] {
            let h = 1e-2f32;
            let shifted = |d: f32| {
                let mut v = values.clone();
                v[i] += d;
                var.set(&Tensor::from_vec(v, var.dims(), &Device::Cpu).unwrap())
                    .unwrap();
                let l = loss(&net);
                var.set(&Tensor::from_vec(values.clone(), var.dims(), &Device::Cpu).unwrap())
                    .unwrap();
                l
            };
            let fd = (shifted(h) - shifted(-h)) / (2.0 * h as f64);
            let an = g[i] as f64;
            assert!(
                (fd - an).abs() <= 0.05 * an.abs() + 1e-3,
                "{name}[{i}]: analytic {an} vs finite difference {fd}"
            );
        }
    }
}

fn tiny_cfg(algo: Algo) -> TrainConfig {
    TrainConfig {
        fusion: "late".into(),
        algo,
        seed: 5,
        gamma: 0.9,
        network: NetworkConfig {
            hidden: 16,
            vector_hidden: 8,
        },
        ..TrainConfig::default()
    }
}

#[test]
fn ddqn_loss_on_a_hand_made_batch() {
    let reg = FusionRegistry::builtin();
    let spec = NetSpec {
        layers: NetworkConfig {
            hidden: 16,
            vector_hidden: 8,
        },
        ..spec("late", None, 2)
    };
    let dev = Device::Cpu;
    let vectors = |v: &[f32]| Some(Tensor::from_slice(v, (v.len() / 2, 2), &dev).unwrap());
    let batch = Batch {
        s: shopfloor_learn::net::NetInput {
            batch: 3,
            image: None,
            vector: vectors(&[0.5, -0.5, 1.0, 0.0, -1.0, 0.25]),
        },
        actions: Tensor::from_slice(&[2u32, 0, 1], 3, &dev).unwrap(),
        rewards: vec![1.0, -1.0, 0.5],
        terminated: vec![0.0, 1.0, 0.0],
        // The third is a two-step return: it bootstraps with γ².
        discounts: vec![0.9, 0.9, 0.81],
        s2: shopfloor_learn::net::NetInput {
            batch: 3,
            image: None,
            vector: vectors(&[0.0, 1.0, 0.3, 0.3, 0.9, -0.9]),
        },
    };
    let mut differs = false;
    for algo in [Algo::Ddqn, Algo::Dqn] {
        let agent = Agent::new(&reg, &spec, &tiny_cfg(algo), AgentOptions::default()).unwrap();
        // Make the target network differ from the online one so the two targets can differ.
        for (_, v) in agent.target().params().iter() {
            v.set(&(v.as_tensor() * -1.5).unwrap()).unwrap();
        }
        let q = |net: &QNet, x: &shopfloor_learn::net::NetInput| {
            net.forward(x, Mode::INFER)
                .unwrap()
                .to_vec2::<f32>()
                .unwrap()
        };
        let (qs, qo, qt) = (
            q(agent.online(), &batch.s),
            q(agent.online(), &batch.s2),
            q(agent.target(), &batch.s2),
        );
        let argmax = |r: &[f32]| {
            (0..3)
                .max_by(|&a, &b| r[a].total_cmp(&r[b]).then(b.cmp(&a)))
                .unwrap()
        };
        let mut expected = 0f64;
        for i in 0..3 {
            let a2 = match algo {
                Algo::Ddqn => argmax(&qo[i]),
                Algo::Dqn => argmax(&qt[i]),
            };
            if argmax(&qo[i]) != argmax(&qt[i]) {
                differs = true;
            }
            let y = batch.rewards[i] + batch.discounts[i] * (1.0 - batch.terminated[i]) * qt[i][a2];
            let a = [2usize, 0, 1][i];
            expected += ((qs[i][a] - y) as f64).powi(2) / 3.0;
        }
        let got = agent.loss(&batch).unwrap().to_scalar::<f32>().unwrap() as f64;
        assert!(
            (got - expected).abs() < 1e-5 * expected.max(1.0),
            "{algo:?}: {got} vs {expected}"
        );
        let flat = |m: &[Vec<f32>]| m.iter().flatten().copied().collect::<Vec<_>>();
        let y = td_targets(
            algo,
            &batch.discounts,
            &batch.rewards,
            &batch.terminated,
            &flat(&qo),
            &flat(&qt),
            3,
        );
        assert_eq!(y[1], -1.0, "a terminal transition does not bootstrap");
    }
    assert!(
        differs,
        "the batch should exercise a case where online and target argmax differ"
    );
}

#[test]
fn checkpoint_round_trip_gives_identical_q_values() {
    let scenario = shopfloor_core::scenario::Scenario::bundled("corridor").unwrap();
    let env = shopfloor_core::PluginSet::new()
        .with(shopfloor_core::TruthObservationPlugin)
        .build(scenario)
        .unwrap();
    let cfg = tiny_cfg(Algo::Ddqn);
    let net = FusionRegistry::builtin()
        .build(&shopfloor_learn::train::spec_for(&env, &cfg), 21)
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.safetensors");
    shopfloor_learn::train::export_policy(&path, &net, &env, &cfg, Progress::default()).unwrap();
    assert!(path.with_extension("json").exists(), "sidecar written");
    let policy = CheckpointPolicy::load(&path).unwrap();
    policy.check_compatible(&env).unwrap();
    let (_, vecs) = observations(9, 0, 5, 3);
    let a = net.q_values(&[], &refs(&vecs)).unwrap();
    let b = policy.q_values_batch(&[], &refs(&vecs)).unwrap();
    assert_eq!(a, b, "Q-values after a round trip are bit-identical");

    // A missing file, a corrupt file and a mismatched environment are clear errors.
    match CheckpointPolicy::load(dir.path().join("nope.safetensors")) {
        Err(CheckpointError::Missing { .. }) => {}
        other => panic!("expected Missing, got {other:?}"),
    }
    let mut bytes = std::fs::read(&path).unwrap();
    let bad = dir.path().join("bad.safetensors");
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let err = CheckpointPolicy::load(&bad).unwrap_err();
    assert!(matches!(err, CheckpointError::Corrupt { .. }), "{err}");
    bytes[9] ^= 0x55;
    std::fs::write(&bad, &bytes).unwrap();
    assert!(matches!(
        CheckpointPolicy::load(&bad),
        Err(CheckpointError::Corrupt { .. })
    ));
    std::fs::write(&bad, b"not a checkpoint at all").unwrap();
    let msg = CheckpointPolicy::load(&bad).unwrap_err().to_string();
    assert!(
        msg.contains("bad.safetensors") && msg.contains("corrupt"),
        "{msg}"
    );

    let factory = shopfloor_core::scenario::Scenario::bundled("factory").unwrap();
    let other = shopfloor_core::PluginSet::new()
        .with(shopfloor_core::TruthObservationPlugin)
        .build(factory)
        .unwrap();
    let msg = policy.check_compatible(&other).unwrap_err().to_string();
    assert!(
        msg.contains("does not match") && msg.contains("vector"),
        "{msg}"
    );

    // The sidecar and the embedded JSON agree.
    let side: checkpoint::CheckpointMeta =
        serde_json::from_str(&std::fs::read_to_string(path.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(&side, policy.meta());
}

/// An ensemble checkpoint (`shopfloor_learn::ensemble`, `shopfloor policy ensemble`) loads as
/// one policy whose Q-values are the mean of its members', records where each member came from,
/// writes the same bytes twice, and refuses members that do not fit together.
#[test]
fn an_ensemble_acts_on_the_mean_of_its_members_q_values() {
    use shopfloor_learn::checkpoint::CheckpointKind;
    use shopfloor_learn::ensemble;
    let build_env = |name: &str| {
        shopfloor_core::PluginSet::new()
            .with(shopfloor_core::TruthObservationPlugin)
            .build(shopfloor_core::scenario::Scenario::bundled(name).unwrap())
            .unwrap()
    };
    let env = build_env("corridor");
    let dir = tempfile::tempdir().unwrap();
    let mut nets = Vec::new();
    let mut paths = Vec::new();
    for seed in [21, 22, 23] {
        let cfg = TrainConfig {
            seed,
            ..tiny_cfg(Algo::Ddqn)
        };
        let net = FusionRegistry::builtin()
            .build(&shopfloor_learn::train::spec_for(&env, &cfg), seed)
            .unwrap();
        let path = dir.path().join(format!("member{seed}.safetensors"));
        shopfloor_learn::train::export_policy(&path, &net, &env, &cfg, Progress::default())
            .unwrap();
        nets.push(net);
        paths.push(path);
    }
    let out = dir.path().join("ensemble.safetensors");
    let meta = ensemble::write(&out, &paths).unwrap();
    assert_eq!(meta.kind, CheckpointKind::Ensemble);
    let members = &meta.ensemble.as_ref().unwrap().members;
    assert_eq!(
        members.iter().map(|m| m.seed).collect::<Vec<_>>(),
        [21, 22, 23]
    );
    assert!(members.iter().all(|m| m.sha256.len() == 64));
    assert_ne!(members[0].sha256, members[1].sha256);

    let policy = CheckpointPolicy::load(&out).unwrap();
    assert_eq!(policy.networks(), 3);
    policy.check_compatible(&env).unwrap();
    let (_, vecs) = observations(17, 0, 5, 9);
    let got = policy.q_values_batch(&[], &refs(&vecs)).unwrap();
    let each: Vec<_> = nets
        .iter()
        .map(|n| n.q_values(&[], &refs(&vecs)).unwrap())
        .collect();
    let mut disagree = false;
    for (row, q) in got.iter().enumerate() {
        for (a, v) in q.iter().enumerate() {
            let mean = each.iter().map(|m| m[row][a]).sum::<f32>() / 3.0;
            assert!(
                (v - mean).abs() <= 1e-6 * mean.abs().max(1.0),
                "{v} vs {mean}"
            );
        }
        let argmax = |q: &[f32]| shopfloor_learn::net::argmax(q);
        disagree |= each.iter().any(|m| argmax(&m[row]) != argmax(q));
    }
    assert!(
        disagree,
        "the members should not all agree with the ensemble on every observation"
    );

    // Writing the same ensemble again gives the same bytes.
    let again = dir.path().join("again.safetensors");
    ensemble::write(&again, &paths).unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&again).unwrap());

    // One member, a nested ensemble, and a member trained on another observation are refused.
    let msg = ensemble::write(&again, &paths[..1])
        .unwrap_err()
        .to_string();
    assert!(msg.contains("at least two"), "{msg}");
    let twice = [paths[0].clone(), paths[1].clone(), paths[0].clone()];
    let msg = ensemble::write(&again, &twice).unwrap_err().to_string();
    assert!(
        msg.contains("member 2 is the same file as member 0"),
        "{msg}"
    );
    // The same parameters in another file (other counters) would count twice: refused.
    let copy = dir.path().join("member21_again.safetensors");
    let progress = Progress {
        env_steps: 5,
        ..Progress::default()
    };
    let cfg21 = TrainConfig {
        seed: 21,
        ..tiny_cfg(Algo::Ddqn)
    };
    shopfloor_learn::train::export_policy(&copy, &nets[0], &env, &cfg21, progress).unwrap();
    let msg = ensemble::write(&again, &[paths[0].clone(), paths[1].clone(), copy.clone()])
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("member 2 holds the same parameters as member 0"),
        "{msg}"
    );

    // Snapshots of run folders: the kept parameters, and with `KeptAndLast` the last ones too,
    // unless they are the same parameters.
    use shopfloor_learn::checkpoint::{BEST_FILE, CHECKPOINT_FILE};
    use shopfloor_learn::ensemble::Snapshots;
    let run = |name: &str, best: &std::path::Path, last: &std::path::Path| {
        let folder = dir.path().join(name);
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::copy(best, folder.join(BEST_FILE)).unwrap();
        std::fs::copy(last, folder.join(CHECKPOINT_FILE)).unwrap();
        folder
    };
    let moved_on = run("moved_on", &paths[0], &paths[1]);
    let ended_best = run("ended_best", &paths[2], &paths[2]);
    let runs = [moved_on.clone(), ended_best.clone()];
    assert_eq!(
        ensemble::member_files(&runs, Snapshots::Kept).unwrap(),
        [moved_on.join(BEST_FILE), ended_best.join(BEST_FILE)]
    );
    let files = ensemble::member_files(&runs, Snapshots::KeptAndLast).unwrap();
    assert_eq!(
        files,
        [
            moved_on.join(BEST_FILE),
            moved_on.join(CHECKPOINT_FILE),
            ended_best.join(BEST_FILE)
        ]
    );
    let snapshot = ensemble::build(&files).unwrap().0;
    assert_eq!(ensemble::member_count(&snapshot), 3);

    let nested = [out.clone(), paths[0].clone()];
    let msg = ensemble::write(&again, &nested).unwrap_err().to_string();
    assert!(msg.contains("already an ensemble"), "{msg}");
    let factory = build_env("factory");
    let cfg = tiny_cfg(Algo::Ddqn);
    let other = FusionRegistry::builtin()
        .build(&shopfloor_learn::train::spec_for(&factory, &cfg), 3)
        .unwrap();
    let other_path = dir.path().join("factory.safetensors");
    shopfloor_learn::train::export_policy(&other_path, &other, &factory, &cfg, Progress::default())
        .unwrap();
    let mixed = [paths[0].clone(), other_path];
    let msg = ensemble::write(&again, &mixed).unwrap_err().to_string();
    assert!(
        msg.contains("factory.safetensors") && msg.contains("member 1") && msg.contains("vector"),
        "{msg}"
    );

    // The command line: a table of the members, and exit code 2 with the reason on bad input.
    let cli = |args: &[&std::path::Path]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_shopfloor"))
            .args(["policy", "ensemble"])
            .args(args)
            .output()
            .unwrap()
    };
    let cli_out = dir.path().join("cli.safetensors");
    let o = cli(&[&paths[0], &paths[1], "--out".as_ref(), &cli_out]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("| 1 |") && stdout.contains("2 late networks"),
        "{stdout}"
    );
    assert_eq!(CheckpointPolicy::load(&cli_out).unwrap().networks(), 2);
    let o = cli(&[
        &moved_on,
        &ended_best,
        "--with-last".as_ref(),
        "--out".as_ref(),
        &cli_out,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(CheckpointPolicy::load(&cli_out).unwrap().networks(), 3);
    let o = cli(&[&mixed[0], &mixed[1], "--out".as_ref(), &cli_out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("member 1 does not fit"));
}
