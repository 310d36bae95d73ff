"""Speed of the axisymmetric BEM at the automatic resolution against a dense-Newton baseline.

Run: ``python benchmarks/bench_solver.py [--repeat 3] [--no-baseline]``.

For the smooth sphere at mu = 1 and the seed's cases A2, A3, A4 it prints steps, Newton iterations,
seconds (best of ``--repeat``) and F_c, then the same runs with the baseline corrector (plain Newton
from the previous state, numpy LU of the full Jacobian at every iteration, one Cholesky for the
stability check), in the same process, and the ratio.  Goals (one core): smooth mu = 1 <= 0.3 s,
A4 <= 3 s, and >= 10x faster than the baseline on A4.
"""

from __future__ import annotations

import argparse
import time

from _common import machine
from baseline import run_baseline

from solver.params import Scene, seed_case
from solver.run import run_point

SCENES = {
    "smooth mu=1": Scene(0.0, 0.0, 1.0, label="smooth"),
    "A2": seed_case("A2"),
    "A3": seed_case("A3"),
    "A4": seed_case("A4"),
}


def best_of(scene, repeat, baseline=False):
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = run_baseline(scene) if baseline else run_point(scene)
        dt = time.perf_counter() - t0
        if best is None or dt < best[0]:
            best = (dt, r)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--only", nargs="*", default=None)
    args = ap.parse_args(argv)
    print(f"machine: {machine()}; BLAS/numba threads pinned to 1")
    run_point(Scene(0.0, 0.0, 1.0))  # warm-up: numba cache, imports
    head = f"{'scene':<12} {'N':>5} {'steps':>6} {'iters':>6} {'seconds':>8} {'F_c':>8}"
    print(head + f" | {'base s':>8} {'base it':>8} {'base F_c':>8} {'speed-up':>8}")
    for name, scene in SCENES.items():
        if args.only and name not in args.only:
            continue
        dt, r = best_of(scene, args.repeat)
        line = (
            f"{name:<12} {r.resolution['n_nodes']:>5} {r.n_steps:>6} {r.n_iterations:>6} "
            f"{dt:>8.3f} {r.pull_off_force:>8.4f}"
        )
        if not args.no_baseline:
            bt, b = best_of(scene, 1, baseline=True)
            line += f" | {bt:>8.3f} {b.n_iterations:>8} {b.pull_off_force:>8.4f} {bt / dt:>7.1f}x"
        print(line, flush=True)


if __name__ == "__main__":
    main()
