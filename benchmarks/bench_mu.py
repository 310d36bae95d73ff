"""Cost and accuracy of the radial BEM from the DMT to the JKR side: mu = 0.5 ... 20.

Run: ``python benchmarks/bench_mu.py [--mu 0.5 1 2 ...] [--scene smooth A2] [--repeat 3]``.

For the smooth sphere and for seed case A2's ripple (the same ``xi1``, ``xi2`` at every mu) it runs
the full displacement-controlled cycle at automatic settings and prints the mesh size (largest
during the run, for the moving mesh), steps, refused steps (bisections), remeshes, jumps, seconds,
``F_c`` and ``W_d``, the time as a ratio to the ``mu = 1`` cycle of the same scene measured in the
same process (best of ``--repeat`` interleaved rounds, default 3; the ``mu = 1`` baseline best of
at least ``BASE_REPEAT``), and
the exponent ``p`` of a least-squares fit ``seconds ~ mu^p`` over ``mu >= 1``.  One thread per
process.
"""

from __future__ import annotations

import argparse
import math
import sys

from _common import machine

from solver.params import Scene, seed_case
from solver.run import run_point

MUS = (0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 20.0)
#: Repeats of the mu = 1 baseline (at least).
BASE_REPEAT = 9


def scenes(names: list[str], mu: float) -> dict[str, Scene]:
    a2 = seed_case("A2")
    out = {"smooth": Scene(0.0, 0.0, mu), "A2": Scene(a2.xi1, a2.xi2, mu)}
    return {k: out[k] for k in names}


def fit_exponent(mus: list[float], secs: list[float]) -> float:
    """Least-squares slope of log(seconds) against log(mu)."""
    x = [math.log(m) for m in mus]
    y = [math.log(s) for s in secs]
    xm, ym = sum(x) / len(x), sum(y) / len(y)
    sxx = sum((a - xm) ** 2 for a in x)
    return sum((a - xm) * (b - ym) for a, b in zip(x, y, strict=True)) / sxx if sxx else math.nan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mu", nargs="*", type=float, default=list(MUS))
    ap.add_argument("--scene", nargs="*", default=["smooth", "A2"], choices=["smooth", "A2"])
    ap.add_argument(
        "--repeat", type=int, default=3, help="best of this many runs per point (interleaved)"
    )
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    mus = sorted(set(args.mu) | {1.0})
    run_point(Scene(0.0, 0.0, 1.0))  # compile the kernels outside the timings
    # Rounds: each runs every (scene, mu) once, so a slow spell of this shared machine falls on
    # all of them alike; each point keeps its best.  The mu = 1 baseline takes ~50-80 ms, where
    # the noise is largest (best of 3 ranged over 0.043-0.057 s between runs): it runs
    # ceil(BASE_REPEAT / repeat) times a round, at least BASE_REPEAT in all.
    repeat = max(1, args.repeat)
    base_per_round = math.ceil(max(repeat, BASE_REPEAT) / repeat)
    best: dict = {}
    for _ in range(repeat):
        for name in args.scene:
            for mu in mus:
                for _ in range(base_per_round if mu == 1.0 else 1):
                    r = run_point(scenes([name], mu)[name])
                    if (name, mu) not in best or r.wall_time_s < best[name, mu].wall_time_s:
                        best[name, mu] = r
    for name in args.scene:
        print(f"\n{name}")
        print(f"{'mu':>5} {'mesh':>6} {'steps':>6} {'refused':>8} {'remesh':>7} {'jumps':>6} "
              f"{'seconds':>8} {'x mu=1':>7} {'F_c':>9} {'W_d':>9}  status")  # fmt: skip
        rows = [(mu, best[name, mu]) for mu in mus]
        t1 = next(r.wall_time_s for mu, r in rows if mu == 1.0)
        for mu, r in rows:
            res = r.resolution
            mesh = res.get("n_nodes_max", res["n_nodes"])
            print(f"{mu:>5g} {mesh:>6} {r.n_steps:>6} {res['n_bisections']:>8} "
                  f"{res.get('n_remesh', 0):>7} {r.n_jumps:>6} {r.wall_time_s:>8.3f} "
                  f"{r.wall_time_s / t1:>7.1f} {r.pull_off_force:>9.5f} "
                  f"{r.dissipated_energy:>9.5f}  {r.status}", flush=True)  # fmt: skip
        fit = [(mu, r.wall_time_s) for mu, r in rows if mu >= 1.0]
        p = fit_exponent([m for m, _ in fit], [s for _, s in fit])
        print(f"cost ~ mu^p over mu >= 1: p = {p:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
