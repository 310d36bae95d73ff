"""Cost of many ring contacts on the JKR side: seconds against xi1 at xi2 = 0.4, mu = 2, 10, 20.

Run: ``python benchmarks/bench_rings.py [--xi1 10 20 30 50] [--mu 2 10 20] [--dense-max 30]
[--n-hodlr N] [--n-active N]``.

A strong ripple (xi2 = 0.4) holds more ring contacts the larger xi1, each with a fine zone of its
own at both edges, so the moving mesh's largest size (annuli) grows with xi1.  For each (xi1, mu)
the bench runs the full cycle at automatic settings and prints the largest mesh, steps, seconds
(wall clock), cpu s (the process' CPU time, which a shared machine's other jobs disturb less),
F_c and W_d; then the fitted exponent ``p`` of ``seconds ~ annuli^p`` per mu (least squares over
the points run).  Up to ``--dense-max`` in xi1 it also runs the same point on the dense path only
(the active-set and prefix factors on every mesh, as before the compressed stiffness:
``compressed.N_HODLR`` set out of reach), in the same process and interleaved, and prints the
time ratios (dense / default, wall and CPU) and the relative differences of F_c and W_d.  One
thread per process; the machine is printed first.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from _common import machine
from bench_mu import fit_exponent

from solver.params import Scene
from solver.run import run_point
from solver.system import compressed, reduced_hessian
from solver.system.hodlr import Hodlr

XI1 = (10.0, 20.0, 30.0, 50.0)
MUS = (2.0, 10.0, 20.0)
XI2 = 0.4


def run(xi1: float, mu: float, dense: bool):
    """One cycle and its CPU seconds; ``dense``: with the dense factors on every mesh."""
    saved = compressed.N_HODLR
    try:
        if dense:
            compressed.N_HODLR = sys.maxsize
        t0 = time.process_time()
        r = run_point(Scene(xi1, XI2, mu))
        return r, time.process_time() - t0
    finally:
        compressed.N_HODLR = saved


def rel(a: float, b: float) -> float:
    return (a - b) / abs(b) if b else math.nan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--xi1", nargs="*", type=float, default=list(XI1))
    ap.add_argument("--mu", nargs="*", type=float, default=list(MUS))
    ap.add_argument("--dense-max", type=float, default=30.0, help="dense reference up to this xi1")
    ap.add_argument(
        "--n-hodlr", type=int, default=None,
        help="the compressed stiffness from this many annuli on (default: compressed.N_HODLR)",
    )  # fmt: skip
    ap.add_argument(
        "--n-active", type=int, default=None,
        help="the dense path's active-set factor from this many annuli on (default: "
        "reduced_hessian.N_ACTIVE)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.n_hodlr is not None:
        compressed.N_HODLR = args.n_hodlr
    if args.n_active is not None:
        reduced_hessian.N_ACTIVE = args.n_active
    print(f"machine: {machine()}; xi2 = {XI2}; N_HODLR = {compressed.N_HODLR}; "
          f"N_ACTIVE = {reduced_hessian.N_ACTIVE}")  # fmt: skip
    run_point(Scene(0.0, 0.0, 1.0))  # compile the kernels outside the timings
    Hodlr.compress(2.0 * np.eye(4), 1e-12, leaf=1).factor(np.zeros(4)).solve(
        np.ones(4)
    )  # (its own)
    print(f"{'mu':>4} {'xi1':>5} {'annuli':>6} {'steps':>6} {'seconds':>8} {'cpu s':>8} {'F_c':>9} "
          f"{'W_d':>9} | {'dense s':>8} {'cpu s':>8} {'ratio':>6} {'cpu':>6} {'dF_c':>9} "
          f"{'dW_d':>9}  status")  # fmt: skip
    for mu in args.mu:
        sizes, secs, cpus = [], [], []
        for xi1 in args.xi1:
            r, cpu = run(xi1, mu, dense=False)
            n = r.resolution.get("n_nodes_max", r.resolution["n_nodes"])
            line = (f"{mu:>4g} {xi1:>5g} {n:>6} {r.n_steps:>6} {r.wall_time_s:>8.2f} {cpu:>8.2f} "
                    f"{r.pull_off_force:>9.5f} {r.dissipated_energy:>9.5f}")  # fmt: skip
            if xi1 <= args.dense_max:
                b, b_cpu = run(xi1, mu, dense=True)
                line += (f" | {b.wall_time_s:>8.2f} {b_cpu:>8.2f} "
                         f"{b.wall_time_s / r.wall_time_s:>6.2f} {b_cpu / cpu:>6.2f} "
                         f"{rel(r.pull_off_force, b.pull_off_force):>9.1e} "
                         f"{rel(r.dissipated_energy, b.dissipated_energy):>9.1e}")  # fmt: skip
            else:
                line += f" | {'-':>8} {'-':>8} {'-':>6} {'-':>6} {'-':>9} {'-':>9}"
            print(f"{line}  {r.status}", flush=True)
            if r.converged:
                sizes.append(float(n))
                secs.append(r.wall_time_s)
                cpus.append(cpu)
        p = fit_exponent(sizes, secs) if len(sizes) > 1 else math.nan
        p_cpu = fit_exponent(sizes, cpus) if len(sizes) > 1 else math.nan
        print(f"mu = {mu:g}: seconds ~ annuli^p over xi1 = {args.xi1}: p = {p:.2f} "
              f"(cpu s: p = {p_cpu:.2f})", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
