//! The ORCA solver alone (`shopfloor_crowd::orca`, what the `orca` pedestrian model and policy
//! run every tick): one step of 100 agents, and of 100 to 1000 agents at a constant density
//! (one per 9.3 m^2, the factory's with 30 people) on open floors, where the cost per agent
//! should stay flat. Agents start on a jittered lattice, walking at 1 m/s to random goals, and
//! the crowd is advanced 50 steps before timing so the velocities (and so the half-planes)
//! are the ones of a crowd in motion. Criterion's throughput is in agents, so its
//! "elements/s" reads as agent-steps per second.
//!
//! Run with `cargo bench --bench orca`.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use shopfloor::core::geometry::Vec2;
use shopfloor::crowd::orca::{Agent, Obstacles, OrcaParams, OrcaSolver};

/// Square metres per agent.
const AREA_PER_AGENT: f64 = 9.3;
/// Control period, seconds.
const DT: f64 = 0.1;

/// A crowd of `n` on a square floor at the bench's density, advanced 50 steps.
fn crowd(n: usize) -> (Vec<Agent>, Vec<Vec2>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(n as u64);
    let side = (n as f64 * AREA_PER_AGENT).sqrt();
    let per_row = (n as f64).sqrt().ceil() as usize;
    let pitch = side / per_row as f64;
    let mut agents = Vec::with_capacity(n);
    let mut goals = Vec::with_capacity(n);
    for k in 0..n {
        let jitter = Vec2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2));
        let position = Vec2::new((k % per_row) as f64, (k / per_row) as f64) * pitch + jitter;
        goals.push(Vec2::new(
            rng.random_range(0.0..side),
            rng.random_range(0.0..side),
        ));
        agents.push(Agent {
            position,
            velocity: Vec2::zeros(),
            preferred: Vec2::zeros(),
            radius: 0.25,
            max_speed: 1.0,
            responsive: true,
        });
    }
    let mut solver = OrcaSolver::new(OrcaParams::default());
    let mut out = Vec::new();
    for _ in 0..50 {
        advance(&mut solver, &mut agents, &goals, &mut out);
    }
    (agents, goals)
}

fn advance(solver: &mut OrcaSolver, agents: &mut [Agent], goals: &[Vec2], out: &mut Vec<Vec2>) {
    for (a, g) in agents.iter_mut().zip(goals) {
        let d = g - a.position;
        a.preferred = if d.norm() > 1.0 { d.normalize() } else { d };
    }
    solver.step(agents, &Obstacles::new(), DT, out);
    for (a, v) in agents.iter_mut().zip(out.iter()) {
        a.velocity = *v;
        a.position += v * DT;
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("orca_step");
    for n in [100usize, 200, 500, 1000] {
        let (agents, _) = crowd(n);
        let mut solver = OrcaSolver::new(OrcaParams::default());
        let mut out = Vec::new();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::new("agents", n), &agents, |b, agents| {
            b.iter(|| {
                solver.step(agents, &Obstacles::new(), DT, &mut out);
                std::hint::black_box(&out);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
