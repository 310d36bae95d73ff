"""Cost of many ring contacts on the JKR side: seconds against xi1 at xi2 = 0.4, mu = 2, 10, 20.

Run: ``python benchmarks/bench_rings.py [--xi1 10 20 30 50] [--mu 2 10 20] [--dense-max 30]
[--repeat 1] [--n-hodlr N] [--n-active N]``.

A strong ripple (xi2 = 0.4) holds more ring contacts the larger xi1, each with a fine zone of its
own at both edges, so the moving mesh's largest size (annuli) grows with xi1.  For each (xi1, mu)
the bench runs the full cycle at automatic settings and prints the largest mesh, steps, seconds
(wall clock), cpu s (the process' CPU time, which a shared machine's other jobs disturb less),
F_c and W_d; then the fitted exponent ``p`` of ``seconds ~ annuli^p`` per mu (least squares over
the points run).  With ``--repeat k`` every point of a mu runs in ``k`` interleaved rounds (xi1 =
10, 20, ..., then again) and its best wall and CPU seconds are kept: this machine's speed drifts
by up to 1.5x within minutes, and one slow spell on the largest point moved ``p`` by 0.15; a
cycle is deterministic, so the rounds must record the same F_c and W_d (checked, the status
says otherwise).  Up to ``--dense-max`` in xi1 it also runs the same point on the dense path only
(the active-set and prefix factors on every mesh, as before the compressed stiffness:
``compressed.N_HODLR`` set out of reach), once, in the same process after the rounds, and prints
the time ratios (dense / default's best, wall and CPU) and the relative differences of F_c and
W_d.  One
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
        "--repeat", type=int, default=1,
        help="interleaved rounds per mu; each point's best seconds are kept (default 1)",
    )  # fmt: skip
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
    if args.repeat < 1:
        ap.error(f"--repeat must be >= 1, got {args.repeat}")
    for mu in args.mu:
        sizes, secs, cpus = [], [], []
        best: dict[float, tuple] = {}  # xi1 -> (result, wall s, cpu s, same records every round)
        for _ in range(args.repeat):
            for xi1 in args.xi1:
                r, cpu = run(xi1, mu, dense=False)
                if xi1 not in best:
                    best[xi1] = (r, r.wall_time_s, cpu, True)
                    continue
                r0, wall, cpu0, same = best[xi1]
                same = same and (r.pull_off_force, r.dissipated_energy) == (
                    r0.pull_off_force, r0.dissipated_energy
                )  # fmt: skip
                best[xi1] = (r0, min(wall, r.wall_time_s), min(cpu0, cpu), same)
        for xi1 in args.xi1:
            r, wall, cpu, same = best[xi1]
            n = r.resolution.get("n_nodes_max", r.resolution["n_nodes"])
            line = (f"{mu:>4g} {xi1:>5g} {n:>6} {r.n_steps:>6} {wall:>8.2f} {cpu:>8.2f} "
                    f"{r.pull_off_force:>9.5f} {r.dissipated_energy:>9.5f}")  # fmt: skip
            if xi1 <= args.dense_max:
                b, b_cpu = run(xi1, mu, dense=True)
                line += (f" | {b.wall_time_s:>8.2f} {b_cpu:>8.2f} "
                         f"{b.wall_time_s / wall:>6.2f} {b_cpu / cpu:>6.2f} "
                         f"{rel(r.pull_off_force, b.pull_off_force):>9.1e} "
                         f"{rel(r.dissipated_energy, b.dissipated_energy):>9.1e}")  # fmt: skip
            else:
                line += f" | {'-':>8} {'-':>8} {'-':>6} {'-':>6} {'-':>9} {'-':>9}"
            status = r.status if same else f"{r.status}; rounds differ"
            print(f"{line}  {status}", flush=True)
            if r.converged and same:
                sizes.append(float(n))
                secs.append(wall)
                cpus.append(cpu)
        p = fit_exponent(sizes, secs) if len(sizes) > 1 else math.nan
        p_cpu = fit_exponent(sizes, cpus) if len(sizes) > 1 else math.nan
        print(f"mu = {mu:g}: seconds ~ annuli^p over xi1 = {args.xi1}: p = {p:.2f} "
              f"(cpu s: p = {p_cpu:.2f}; best of {args.repeat})", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
