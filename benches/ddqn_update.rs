//! One Double-DQN update (batch 32) and one batch-1 greedy forward of the paper's Table-1
//! network with late fusion (image 3×64×64, vector 8, 3 actions: the network of
//! `benches/pytorch/torch_ddqn_step.py`, the PyTorch reference), on one thread, in two implementations:
//! - `fast`: the matmul formulation on pre-built conv1 patches, fused `LinAct` layers and the
//!   fused in-place Adam (what training runs);
//! - `stock`: `candle_nn`-style layers (`conv2d`, `matmul` + `broadcast_add`) and
//!   `candle_nn::AdamW`, the reference the fast path is checked against.
//!
//! Batches are built before timing (eight distinct ones, cycled), as in the PyTorch script.
//!
//! Run: `cargo bench --bench ddqn_update` (one math thread is forced; malloc is tuned as in
//! training). For the side-by-side figure, run the PyTorch script in the same minute:
//! `python benches/pytorch/torch_ddqn_step.py --threads 1`.

use candle_core::{Device, Tensor};
use criterion::{Criterion, criterion_group};
use shopfloor_learn::config::{TargetUpdate, TrainConfig};
use shopfloor_learn::net::{FusionRegistry, NetInput, NetSpec, NetworkConfig};
use shopfloor_learn::replay::Batch;
use shopfloor_learn::{Agent, AgentOptions};

const B: usize = 32;
const VEC: usize = 8;

fn spec() -> NetSpec {
    NetSpec {
        fusion: "late".into(),
        image: Some([3, 64, 64]),
        vector_len: VEC,
        actions: 3,
        layers: NetworkConfig::default(),
    }
}

fn config() -> TrainConfig {
    TrainConfig {
        gamma: 0.99,
        max_grad_norm: None,
        target_update: TargetUpdate::Hard { period: u64::MAX },
        optimizer: shopfloor_learn::config::OptimizerConfig {
            lr: 1e-4,
            ..Default::default()
        },
        ..TrainConfig::default()
    }
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
    }
}

fn observations(rng: &mut Lcg, n: usize) -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let img = (0..n)
        .map(|_| (0..3 * 64 * 64).map(|_| rng.next()).collect())
        .collect();
    let vec = (0..n)
        .map(|_| (0..VEC).map(|_| rng.next() * 2.0 - 1.0).collect())
        .collect();
    (img, vec)
}

fn r(v: &[Vec<f32>]) -> Vec<&[f32]> {
    v.iter().map(|x| x.as_slice()).collect()
}

fn batches(agent: &Agent, reference: bool) -> Vec<Batch> {
    let mut rng = Lcg(7);
    let net = agent.online();
    (0..8)
        .map(|_| {
            let (si, sv) = observations(&mut rng, B);
            let (ni, nv) = observations(&mut rng, B);
            let s: NetInput = net.input(&r(&si), &r(&sv), reference).unwrap();
            let s2 = net.input(&r(&ni), &r(&nv), reference).unwrap();
            let actions: Vec<u32> = (0..B).map(|_| (rng.next() * 3.0) as u32 % 3).collect();
            Batch {
                s,
                actions: Tensor::from_vec(actions, B, &Device::Cpu).unwrap(),
                rewards: (0..B).map(|_| rng.next() * 2.0 - 1.0).collect(),
                terminated: (0..B)
                    .map(|_| if rng.next() < 0.05 { 1.0 } else { 0.0 })
                    .collect(),
                discounts: vec![0.99; B],
                s2,
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let registry = FusionRegistry::builtin();
    let mut group = c.benchmark_group("ddqn_update_b32");
    group
        .sample_size(30)
        .measurement_time(std::time::Duration::from_secs(12));
    for (name, reference) in [("fast", false), ("stock", true)] {
        let mut agent =
            Agent::new(&registry, &spec(), &config(), AgentOptions { reference }).unwrap();
        let data = batches(&agent, reference);
        for b in &data[..4] {
            agent.update(b).unwrap();
        }
        let mut i = 0;
        group.bench_function(name, |bench| {
            bench.iter(|| {
                i = (i + 1) % data.len();
                agent.update(&data[i]).unwrap()
            })
        });
    }
    group.finish();

    let mut group = c.benchmark_group("greedy_infer_b1");
    group
        .sample_size(50)
        .measurement_time(std::time::Duration::from_secs(5));
    for (name, reference) in [("fast", false), ("stock", true)] {
        let agent = Agent::new(&registry, &spec(), &config(), AgentOptions { reference }).unwrap();
        let mut rng = Lcg(11);
        let (img, vec) = observations(&mut rng, 1);
        let input = agent
            .online()
            .input(&[img[0].as_slice()], &[vec[0].as_slice()], reference)
            .unwrap();
        group.bench_function(name, |bench| {
            bench.iter(|| agent.greedy(&input).unwrap()[0])
        });
    }
    group.finish();

    // Acting from a raw observation: quantise + patch layout + forward + argmax.
    let policy_net = registry.build(&spec(), 0).unwrap();
    let mut rng = Lcg(13);
    let (img, vec) = observations(&mut rng, 1);
    c.bench_function("act_from_observation_b1", |bench| {
        bench.iter(|| {
            policy_net
                .q_values(&[img[0].as_slice()], &[vec[0].as_slice()])
                .unwrap()
        })
    });
}

criterion_group!(benches, bench);

fn main() {
    // SAFETY: first thing in main, before any thread exists.
    unsafe { shopfloor_learn::runtime::init_cpu_training(1) };
    eprintln!(
        "candle math threads: {}",
        shopfloor_learn::runtime::math_threads()
    );
    benches();
    Criterion::default().configure_from_args().final_summary();
}
