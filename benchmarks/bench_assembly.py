"""The compliance's assembly on a radial mesh: the compiled loops against the vectorized form.

    python benchmarks/bench_assembly.py [--annuli 189 1500] [--repeat 20]

For each mesh size (a graded mesh: element sizes growing linearly from 0.01 to 0.05 sqrt(R eps))
it times :func:`solver.substrate.axisym._compliance_full` (the compiled loops every mesh uses,
best of ``--repeat``) and the vectorized form of the class docstring from
:func:`solver.substrate.axisym.disc_integral` (scipy.special's ufuncs), checks that both give the
same matrix to the bit, and prints milliseconds and their ratio.  One thread.  To compare two
trees, run it in each (``PYTHONPATH=<tree>``), interleaved.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from _common import machine

from solver.substrate.axisym import _compliance_full, disc_integral


def mesh(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges, midpoints and areas of ``n`` annuli whose sizes grow from 0.01 to 0.05."""
    edges = np.concatenate([[0.0], np.cumsum(np.linspace(0.01, 0.05, n))])
    rho = 0.5 * (edges[1:] + edges[:-1])
    return edges, rho, math.pi * (edges[1:] ** 2 - edges[:-1] ** 2)


def vectorized(rho, edges, area, coef) -> np.ndarray:
    g = disc_integral(rho[:, None], edges[None, :])
    c = coef * (g[:, 1:] - g[:, :-1]) / area[None, :]
    return 0.5 * (c + c.T)


def best_of(f, args: tuple, repeat: int) -> tuple[float, np.ndarray]:
    """Best wall time of ``f(*args)`` over ``repeat`` calls, and its result."""
    best, out = math.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f(*args)
        best = min(best, time.perf_counter() - t)
    return best, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--annuli", nargs="*", type=int, default=[189, 1500])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    print(f"{'annuli':>7} {'compiled ms':>12} {'vectorized ms':>14} {'ratio':>6}  bitwise")
    for n in args.annuli:
        edges, rho, area = mesh(n)
        operands = (rho, edges, area, 1.0)
        _compliance_full(*operands)  # (compiled, or loaded from the cache, outside the timing)
        t_c, cf = best_of(_compliance_full, operands, args.repeat)
        t_v, cv = best_of(vectorized, operands, max(1, args.repeat // 4))
        same = bool(np.array_equal(cf, cv))
        print(f"{n:>7} {1e3 * t_c:>12.3f} {1e3 * t_v:>14.3f} {t_c / t_v:>6.2f}  {same}")
        if not same:
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
