"""Speed of the 2D FFT BEM: one operator application against bare FFTs, and a full cycle against the
axisymmetric solver on seed case A2 at equal pull-off error.

Run: ``python benchmarks/bench_2d.py [--repeat 3] [--sizes 64 128 256] [--target 0.005]
[--no-cycle] [--no-operator] [--straight-mu 1 2 3] [--check-mu 1] [--solves]
[--cells 24.66:0.05:1 24.66:0.4:1.5]``.

Part 0 (issue 26): straight ripples (xi1 3.27, xi2 0.2) at each ``--straight-mu``: the 2D cycle
on the automatic grid (the mirror-symmetric quarter of an even grid: the scene is centred)
against the radial cycle of the same (xi1, xi2, mu), interleaved in this process; its grid,
steps, operator applications ("FFTs") and CG iterations, and F_c against the grid refined 2x and
a domain 1.5x larger (grids of the same parity).

``--cells XI1:XI2:MU ...``: short straight ripples on the automatic grid, whose cells are
rectangles (fine across the crests, the cohesive zone's size along them: ``solver/grid2d.py``),
against square cells of the same side across the crests on the same domain (``grid_h``), and
where asked (``--cells-check``) against the automatic grid refined 2x: time, cells, F_c and W_d.

``--solves``: the contact preconditioner's solve on 500-1450 cells, a Cholesky factor's against
its explicit inverse's, and the uses after which inverting it pays back (``INVERT_AFTER``).

Part 1: for each grid ``n`` the time of ``FreeFFTOperator.apply`` (copy into the padded buffer,
``rfft2``, multiply by the kernel's transform, ``irfft2``, crop) against a bare
``scipy.fft.rfft2`` + ``irfft2`` of the same padded grid, in the same process (goal: within 3x).

Part 2: F_c of A2 from the axisymmetric solver refined 4x is the reference; the radial solver at
``refine`` 0.25 .. 1 and the 2D solver at ``grid_h`` 0.36 .. 0.12 are timed; for the error
``--target`` the cheapest run of each that reaches it is picked and the time ratio quoted.
Threads (BLAS, numba, scipy.fft workers) pinned to 1.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import scipy.fft as sfft
from _common import machine

from solver.params import Scene, seed_case
from solver.run import run_point
from solver.settings import Settings
from solver.substrate.fft2d import FreeFFTOperator
from solver.surface import Scene2D


def best(fn, repeat: int, inner: int) -> float:
    """Best of ``repeat`` means over ``inner`` calls, seconds per call."""
    out = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        out = min(out, (time.perf_counter() - t0) / inner)
    return out


def bench_operator(sizes, repeat: int) -> None:
    print(f"{'n':>5} {'pad':>5} {'apply ms':>9} {'bare fft ms':>12} {'ratio':>6}")
    for n in sizes:
        op = FreeFFTOperator(n, 0.1, 1.0, workers=1)
        q = np.random.default_rng(0).standard_normal(n * n)
        padded = np.zeros((op.pad, op.pad))
        padded[:n, :n] = q.reshape(n, n)
        khat = op.kernel_hat
        shape = padded.shape

        def bare(padded=padded, khat=khat, shape=shape):
            sfft.irfft2(sfft.rfft2(padded, workers=1) * khat, s=shape, workers=1)

        inner = max(3, int(2e6 / (n * n)))
        t_op = best(lambda op=op, q=q: op.apply(q), repeat, inner)
        t_bare = best(bare, repeat, inner)
        print(f"{n:>5} {op.pad:>5} {t_op * 1e3:>9.3f} {t_bare * 1e3:>12.3f} {t_op / t_bare:>6.2f}")


def timed(scene, settings, repeat: int):
    bt, br = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = run_point(scene, settings)
        dt = time.perf_counter() - t0
        if dt < bt:
            bt, br = dt, r
    return bt, br


def bench_cycle(target: float, repeat: int) -> None:
    scene = seed_case("A2")
    ref = run_point(scene, Settings(refine=4.0)).pull_off_force
    print(f"A2 reference F_c = {ref:.5f} (axisymmetric, refine 4)")
    print(f"{'model':<7} {'setting':<14} {'N':>7} {'seconds':>8} {'F_c':>8} {'error':>8}")
    rows = {"axisym": [], "2d": []}
    for refine in (0.25, 0.5, 1.0):
        dt, r = timed(scene, Settings(refine=refine), repeat)
        rows["axisym"].append((dt, abs(r.pull_off_force / ref - 1.0)))
        print(f"{'axisym':<7} {'refine ' + str(refine):<14} {r.resolution['n_nodes']:>7} "
              f"{dt:>8.2f} {r.pull_off_force:>8.5f} {rows['axisym'][-1][1]:>8.2e}")  # fmt: skip
    for h in (0.36, 0.24, 0.16, 0.12):
        dt, r = timed(scene, Settings(model="2d", grid_h=h), 1)
        rows["2d"].append((dt, abs(r.pull_off_force / ref - 1.0)))
        print(f"{'2d':<7} {'grid_h ' + str(h):<14} {r.resolution['n_nodes']:>7} {dt:>8.2f} "
              f"{r.pull_off_force:>8.5f} {rows['2d'][-1][1]:>8.2e}", flush=True)  # fmt: skip
    pick = {}
    for model, rr in rows.items():
        ok = [dt for dt, err in rr if err <= target]
        pick[model] = min(ok) if ok else None
    if pick["axisym"] and pick["2d"]:
        print(
            f"at F_c error <= {target:.2%}: axisym {pick['axisym']:.2f} s, 2d {pick['2d']:.2f} s, "
            f"ratio 2d/axisym = {pick['2d'] / pick['axisym']:.0f}x"
        )
    else:
        print(f"a model does not reach F_c error {target:.2%} on these grids: {pick}")


def _same_parity_at_least(x: float, like: int) -> int:
    """The smallest cell count >= x with the parity of ``like`` (the mirror path's grids are even)."""
    n = math.ceil(x)
    return n if n % 2 == like % 2 else n + 1


def _pct(x: float) -> str:
    """A signed percentage, or a dash for a row that was not checked."""
    return "-" if math.isnan(x) else f"{x:+.2%}"


def bench_straight(mus, repeat: int, check=(1.0,)) -> None:
    """Straight ripples (xi1 3.27, xi2 0.2) on the automatic 2D grid against the radial cycle of
    the same (xi1, xi2, mu) in this process, with F_c against the grid refined 2x and a 1.5x
    larger domain (issue 26's goal: <= 15x at mu = 1, F_c within 0.5%)."""
    print(
        f"{'mu':>4} {'grid':>9} {'h':>6} {'steps':>5} {'FFTs':>6} {'CG':>6} {'factors':>7} "
        f"{'radial s':>8} "
        f"{'2d s':>7} {'ratio':>6} {'F_c':>8} {'err 2h':>8} {'err 1.5L':>8}"
    )
    for mu in mus:
        scene = Scene(3.27, 0.2, mu)
        s2 = Scene2D.waviness(scene)
        run_point(scene, Settings())  # warm the radial path's numba kernels
        t_rad, t_2d = np.inf, np.inf
        for _ in range(repeat):  # interleaved: both see the same machine load
            t_rad = min(t_rad, timed(scene, Settings(), 3)[0])
            dt, r = timed(s2, Settings(), 1)
            t_2d = min(t_2d, dt)
        res = r.resolution
        err_h = err_l = math.nan
        if mu in check:  # the references cost 4-10x the run (refined 2x: 4x the cells)
            fine = run_point(s2, Settings(refine=2.0))
            big = run_point(
                s2,
                Settings(
                    grid_h=res["grid_h"],
                    grid_n=_same_parity_at_least(1.5 * res["grid_n"], res["grid_n"]),
                ),
            )
            err_h = r.pull_off_force / fine.pull_off_force - 1.0
            err_l = r.pull_off_force / big.pull_off_force - 1.0
        grid = (
            f"{res['grid_n']}^2"
            if res["grid_ny"] == res["grid_n"]
            else (f"{res['grid_n']}x{res['grid_ny']}")
        )
        print(
            f"{mu:>4g} {grid:>9} {res['grid_h']:>6.3f} {r.n_steps:>5} {res['n_fft']:>6} "
            f"{res['n_cg']:>6} {res['n_precond']:>7} {t_rad:>8.3f} {t_2d:>7.2f} "
            f"{t_2d / t_rad:>5.1f}x "
            f"{r.pull_off_force:>8.5f} {_pct(err_h):>8} {_pct(err_l):>8}",
            flush=True,
        )


def bench_cells(points, repeat: int, check: bool) -> None:
    """Rectangular cells on short straight ripples against square cells of the same side across
    the crests, on the same domain, interleaved; F_c of the rectangles against the squares (and
    against the grid refined 2x with ``check``), both W_d (a loop near zero: no percentage)."""
    print(
        f"{'xi1':>6} {'xi2':>5} {'mu':>4} {'rect grid':>10} {'square':>8} {'rect s':>7} "
        f"{'square s':>8} {'speed-up':>8} {'F_c':>8} {'dF_c sq':>8} {'dF_c 2h':>8} "
        f"{'W_d rect':>9} {'W_d sq':>9}"
    )
    for xi1, xi2, mu in points:
        s2 = Scene2D.waviness(Scene(xi1, xi2, mu))
        r = run_point(s2, Settings())  # (also warms the numba kernels)
        res = r.resolution
        square = Settings(grid_h=res["grid_h"], grid_n=res["grid_n"])
        t_r, t_s = np.inf, np.inf
        for _ in range(repeat):  # interleaved: both see the same machine load
            dt, r = timed(s2, Settings(), 1)
            t_r = min(t_r, dt)
            dt, sq = timed(s2, square, 1)
            t_s = min(t_s, dt)
        err_h = math.nan
        if check:
            err_h = r.pull_off_force / run_point(s2, Settings(refine=2.0)).pull_off_force - 1.0
        print(
            f"{xi1:>6g} {xi2:>5g} {mu:>4g} {res['grid_n']:>4}x{res['grid_ny']:<5} "
            f"{res['grid_n']:>6}^2 {t_r:>7.2f} {t_s:>8.2f} {t_s / t_r:>7.1f}x "
            f"{r.pull_off_force:>8.5f} {_pct(r.pull_off_force / sq.pull_off_force - 1.0):>8} "
            f"{_pct(err_h):>8} {r.dissipated_energy:>9.2e} {sq.dissipated_energy:>9.2e}",
            flush=True,
        )


def bench_solves(repeat: int, sizes=(500, 1000, 1450)) -> None:
    """The contact preconditioner's ``(W_c^-1 + C_cc)^-1 y`` on ``k`` cells (System2D's
    ``_CellSprings``): a Cholesky solve (``dpotrs``, two triangular solves) against a symmetric
    product with the explicit inverse (``dsymv``), and what the inverse costs (``dpotri``, in
    factorizations ``dpotrf``): the uses after which inverting pays back."""
    from scipy.linalg.blas import dsymv
    from scipy.linalg.lapack import dpotrf, dpotri, dpotrs

    print(
        f"{'k':>5} {'potrf ms':>9} {'potri ms':>9} {'potrs ms':>9} {'symv ms':>8} {'uses to pay':>11}"
    )
    rng = np.random.default_rng(0)
    for k in sizes:
        a = rng.standard_normal((k, k))
        a = a @ a.T / k + np.eye(k)
        y = rng.standard_normal(k)
        fac = dpotrf(a, lower=1)[0]
        inv = dpotri(fac, lower=1)[0]
        t_f = best(lambda a=a: dpotrf(a, lower=1), repeat, 3)
        t_i = best(lambda f=fac: dpotri(f, lower=1), repeat, 3)
        t_s = best(lambda f=fac, y=y: dpotrs(f, y, lower=1), repeat, 30)
        t_v = best(lambda i=inv, y=y: dsymv(1.0, i, y, lower=1), repeat, 30)
        print(
            f"{k:>5} {1e3 * t_f:>9.1f} {1e3 * t_i:>9.1f} {1e3 * t_s:>9.3f} {1e3 * t_v:>8.3f} "
            f"{t_i / (t_s - t_v):>11.0f}"
        )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="*", default=[64, 128, 256])
    ap.add_argument("--target", type=float, default=0.005, help="F_c error to compare at")
    ap.add_argument("--no-cycle", action="store_true")
    ap.add_argument("--no-operator", action="store_true")
    ap.add_argument(
        "--straight-mu", type=float, nargs="*", default=[1.0],
        help="mu of the straight-ripple rows (none: skip them)",
    )  # fmt: skip
    ap.add_argument(
        "--check-mu", type=float, nargs="*", default=[1.0],
        help="rows whose F_c is checked against 2x finer and 1.5x larger grids",
    )  # fmt: skip
    ap.add_argument(
        "--solves", action="store_true",
        help="also the contact preconditioner's solve: Cholesky against the explicit inverse",
    )  # fmt: skip
    ap.add_argument(
        "--cells", nargs="*", default=[], metavar="XI1:XI2:MU",
        help="short straight ripples: rectangular cells against square ones",
    )  # fmt: skip
    ap.add_argument("--cells-check", action="store_true", help="--cells rows against 2x finer")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}; BLAS/numba/FFT threads pinned to 1")
    if not args.no_operator:
        bench_operator(args.sizes, args.repeat)
    if args.straight_mu:
        bench_straight(args.straight_mu, args.repeat, tuple(args.check_mu))
    if args.cells:
        points = [tuple(float(v) for v in c.split(":")) for c in args.cells]
        bench_cells(points, args.repeat, args.cells_check)
    if args.solves:
        bench_solves(args.repeat)
    if not args.no_cycle:
        bench_cycle(args.target, args.repeat)


if __name__ == "__main__":
    main()
