"""The ring events behind the surrogate's worst F_c errors (issue 25): the solver's F_c along lines
through the held-out scenes the physics-informed surrogate misses most.

Units contract: inputs xi1, xi2, mu dimensionless (Guduru units); F_c in 3 pi R w; slopes are
``d ln F_c / d ln x`` (dimensionless) along the line's own input ``x``; precisions are in ``ln x``.

A ring event is where the branch that the contact holds at ``delta_max``, or the one it leaves
at pull-off, changes with the scene: a ring's trough closes or stays open, the pull-off moves
from one ring to the next.  There ``F_c`` has a kink, a cusp or a ramp a few per cent wide.  A
surrogate interpolating 75-150 runs can only be as right there as it knows the event's
position: with a ramp of slope ``k`` (in ``ln F_c`` per ``ln x``), an event placed ``delta``
off in ``ln x`` costs an error of about ``k delta`` on the scenes between.  So a worst error of
``tol`` needs the event placed within ``tol / k``; the zero-range prior (Guduru's cycle) places
it, at finite range, where this bench shows.

For each line: the solver's F_c at the line's steps (default settings), the steepest slope
between neighbours, the precision ``tol / slope`` a worst error of ``tol`` (3%, issue 25's goal)
would need, the same steepest interval re-solved at twice the resolution (``--refine 2``: the
ramp is the solver's, not its mesh's), and along lines in xi1 the minimum of the solver's s
against that of Guduru's at ``g xi2`` (the cusp's position).

Run::

    python benchmarks/bench_events.py [--workers 2] [--json]

Measured figures (with their commands and machines): docs/benchmarks.md, "Ring events".
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
from _common import machine  # sets OMP/OpenBLAS/MKL/numba threads to 1 unless set

#: issue 25's worst F_c error (the goal the precision is quoted for)
TOL = 0.03

#: The lines: a held-out scene of bench_prior.py's (the scene each line goes through, where the
#: default fit missed most), the input varied and its values; the others stay at the scene's.
#: ``q`` steps vary xi2 at fixed xi1 and mu through ``q = mu / (xi1 xi2)`` (the flattening
#: edge's variable, docs/surrogate.md).
LINES = (
    {"name": "jkr: flattening edge, mu 2.2", "scene": (20.0, 0.275, 2.2), "vary": "q",
     "values": (0.30, 0.35, 0.38, 0.39, 0.40, 0.41, 0.42, 0.44, 0.48, 0.55)},
    {"name": "jkr: flattening edge, mu 3", "scene": (25.0, 0.30, 3.0), "vary": "q",
     "values": (0.36, 0.38, 0.39, 0.395, 0.40, 0.405, 0.41, 0.42, 0.44, 0.46, 0.50, 0.55)},
    {"name": "jkr: a ring's ramp, mu 4", "scene": (28.0, 0.357, 4.0), "vary": "q",
     "values": (0.36, 0.362, 0.364, 0.366, 0.368, 0.370, 0.372, 0.374, 0.378, 0.39, 0.40, 0.42,
                0.44, 0.48)},
    {"name": "jkr: held-out (9.14, 0.2875, 2.25)", "scene": (9.14, 0.2875, 2.25), "vary": "xi2",
     "values": (0.20, 0.22, 0.24, 0.25, 0.26, 0.275, 0.2875, 0.30, 0.32, 0.36)},
    {"name": "seed: held-out (10.39, 0.1133, 0.82)", "scene": (10.3947, 0.1133, 0.8198),
     "vary": "xi1", "values": tuple(np.round(np.arange(9.0, 12.51, 0.25), 2)),
     "guduru_g": (0.3, 0.6)},
)  # fmt: skip


def line_points(line: dict) -> np.ndarray:
    """The (xi1, xi2, mu) rows of one line.

    Examples
    --------
    >>> line_points({"scene": (20.0, 0.3, 2.0), "vary": "q", "values": (0.5,)}).tolist()
    [[20.0, 0.2, 2.0]]
    """
    xi1, xi2, mu = line["scene"]
    rows = []
    for v in line["values"]:
        v = float(v)
        if line["vary"] == "q":
            rows.append((xi1, mu / (v * xi1), mu))
        else:
            rows.append(
                {"xi1": (v, xi2, mu), "xi2": (xi1, v, mu), "mu": (xi1, xi2, v)}[line["vary"]]
            )
    return np.array(rows, dtype=float)


def steepest(x: np.ndarray, f: np.ndarray) -> tuple[float, int]:
    """The steepest slope ``|d ln f / d ln x|`` between neighbours, and the interval's index.

    Examples
    --------
    >>> x = np.array([1.0, 2.0, 4.0]); f = np.array([1.0, 1.0, 8.0])  # f ~ x^3 on [2, 4]
    >>> k, i = steepest(x, f); round(k, 12), i
    (3.0, 1)
    """
    k = np.abs(np.diff(np.log(f)) / np.diff(np.log(x)))
    i = int(np.argmax(k))
    return float(k[i]), i


def local_min(x: np.ndarray, s: np.ndarray) -> float:
    """Where ``s`` has its least value along ``x`` (a cusp's position: on the line's steps).

    Examples
    --------
    >>> local_min(np.array([1.0, 2.0, 3.0]), np.array([0.2, -0.1, 0.3]))
    2.0
    """
    return float(x[int(np.argmin(s))])


def _solve(rows: np.ndarray, refine: float, workers: int) -> np.ndarray:
    from concurrent.futures import ProcessPoolExecutor

    args = [({"xi1": float(a), "xi2": float(b), "mu": float(m), "delta_max": 1.0},
             {"refine": refine}) for a, b, m in rows]  # fmt: skip
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            res = list(ex.map(_one, args))
    else:
        res = [_one(a) for a in args]
    return np.array(res)


def _one(arg) -> float:
    from solver.run import run_point

    r = run_point(*arg)
    if not r.converged:
        raise RuntimeError(f"not converged at {arg[0]}: {r.code} {r.message}")
    return float(r.pull_off_force)


def measure(lines=LINES, workers: int = 1) -> list[dict]:
    """Solve each line (and its steepest interval at twice the resolution) and score it."""
    from solver.reference import analytic_cycle

    out = []
    for line in lines:
        t0 = time.perf_counter()
        rows = line_points(line)
        fc = _solve(rows, 1.0, workers)
        col = {"xi1": 0, "xi2": 1, "mu": 2, "q": 1}[line["vary"]]
        x = np.array(line["values"], dtype=float) if line["vary"] == "q" else rows[:, col]
        k, i = steepest(x, fc)
        fine = _solve(rows[i : i + 2], 2.0, workers)
        k2 = abs(math.log(fine[1] / fine[0]) / math.log(x[i + 1] / x[i]))
        rec = {
            "name": line["name"],
            "scene": list(line["scene"]),
            "vary": line["vary"],
            "x": x.tolist(),
            "fc": fc.tolist(),
            "slope": k,
            "at": [float(x[i]), float(x[i + 1])],
            "fc_at": [float(fc[i]), float(fc[i + 1])],
            "fc_at_refine2": fine.tolist(),
            "slope_refine2": k2,
            "precision_ln": TOL / k,
            "time_s": time.perf_counter() - t0,
        }
        if line.get("guduru_g"):
            smooth = _solve(np.array([[rows[0, 0], 0.0, rows[0, 2]]]), 1.0, 1)[0]
            s = np.log(fc / smooth)
            g0 = analytic_cycle(5.0, 0.0, 1.0).pull_off_force
            rec["s_min_at"] = local_min(x, s)
            rec["guduru_min_at"] = {}
            for g in line["guduru_g"]:
                sg = [math.log(analytic_cycle(float(a), g * float(b), 1.0).pull_off_force / g0)
                      for a, b, _m in rows]  # fmt: skip
                rec["guduru_min_at"][str(g)] = local_min(x, np.array(sg))
        out.append(rec)
        print(f"{line['name']}: {rec['time_s']:.0f} s", file=sys.stderr)
    return out


def format_table(res: list[dict]) -> str:
    lines = []
    for r in res:
        lines.append(f"{r['name']} (scene {tuple(r['scene'])}, along {r['vary']}):")
        lines.append(
            "  " + "  ".join(f"{x:g}:{f:.4f}" for x, f in zip(r["x"], r["fc"], strict=True))
        )
        lines.append(
            f"  steepest d ln F_c / d ln {r['vary']} = {r['slope']:.2f} on [{r['at'][0]:g}, "
            f"{r['at'][1]:g}] (F_c {r['fc_at'][0]:.4f} -> {r['fc_at'][1]:.4f}; at refine 2 "
            f"{r['fc_at_refine2'][0]:.4f} -> {r['fc_at_refine2'][1]:.4f}, slope "
            f"{r['slope_refine2']:.2f}); a {TOL:.0%} worst error needs the event within "
            f"{r['precision_ln']:.4f} in ln {r['vary']} ({r['precision_ln']:.2%})"
        )
        if "s_min_at" in r:
            g = ", ".join(f"{v:g} at g = {k}" for k, v in r["guduru_min_at"].items())
            lines.append(f"  the solver's s is least at {r['vary']} = {r['s_min_at']:g}; "
                         f"Guduru's at {g}")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="solver processes")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res = measure(workers=args.workers)
    if args.json:
        print(json.dumps({"lines": res, "tol": TOL, "machine": machine()}, indent=1))
    else:
        print(format_table(res))
        print(f"machine: {machine()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
