"""Env steps per second from Python, side by side with the Rust step and Gymnasium's vector
envs, on this machine.

    python python/bench.py [--scenario factory] [--seconds 3] [--envs 2 8 32] [--json out.json]

Figures (each the best of --repeats timed windows of --seconds, after a warm-up):
- rust: `Env::step` in a Rust loop (no Python), the baseline;
- single: `env.step` of a `shopfloor.make` env in a Python loop;
- native N: `shopfloor.make_vec(scenario, N)`, steps of all N envs per second (one thread per
  core); native N 1t: the same on one thread (batching without parallelism);
- sync N / async N: `gymnasium.vector.SyncVectorEnv` / `AsyncVectorEnv` over N single envs;
- the overhead of one Python `step` over the Rust step, in microseconds.
Actions are uniform from a seeded generator; episodes reset as they end (autoreset for the
vector envs). Run it on the release build (`maturin develop --release` or the wheel).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

# Running this file puts python/ first on sys.path, where the source package has no built
# module: import the installed (or PYTHONPATH-staged) package instead.
_here = os.path.dirname(os.path.abspath(__file__))
sys.path = [p for p in sys.path if os.path.abspath(p or ".") != _here]

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import shopfloor  # noqa: E402
from shopfloor import _native  # noqa: E402


def timed(step, seconds: float, repeats: int) -> float:
    """Best calls per second of `step` over `repeats` windows of about `seconds`."""
    for _ in range(20):
        step()
    best = 0.0
    for _ in range(repeats):
        calls, start = 0, time.perf_counter()
        while True:
            for _ in range(20):
                step()
            calls += 20
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
        best = max(best, calls / elapsed)
    return best


def single_rate(scenario: str, seconds: float, repeats: int) -> float:
    env = shopfloor.make(scenario)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, env.action_space.n, size=1 << 16).tolist()
    k = 0

    def step():
        nonlocal k
        _, _, terminated, truncated, _ = env.step(actions[k & 0xFFFF])
        k += 1
        if terminated or truncated:
            env.reset()

    return timed(step, seconds, repeats)


def vector_rate(envs, seconds: float, repeats: int) -> float:
    envs.reset(seed=0)
    n = envs.num_envs
    actions = np.random.default_rng(0).integers(0, envs.single_action_space.n, size=(256, n))
    k = 0

    def step():
        nonlocal k
        envs.step(actions[k & 0xFF])
        k += 1

    rate = timed(step, seconds, repeats) * n
    envs.close()
    return rate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="factory")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--envs", type=int, nargs="+", default=[2, 8, 32])
    p.add_argument("--skip-async", action="store_true", help="leave out AsyncVectorEnv")
    p.add_argument("--json", help="also write the figures to this file")
    a = p.parse_args()

    rust_s = min(_native.time_rust_steps(a.scenario, 20_000, seed=r) for r in range(a.repeats))
    single = single_rate(a.scenario, a.seconds, a.repeats)
    rows = {"rust": 1.0 / rust_s, "single": single}
    make = lambda: shopfloor.make(a.scenario)  # noqa: E731
    load_before = os.getloadavg()[0]
    for n in a.envs:
        rows[f"native {n}"] = vector_rate(shopfloor.make_vec(a.scenario, n), a.seconds, a.repeats)
        rows[f"native {n} 1t"] = vector_rate(
            shopfloor.make_vec(a.scenario, n, num_threads=1), a.seconds, a.repeats
        )
        rows[f"sync {n}"] = vector_rate(gymnasium.vector.SyncVectorEnv([make] * n), a.seconds, a.repeats)
        if not a.skip_async:
            rows[f"async {n}"] = vector_rate(
                gymnasium.vector.AsyncVectorEnv([make] * n, context="fork"), a.seconds, a.repeats
            )
    overhead_us = (1.0 / single - rust_s) * 1e6

    print(f"scenario {a.scenario}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"gymnasium {gymnasium.__version__}, numpy {np.__version__}, "
          f"load average {load_before:.1f} -> {os.getloadavg()[0]:.1f}")
    print(f"{'env':<12} {'steps/s':>12}")
    for k, v in rows.items():
        print(f"{k:<12} {v:>12,.0f}")
    print(f"Rust step {rust_s * 1e6:.2f} us, Python step {1e6 / single:.2f} us, "
          f"overhead {overhead_us:.2f} us per step")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"scenario": a.scenario, "cores": os.cpu_count(), "load_average": load_before,
                       "steps_per_s": rows, "rust_step_us": rust_s * 1e6,
                       "python_step_us": 1e6 / single, "overhead_us": overhead_us}, f, indent=2)


if __name__ == "__main__":
    main()
