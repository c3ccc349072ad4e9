"""PySocialForce with N people in the factory hall of scenarios/factory.ron, the peer figure for
`cargo bench --workspace --bench people` (people/factory/N).

The hall's solids become PySocialForce obstacle lines: the perimeter walls' inner faces, every
box's four edges (turned boxes turned), each cylinder as a 12-sided polygon and each gate post
as a 0.2 m square. People start at random free points and walk to random free goals (as
shopfloor's social-force walkers do), 0.1 s a step; the time of `Simulator.step()` is taken after
a warm-up (numba compiles on the first steps).

    python -m venv .venv && .venv/bin/pip install pysocialforce
    .venv/bin/python benches/pysocialforce/pysocialforce_factory.py --people 30 300
"""

import argparse
import logging
import math
import os
import tempfile
import time

import numpy as np

# PySocialForce configures its logger (and matplotlib's) to DEBUG on import: silence them.
logging.disable(logging.INFO)
# PySocialForce's logger writes file.log into the working directory: keep it out of the tree.
os.chdir(tempfile.mkdtemp(prefix="pysocialforce-"))
import pysocialforce as psf  # noqa: E402

SIZE = (20.0, 14.0)
WALL = 0.3
# (centre, size, yaw in degrees) and (centre, radius), from scenarios/factory.ron.
BOXES = [
    ((6.0, 4.0), (1.4, 1.2), 0.0),
    ((14.5, 11.3), (1.4, 1.2), 0.0),
    ((10.5, 2.4), (2.0, 1.4), 0.0),
    ((12.6, 5.0), (1.6, 1.0), 20.0),
    ((10.8, 10.4), (1.8, 1.2), 0.0),
    ((5.0, 12.9), (6.0, 0.8), 0.0),
    ((0.8, 8.5), (0.8, 5.0), 0.0),
    ((4.0, 8.2), (1.2, 1.2), 10.0),
    ((16.0, 1.5), (2.4, 1.6), 0.0),
]
CYLINDERS = [((18.4, 8.6), 0.6), ((7.5, 7.5), 0.35)]
POSTS = [
    (6.0, 2.8), (6.0, 1.2), (9.2, 6.3), (10.8, 6.3),
    (14.5, 10.3), (14.5, 8.7), (18.3, 4.8), (16.7, 4.8),
]


def polygon_lines(points):
    """PySocialForce's obstacle lines ([x1, x2, y1, y2]) round a closed polygon."""
    n = len(points)
    return [
        [points[k][0], points[(k + 1) % n][0], points[k][1], points[(k + 1) % n][1]]
        for k in range(n)
    ]


def box_corners(centre, size, yaw_deg):
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    hx, hy = size[0] / 2, size[1] / 2
    return [
        (centre[0] + c * x - s * y, centre[1] + s * x + c * y)
        for x, y in [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    ]


def obstacles():
    lines = polygon_lines([(WALL, WALL), (SIZE[0] - WALL, WALL),
                           (SIZE[0] - WALL, SIZE[1] - WALL), (WALL, SIZE[1] - WALL)])
    for centre, size, yaw in BOXES:
        lines += polygon_lines(box_corners(centre, size, yaw))
    for centre, r in CYLINDERS:
        lines += polygon_lines([(centre[0] + r * math.cos(2 * math.pi * k / 12),
                                 centre[1] + r * math.sin(2 * math.pi * k / 12)) for k in range(12)])
    for p in POSTS:
        lines += polygon_lines(box_corners(p, (0.2, 0.2), 0.0))
    return lines


def free(p, margin=0.4):
    if not (WALL + margin < p[0] < SIZE[0] - WALL - margin and WALL + margin < p[1] < SIZE[1] - WALL - margin):
        return False
    for centre, size, yaw in BOXES:
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        dx, dy = p[0] - centre[0], p[1] - centre[1]
        x, y = c * dx + s * dy, -s * dx + c * dy
        if abs(x) < size[0] / 2 + margin and abs(y) < size[1] / 2 + margin:
            return False
    return all(math.dist(p, c) > r + margin for c, r in CYLINDERS)


def random_free(rng):
    while True:
        p = (rng.uniform(0, SIZE[0]), rng.uniform(0, SIZE[1]))
        if free(p):
            return p


def ms_per_step(people, steps, warmup, seed):
    rng = np.random.default_rng(seed)
    state = []
    for _ in range(people):
        p, g = random_free(rng), random_free(rng)
        state.append([p[0], p[1], 0.0, 0.0, g[0], g[1]])
    sim = psf.Simulator(np.array(state), obstacles=obstacles())
    sim.step(warmup)
    t = time.perf_counter()
    sim.step(steps)
    return (time.perf_counter() - t) * 1e3 / steps


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--people", type=int, nargs="+", default=[30, 300])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"obstacle lines: {len(obstacles())}")
    for n in args.people:
        steps = args.steps if n <= 100 else max(5, args.steps // 5)
        print(f"PySocialForce, factory hall, {n} people: {ms_per_step(n, steps, args.warmup, args.seed):.2f} ms/step")


if __name__ == "__main__":
    main()
