"""Benchmark of the physics-informed surrogate (issue 17) against today's plain GP, on the real solver.

Units contract: inputs xi1, xi2, mu dimensionless (Guduru units); F_c in 3 pi R w; W_d in
3 pi w c_r^2; s = ln(F_c / F_c,smooth(mu)) dimensionless; errors are fractions.

Designs (what a new user writes; delta_max = 1, default solver settings):

* ``grid``: 5 x 5 x 3, xi1 in [2, 12] log, xi2 in [-0.3, 0.3], mu in [0.8, 2] (75 runs, the
  smooth-sphere table at the grid's 3 mu values);
* ``sobol``: 75 scrambled Sobol points (seed 7) over the same box (xi1 log), the smooth table at
  10 log-spaced mu values as ``ripple sweep`` builds it;
* ``refine`` (``--refine PATH``): ``ripple refine``'s design at equal runs, the grid's 3 x 3 x 3
  subgrid (27 of its runs) and 6 batches of 8 points chosen on the physics-informed model by
  :func:`study.surrogate.active.select_batch` (:func:`refine_data`; its runs cached in PATH).

Held out: ``--n-test`` scenes (default 48) drawn uniformly (seed 2026; xi1 log-uniform) over the
same box, solved independently with the smooth sphere at each scene's own mu (the solver's
smooth reference for the regime).  None lies on the grid.

Both surrogates are fitted by ``study.surrogate.fit_arrays`` with the same data and options; the
physics-informed one with ``prior="guduru"`` (``docs/surrogate-format.md``, "Prior").  Scored:
F_c relative error (median, worst), the regime (sign of s against the solver's smooth reference),
W_d error relative to max(W_d, 0.005) (median) and the worst absolute W_d error, and for ln F_c,
asinh W_d and s the 95% coverage and the worst |z| (error over predictive std, in the GP's
transformed space).  The solver runs are cached in ``--cache`` (an .npz), so a re-run only refits.

Run::

    python benchmarks/bench_prior.py [--box seed|jkr|demo] [--n-test 128] [--cache PATH.npz]
                                     [--refine PATH.npz] [--folds 5] [--workers 2] [--json]
                                     [--n-runs N] [--kappas K [K ...]] [--depths] [--edge]
    python benchmarks/bench_prior.py --compact RUN.json[:DESIGNS] [...]

``--box``: the seed's corner (the designs above), the ``jkr`` preset's box (issue 25) or the
demo study's (its 252-run grid and a Sobol design of as many; no refine design);
``--n-runs``: the Sobol and refine designs' size (default the box's, its grid's; the jkr goal
allows 150); ``--kappas``: the prior's depth shifts offered to the fit
(``study.surrogate.prior_fit.DEPTH_KAPPAS``; ``--kappas 0`` turns the shift off, one value above
0 fixes it); ``--depths``: the solver's s against Guduru's at ``delta_max + kappa / mu``
(:func:`depth_errors`), then stop; ``--edge``: where the troughs stop closing, by band of mu
(:func:`edge_factors`), then stop; ``--compact``: the side-by-side table of
docs/benchmarks.md from earlier ``--json`` outputs, then stop.

Measured figures (with their commands and machines): docs/benchmarks.md,
"The physics-informed surrogate".
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from _common import machine  # sets OMP/OpenBLAS/MKL/numba threads to 1 unless set

from study.surrogate.validation import WD_FLOOR  # W_d errors against max(W_d, WD_FLOOR)

#: The boxes a benchmark can be run on (``--box``): the seed's corner (issue 17) and the JKR side
#: (issue 25, the ``jkr`` preset's box).  Each: its bounds, which inputs are log-spaced (designs
#: and held-out scenes alike), the grid (the preset's for ``jkr``), the Sobol size (equal runs),
#: and the refine design's starting subgrid (indices into the grid's axes).
BOXES = {
    "seed": {
        "bounds": {"xi1": (2.0, 12.0), "xi2": (-0.3, 0.3), "mu": (0.8, 2.0)},
        "log": ("xi1",),
        "grid": {"xi1": 5, "xi2": 5, "mu": 3},
        "n_runs": 75,
        "subgrid": {"xi1": [0, 2, 4], "xi2": [0, 2, 4], "mu": [0, 1, 2]},
    },
    "demo": {
        # the demo study's box and grid (study/presets/demo.toml: 12 x 7 x 3, 252 runs); no
        # refine design here (26 refits of 50-250 runs: too long for a bench)
        "bounds": {"xi1": (3.0, 50.0), "xi2": (0.0, 0.4), "mu": (1.0, 2.0)},
        "log": ("xi1", "mu"),
        "grid": {"xi1": 12, "xi2": [0.0, 0.025, 0.05, 0.1, 0.2, 0.3, 0.4], "mu": [1.0, 1.5, 2.0]},
        "n_runs": 252,
        "subgrid": {"xi1": [0, 4, 8, 11], "xi2": [0, 2, 4, 6], "mu": [0, 1, 2]},
    },
    "jkr": {
        "bounds": {"xi1": (3.0, 28.5), "xi2": (0.0, 0.4), "mu": (2.0, 20.0)},
        "log": ("xi1", "mu"),
        # the jkr preset's grid (study/presets/jkr.toml): xi1 log 5, xi2 and mu as listed
        "grid": {"xi1": 5, "xi2": [0.0, 0.05, 0.1, 0.2, 0.4], "mu": [2.0, 4.5, 10.0, 20.0]},
        "n_runs": 100,
        "subgrid": {"xi1": [0, 2, 4], "xi2": [0, 2, 4], "mu": [0, 1, 2, 3]},
    },
}
DELTA_MAX = 1.0
#: A held-out run is in full contact at delta_max where its contact fraction there (``cf_max``)
#: is at least this (the score splits F_c errors by it: the JKR box's worst errors are all on
#: the partial-contact branch, issue 25's diagnostic).
FULL_CF = 0.9
#: issue 17's goals (seed corner) and issue 25's (both boxes, the default fit); coverage is a band
GOALS = {
    "fc_median": 0.005,
    "fc_worst": 0.03,
    "regime": 0.98,
    "wd_median": 0.08,
    "z_worst": 4.0,
    "cover_lo": 0.90,
    "cover_hi": 0.98,
}


def _axis(box: dict, name: str, grid: bool) -> dict | list:
    lo, hi = box["bounds"][name]
    g = box["grid"][name]
    if grid and isinstance(g, list):
        return g
    ax: dict = {"min": lo, "max": hi}
    if grid:
        ax["num"] = g
    if name in box["log"]:
        ax["scale"] = "log"
    return ax


def grid_spec(box: str = "seed") -> dict:
    b = BOXES[box]
    return {
        "axes": {n: _axis(b, n, True) for n in ("xi1", "xi2", "mu")},
        "run": {"delta_max": DELTA_MAX},
    }


def sobol_spec(box: str = "seed", seed: int = 7) -> dict:
    b = BOXES[box]
    return {
        "axes": {n: _axis(b, n, False) for n in ("xi1", "xi2", "mu")},
        "sample": {"method": "sobol", "n": b["n_runs"], "seed": seed},
        "run": {"delta_max": DELTA_MAX},
    }


def test_points(n: int, seed: int = 2026, box: str = "seed") -> np.ndarray:
    """``n`` held-out scenes, uniform over the box (log-uniform in its log-spaced inputs)."""
    b = BOXES[box]
    rng = np.random.default_rng(seed)
    cols = []
    for name in ("xi1", "xi2", "mu"):
        lo, hi = b["bounds"][name]
        if name in b["log"]:
            cols.append(np.exp(rng.uniform(np.log(lo), np.log(hi), n)))
        else:
            cols.append(rng.uniform(lo, hi, n))
    return np.column_stack(cols)


def _solve_one(args: tuple) -> dict:
    from solver.settings import Settings
    from study.workers import solve_point

    i, a, b, m, kind = args
    return solve_point(i, a, b, m, DELTA_MAX, Settings().to_dict(), "bench_prior", kind=kind)


def solve(points: np.ndarray, smooth_mu: np.ndarray, workers: int = 1) -> dict:
    """Solver runs (default settings; ``workers`` processes, one thread each): F_c, W_d and status
    per point, and the smooth sphere's F_c at each ``smooth_mu``."""
    tasks = [(i, float(a), float(b), float(m), "point") for i, (a, b, m) in enumerate(points)]
    tasks += [(i, 0.0, 0.0, float(m), "smooth") for i, m in enumerate(smooth_mu)]
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers) as ex:  # children inherit the pinned environment
            recs = list(ex.map(_solve_one, tasks, chunksize=1))
    else:
        recs = [_solve_one(t) for t in tasks]
    pts, sm = recs[: len(points)], recs[len(points) :]
    ok = [r["status"] == "done" and bool(r.get("converged")) for r in pts]
    return {
        "X": np.asarray(points, dtype=float),
        "fc": np.array(
            [r["pull_off_force"] if g else np.nan for r, g in zip(pts, ok, strict=True)]
        ),
        "wd": np.array(
            [r["dissipated_energy"] if g else np.nan for r, g in zip(pts, ok, strict=True)]
        ),
        "ok": np.asarray(ok, dtype=bool),
        "smooth_mu": np.asarray(smooth_mu, dtype=float),
        "smooth_fc": np.array(
            [r["pull_off_force"] if r["status"] == "done" else np.nan for r in sm]
        ),
        "time_s": np.array([float(r.get("wall_time_s", np.nan)) for r in pts]),
        # the contact fraction at delta_max (nan where the run failed): which branch it is on
        "cf_max": np.array(
            [
                r["curves"]["approach"]["contact_fraction"][-1] if g else np.nan
                for r, g in zip(pts, ok, strict=True)
            ]
        ),
    }


_KEYS = ("X", "fc", "wd", "ok", "smooth_mu", "smooth_fc", "time_s", "cf_max")


def data(cache: Path, n_test: int, box: str = "seed", workers: int = 1) -> dict[str, dict]:
    """The three solver data sets (grid, sobol, test), from ``cache`` when it has them."""
    from study.spec import SweepSpec
    from study.sweep import smooth_table_for

    if cache.exists():
        z = np.load(cache)
        out = {k: {f: z[f"{k}__{f}"] for f in _KEYS if f"{k}__{f}" in z}
               for k in ("grid", "sobol", "test")}  # fmt: skip
        if len(out["test"]["X"]) == n_test:
            return _sobol_runs(out, cache, box, workers)
    out = {}
    for name, spec in (("grid", grid_spec(box)), ("sobol", sobol_spec(box))):
        sp = SweepSpec.from_dict(spec)
        t0 = time.perf_counter()
        out[name] = solve(sp.points(), smooth_table_for(sp)[0], workers)
        print(f"{name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    Xt = test_points(n_test, box=box)
    t0 = time.perf_counter()
    out["test"] = solve(Xt, Xt[:, 2], workers)
    print(f"test: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    np.savez(cache, **{f"{k}__{f}": v for k, d in out.items() for f, v in d.items()})
    return out


def _sobol_runs(d: dict[str, dict], cache: Path, box: str, workers: int) -> dict[str, dict]:
    """The cached data with the Sobol design at the box's ``n_runs`` (``--n-runs``): a
    scrambled Sobol sequence's first points do not depend on how many are drawn, so a longer
    design solves only its new points (and a shorter one is the cached design's head)."""
    from study.spec import SweepSpec

    sob, n = d["sobol"], BOXES[box]["n_runs"]
    have = len(sob["X"])
    if have == n:
        return d
    P = SweepSpec.from_dict(sobol_spec(box)).points()
    m = min(have, n)
    if not np.allclose(P[:m], sob["X"][:m]):
        raise ValueError(f"{cache}: its Sobol design is not this box's (first {m} points differ)")
    cur = {k: (v if k in ("smooth_mu", "smooth_fc") else v[:m]) for k, v in sob.items()}
    if n > have:
        t0 = time.perf_counter()
        r = solve(P[have:], np.zeros(0), workers)  # (the design's smooth table is cached)
        print(f"sobol: {n - have} more runs, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        cur = {k: (v if k in ("smooth_mu", "smooth_fc") else np.concatenate([v, r[k]]))
               for k, v in cur.items()}  # fmt: skip
        d = {**d, "sobol": cur}
        np.savez(cache, **{f"{k}__{f}": v for k, dd in d.items() for f, v in dd.items()})
    return {**d, "sobol": cur}


def refine_data(
    d: dict[str, dict], path: Path, box: str = "seed", batch: int = 8, workers: int = 1
) -> dict:
    """``ripple refine``'s design at equal runs: the grid's subgrid (the box's ``subgrid``
    indices, taken from the grid's own runs), then batches of ``batch`` points chosen by
    :func:`study.surrogate.active.select_batch` (straddle of s, a quarter by variance) on the
    default (physics-informed) model refitted after each batch, up to the box's ``n_runs``;
    each new point's smooth sphere solved at its mu.  Cached in ``path``."""
    from study.surrogate import fit_arrays
    from study.surrogate.active import select_batch

    b = BOXES[box]
    n_runs = b["n_runs"]
    if path.exists():
        z = np.load(path)
        return {k: z[k] for k in _KEYS if k in z}
    g = d["grid"]
    pick = [np.unique(g["X"][:, j])[b["subgrid"][n]] for j, n in enumerate(("xi1", "xi2", "mu"))]
    rows = np.all([np.isin(g["X"][:, j], pick[j]) for j in range(3)], axis=0)
    cur = {k: g[k][rows] for k in ("X", "fc", "wd", "ok", "time_s", "cf_max") if k in g}
    cur["smooth_mu"], cur["smooth_fc"] = g["smooth_mu"], g["smooth_fc"]
    n0 = len(cur["X"])
    while len(cur["X"]) < n_runs:
        ok = cur["ok"]
        smooth = {"mu": cur["smooth_mu"], "pull_off_force": cur["smooth_fc"]}
        model = fit_arrays(cur["X"][ok], cur["fc"][ok], cur["wd"][ok], smooth, cv_folds=0,
                           n_restarts=3, delta_max=DELTA_MAX, prior="guduru",
                           log_inputs={k: True for k in b["log"]})  # fmt: skip
        q = min(batch, n_runs - len(cur["X"]))
        new = select_batch(model, q, bounds=b["bounds"], seed=0, start_index=len(cur["X"]) - n0)
        r = solve(new, new[:, 2], workers)
        for k in ("X", "fc", "wd", "ok", "time_s", "cf_max"):
            if k in cur:
                cur[k] = np.concatenate([cur[k], r[k]])
        cur["smooth_mu"] = np.concatenate([cur["smooth_mu"], r["smooth_mu"]])
        cur["smooth_fc"] = np.concatenate([cur["smooth_fc"], r["smooth_fc"]])
        print(f"refine: {len(cur['X'])} runs", file=sys.stderr)
    np.savez(path, **cur)
    return cur


def score(model, test: dict) -> dict:
    """The held-out scores of one fitted surrogate (see the module docstring)."""
    X, fc, wd = test["X"], test["fc"], test["wd"]
    s_true = np.log(fc / test["smooth_fc"])  # against the solver's smooth run at the same mu
    # (a fourth column is delta_max, for a model with that input: benchmarks/bench_axes.py)
    p = model.predict(*X.T[:3], **({"delta_max": X[:, 3]} if X.shape[1] == 4 else {}))
    fe = np.abs(p.pull_off_force - fc) / fc
    wde = np.abs(p.dissipated_energy - wd)
    wdr = wde / np.maximum(wd, WD_FLOOR)
    U = model.to_unit(X)
    c = model.transforms["asinh_dissipated_energy"]["scale"]
    cal = {}
    for name, y in (
        ("log_pull_off_force", np.log(fc)),
        ("asinh_dissipated_energy", np.arcsinh(wd / c)),
        ("s", s_true),
    ):
        m, sd = model.predict_latent(U, name)
        z = (m - y) / sd
        cal[name] = {"coverage95": float(np.mean(np.abs(z) <= 1.959963984540054)),
                     "max_abs_z": float(np.max(np.abs(z)))}  # fmt: skip
    rippled = X[:, 1] != 0.0
    i = int(np.argmax(fe))
    # the scenes over the worst-error goal: (xi1, xi2, mu, signed error, contact fraction at
    # delta_max or None, unit-cube distance to the nearest training run), the largest first
    cf = test.get("cf_max")
    over = [
        [*(round(float(v), 4) for v in X[k]), round(float((p.pull_off_force[k] - fc[k]) / fc[k]), 4),
         None if cf is None else round(float(cf[k]), 3),
         round(float(np.min(np.linalg.norm(model.X_train - U[k], axis=1))), 3)]
        for k in np.argsort(-fe) if fe[k] > GOALS["fc_worst"]
    ]  # fmt: skip
    # F_c errors by the held-out run's own branch at delta_max (full contact: cf_max >= FULL_CF)
    branch = {}
    if "cf_max" in test:
        full = np.asarray(test["cf_max"]) >= FULL_CF
        for name, m in (("full", full), ("partial", ~full)):
            if np.any(m):
                branch[name] = {"n": int(m.sum()), "fc_median": float(np.median(fe[m])),
                                "fc_worst": float(np.max(fe[m]))}  # fmt: skip
    return {
        "n_test": len(X),
        "fc_median": float(np.median(fe)),
        "fc_worst": float(fe[i]),
        "fc_worst_at": [round(float(v), 4) for v in X[i]],
        # the worst of 128 scenes is one or two ring events (benchmarks/bench_events.py): how
        # many scenes miss the worst-error goal, and the error all but 5% of them stay within
        "fc_over": int(np.sum(fe > GOALS["fc_worst"])),
        "fc_over_at": over,
        "fc_p95": float(np.quantile(fe, 0.95)),
        "regime": float(np.mean((p.s > 0)[rippled] == (s_true > 0)[rippled])),
        "wd_median": float(np.median(wdr)),
        "wd_worst_abs": float(np.max(wde)),
        "calibration": cal,
        "z_worst": float(max(v["max_abs_z"] for v in cal.values())),
        "by_branch": branch,
    }


#: Guduru's pull-off of the smooth sphere, JKR's 1/2 (3 pi R w), at any delta_max: his s is
#: ln(F_c,G / GUDURU_SMOOTH)
GUDURU_SMOOTH = 0.5


def _runs_s(d: dict[str, dict], name: str):
    """``(X_row, s)`` for each solved run of the data set ``name`` (``s = ln(F_c /
    F_c,smooth)``: for the held-out scenes against the solver's smooth run at each one's own mu,
    for a design against its smooth table read at the run's mu)."""
    from study.smooth_reference import pull_off_force

    g = d[name]
    fs = (g["smooth_fc"] if name == "test" else
          pull_off_force(g["smooth_mu"], g["smooth_fc"], g["X"][:, 2], outside="clamp"))  # fmt: skip
    for x, f, f0 in zip(g["X"], g["fc"], fs, strict=True):
        if np.isfinite(f):
            yield tuple(float(v) for v in x), float(np.log(f / f0))


def depth_errors(d: dict[str, dict], mu_min: float = 4.0, big: float = 0.1) -> dict:
    """The depth shift's evidence (``--depths``): per run with ``mu >= mu_min`` and ``q = mu /
    (xi1 xi2) > 0.6`` (away from the flattening edge), the solver's s against Guduru's at
    ``delta_max + kappa / mu`` (the amplitude attenuated by ``exp(-0.1 k l)``, the attenuation's
    start), for each kappa of :data:`study.surrogate.prior_fit.DEPTH_KAPPAS`: the rms error, the
    runs off by more than ``big`` from the median error, and the runs whose branch the shift
    changes at kappa = 1."""
    from solver.interaction import COHESIVE_ZONE
    from solver.reference.cycle import pull_off_at_depths
    from solver.reference.struve_table import tabulated_struve
    from study.surrogate.prior_fit import DEPTH_KAPPAS

    rows = [(a, b, m, s) for name in ("grid", "sobol", "test") for (a, b, m), s in _runs_s(d, name)
            if m >= mu_min and b > 0.0 and m / (a * b) > 0.6]  # fmt: skip
    X = np.array([r[:3] for r in rows])
    s = np.array([r[3] for r in rows])
    kappas = np.array(DEPTH_KAPPAS)
    S = np.empty((len(X), len(kappas)))
    with tabulated_struve(3000.0):
        for i, (a, b, m) in enumerate(X):
            g = np.exp(-0.1 * COHESIVE_ZONE * a * m**-1.5)
            S[i] = np.log(pull_off_at_depths(a, g * b, DELTA_MAX + kappas / m) / GUDURU_SMOOTH)
    e = S - s[:, None]
    out = {"n": len(X), "kappa": {}}
    for c, k in enumerate(kappas):
        out["kappa"][float(k)] = {
            "rms": float(np.sqrt(np.mean(e[:, c] ** 2))),
            "n_big": int(np.sum(np.abs(e[:, c] - np.median(e[:, c])) > big)),
        }
    one = int(np.flatnonzero(kappas == 1.0)[0]) if 1.0 in kappas else len(kappas) - 1
    out["changed"] = [
        {"xi1": X[i, 0], "xi2": X[i, 1], "mu": X[i, 2], "s": s[i], "err0": e[i, 0],
         "err1": e[i, one]}
        for i in np.flatnonzero(np.abs(e[:, 0] - e[:, one]) > 0.02)
    ]  # fmt: skip
    return out


#: The flattening edge's bands of mu (``--edge``): where the contact stops closing the troughs.
EDGE_MU_BANDS = ((2.0, 2.3), (2.3, 2.8), (2.8, 3.6), (3.6, 5.0), (5.0, 8.0))


def edge_factors(d: dict[str, dict], xi2_min: float = 0.1, mu_max: float = 8.0) -> dict:
    """The flattening edge's evidence (``--edge``): per run (every design and the held-out
    scenes, duplicates once) with ``xi2 >= xi2_min`` and ``mu <= mu_max``, the amplitude factor
    ``g`` whose Guduru s at ``(xi1, g xi2)`` (delta_max, no depth shift) is nearest the solver's s
    (on 41 steps of 0.025); the smooth trend ``g4 = exp(-exp(c . [1, ln xi1, ln mu, ln xi1 ln
    mu]))`` (the four-coefficient attenuation) fitted to the runs far from the edge (``q = mu /
    (xi1 xi2) > 1.5``, ``g`` inside (0.05, 1)); the flattening factor ``f = g / g4``.  Per band of
    :data:`EDGE_MU_BANDS` (runs with ``q < 1.5`` whose s is matched within 0.03): the largest q
    still flattened (``f < 0.5``), the smallest q holding the ripple, and the width of the
    transition (the ln q range of ``0.1 < f < 0.9``); and the share of those runs that one
    threshold on ``q``, or on Johnson's ``xi1 xi2^2`` (his ripple parameter, the JKR limit's),
    puts on their side of the edge (``split``)."""
    from solver.reference.cycle import pull_off_at_depths
    from solver.reference.struve_table import tabulated_struve

    rows = {
        (round(a, 6), round(b, 6), round(m, 6)): s
        for name in ("grid", "sobol", "refine", "test") if name in d
        for (a, b, m), s in _runs_s(d, name)
        if b >= xi2_min and m <= mu_max
    }  # fmt: skip
    X = np.array(list(rows))
    s = np.array(list(rows.values()))
    steps = np.linspace(0.0, 1.0, 41)
    G, E = np.empty(len(X)), np.empty(len(X))
    with tabulated_struve(3000.0):
        for i, (a, b, _m) in enumerate(X):
            sg = np.array([np.log(pull_off_at_depths(a, t * b, [DELTA_MAX])[0] / GUDURU_SMOOTH)
                           if t else 0.0 for t in steps])  # fmt: skip
            k = int(np.argmin(np.abs(sg - s[i])))
            G[i], E[i] = steps[k], abs(sg[k] - s[i])
    xi1, xi2, mu = X.T
    q = mu / (xi1 * xi2)
    l1, lm = np.log(xi1), np.log(mu)
    A = np.column_stack([np.ones_like(l1), l1, lm, l1 * lm])
    far = (E < 0.03) & (q > 1.5) & (G > 0.05) & (G < 0.999)
    c, *_ = np.linalg.lstsq(A[far], np.log(-np.log(G[far])), rcond=None)
    f = G / np.exp(-np.exp(A @ c))
    bands = []
    for lo, hi in EDGE_MU_BANDS:
        b = (mu >= lo) & (mu < hi) & (q < 1.5) & (E < 0.03)
        flat, held, mid = b & (f < 0.5), b & (f >= 0.5), b & (f > 0.1) & (f < 0.9)
        bands.append({
            "mu": (lo, hi), "n": int(b.sum()),
            "q_flattened_max": float(q[flat].max()) if flat.any() else None,
            "q_held_min": float(q[held].min()) if held.any() else None,
            "width_ln_q": float(np.ptp(np.log(q[mid]))) if mid.sum() > 1 else None,
            "n_transition": int(mid.sum()),
        })  # fmt: skip
    # how well one variable puts the runs near the edge on their side of it (one threshold, the
    # best): the DMT side's q against Johnson's parameter of the ripple, alpha^-2 = xi1 xi2^2
    near = (q < 1.5) & (E < 0.03)
    flat = f[near] < 0.5
    split = {}
    for name, v in (("q", np.log(q)), ("xi1 xi2^2", -np.log(xi1 * xi2**2))):
        vv = v[near]
        split[name] = max(float(np.mean((vv <= t) == flat)) for t in np.unique(vv))
    return {"n": len(X), "n_far": int(far.sum()), "trend": c.tolist(), "bands": bands,
            "n_near": int(near.sum()), "split": split}  # fmt: skip


def bench_queries(model, n: int = 10_000, repeat: int = 5, box: str = "seed") -> dict:
    """10^4 points through ``Surrogate.predict`` (all three GPs, mean and std), best of 5."""
    X = test_points(n, seed=0, box=box)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        model.predict(X[:, 0], X[:, 1], X[:, 2])
        times.append(time.perf_counter() - t0)
    return {"n_queries": n, "best_s": min(times), "median_s": float(np.median(times))}


def table_error(model, test: dict) -> dict:
    """The tabulated s_G (bilinear; trilinear with the depth shift) against Guduru's cycle
    computed at the held-out scenes (at the attenuated amplitude the model reads the table at,
    and at the depth ``delta_max + kappa / mu`` of its layers: the interpolation's error)."""
    from solver.reference import analytic_cycle
    from study.surrogate.prior import attenuation, feature

    X = test["X"]
    U = model.to_unit(X)
    inputs = [s.to_json() for s in model.inputs]
    tab = feature(model.prior, "s_guduru", U, inputs)
    g = attenuation(model.prior, inputs, U)  # the table is read at the amplitude g xi2
    kappa = (model.prior.get("depth") or {}).get("kappa", 0.0)
    ref = analytic_cycle(1.0, 0.0, DELTA_MAX).pull_off_force
    direct = np.array(
        [np.log(analytic_cycle(a, gi * b, min(DELTA_MAX + kappa / m, 5.0)).pull_off_force / ref)
         for (a, b, m), gi in zip(X, g, strict=True)]
    )  # fmt: skip
    e = np.abs(tab - direct)
    return {"max_abs": float(e.max()), "rms": float(np.sqrt(np.mean(e**2)))}


def _timed_wd_noise() -> list[float]:
    """Time each call of the fit's W_d noise choice (``study.surrogate.wd_noise``) from now on:
    the seconds are appended to the list returned (the bench's ``wd_noise_s``)."""
    import study.surrogate.fit as fit_module

    real = getattr(fit_module.choose_wd_noise, "__wrapped__", fit_module.choose_wd_noise)
    spent: list[float] = []

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            spent.append(time.perf_counter() - t0)

    timed.__wrapped__ = real
    fit_module.choose_wd_noise = timed
    return spent


def compare(d: dict[str, dict], folds: int, nodes) -> dict:
    from study.surrogate import fit_arrays

    noise_s = _timed_wd_noise()
    out = {}
    for design in [k for k in ("grid", "sobol", "refine") if k in d]:
        g = d[design]
        ok = g["ok"]
        smooth = {"mu": g["smooth_mu"], "pull_off_force": g["smooth_fc"]}
        row = {"n_runs": int(ok.sum())}
        for label, prior in (("plain", None), ("prior", "guduru")):
            noise_s.clear()
            t0 = time.perf_counter()
            model = fit_arrays(g["X"][ok], g["fc"][ok], g["wd"][ok], smooth, cv_folds=folds,
                               prior=prior, delta_max=DELTA_MAX, prior_nodes=nodes,
                               compare_plain=False)  # fmt: skip
            fit_s = time.perf_counter() - t0
            row[label] = {**score(model, d["test"]), "fit_s": fit_s}
            if prior:
                row[label]["coefficients"] = {
                    k: v["coefficients"] for k, v in model.target_priors.items()
                }
                row[label]["attenuation"] = model.prior.get("attenuation")
                row[label]["depth_kappa"] = (model.prior.get("depth") or {}).get("kappa", 0.0)
                row[label]["wd_noise"] = model.fit_options.get("wd_noise")
                # the noise's choice within fit_s (made once per fit: the k-fold CV keeps it)
                row[label]["wd_noise_s"] = float(sum(noise_s))
                row[label]["table_vs_direct"] = table_error(model, d["test"])
                row["queries_prior"] = bench_queries(model)
            else:
                row["queries_plain"] = bench_queries(model)
            row[label]["quality"] = model.quality
            if folds > 1:
                row[label]["cv"] = {
                    k: model.validation[k]
                    for k in ("targets", "pull_off_force_median_rel_error", "regime_accuracy")
                }
            print(f"{design} {label}: {row[label]}", file=sys.stderr)
        out[design] = row
    return out


def _goal(key: str, v: float) -> str:
    if key not in GOALS:
        return ""
    g = GOALS[key]
    ok = v >= g if key == "regime" else v <= g
    return "yes" if ok else "no"


def _cover_ok(c: float) -> str:
    return "yes" if GOALS["cover_lo"] <= c <= GOALS["cover_hi"] else "no"


#: The scores a table prints, in order: key -> (label, format); also benchmarks/bench_axes.py's.
SCORE_ROWS = {
    "fc_median": ("F_c median error", "{:.2%}"),
    "fc_worst": ("F_c worst error", "{:.2%}"),
    "regime": ("regime right", "{:.3f}"),
    "wd_median": ("W_d median error", "{:.1%}"),
    "wd_worst_abs": ("W_d worst abs error", "{:.4f}"),
    "z_worst": ("worst |z|", "{:.2f}"),
}


def _noise_kind(noise: dict | None) -> str:
    """The W_d GP's noise a prior fit kept (study.surrogate.wd_noise), in the tables' words."""
    if not noise:
        return "-"
    return "growing" if noise["growing"] else "one level"


#: The compact table's rows (docs/benchmarks.md): label, score key, format
COMPACT_ROWS = (
    ("F_c median error", "fc_median", "{:.2%}"),
    ("F_c worst error", "fc_worst", "{:.1%}"),
    ("F_c error, 95th pct", "fc_p95", "{:.2%}"),
    (f"scenes over {GOALS['fc_worst']:.0%}", "fc_over", "{:d}"),
    ("regime right", "regime", "{:.3f}"),
    ("W_d median error", "wd_median", "{:.1%}"),
    ("worst |z|", "z_worst", "{:.2f}"),
)


def format_compact(columns: list[tuple[str, dict]]) -> str:
    """The plain and prior scores of several designs side by side (docs/benchmarks.md's tables),
    from ``--json`` outputs: ``columns`` is ``[(design, res["designs"][design]), ...]``."""
    heads = [f"{n} ({d['n_runs']} runs)" for n, d in columns]
    lines = [
        " " * 23 + "".join(f"{h:<18}" for h in heads),
        " " * 23 + "".join(f"{'plain':>7} {'prior':>7}   " for _ in columns) + "goal",
    ]

    def cell(v, fmt: str) -> str:  # (a row an older --json output lacks: "-")
        return "-" if v is None else fmt.format(v)

    for label, key, fmt in COMPACT_ROWS:
        cells = "".join(
            f"{cell(d['plain'].get(key), fmt):>7} {cell(d['prior'].get(key), fmt):>7}   "
            for _, d in columns
        )
        lines.append(f"{label:<23}{cells}{fmt.format(GOALS[key]) if key in GOALS else ''}")
    names = {"log_pull_off_force": "ln F_c", "asinh_dissipated_energy": "asinh W_d", "s": "s"}
    for name, short in names.items():
        cells = "".join(
            f"{d['plain']['calibration'][name]['coverage95']:>7.3f} "
            f"{d['prior']['calibration'][name]['coverage95']:>7.3f}   "
            for _, d in columns
        )
        lines.append(
            f"{'cover95 ' + short:<23}{cells}{GOALS['cover_lo']:.2f}-{GOALS['cover_hi']:.2f}"
        )
    cells = "".join(f"{'':>7} {d['prior'].get('depth_kappa', 0.0):>7g}   " for _, d in columns)
    lines.append(f"{'depth shift kappa':<23}{cells}")
    cells = "".join(f"{_noise_kind(d['prior'].get('wd_noise')):>15}   " for _, d in columns)
    lines.append(f"{'W_d noise':<23}{cells}")
    return "\n".join(line.rstrip() for line in lines)


def format_tables(res: dict) -> str:
    lines = []
    for design, row in res["designs"].items():
        lines.append(f"{design} ({row['n_runs']} runs), {row['plain']['n_test']} held-out scenes:")
        lines.append(f"  {'':<22}{'plain':>10}{'prior':>10}{'goal':>8}{'met':>5}")
        for key, (label, fmt) in SCORE_ROWS.items():
            a, b = row["plain"][key], row["prior"][key]
            goal = fmt.format(GOALS[key]) if key in GOALS else "-"
            lines.append(f"  {label:<22}{fmt.format(a):>10}{fmt.format(b):>10}"
                         f"{goal:>8}{_goal(key, b):>5}")  # fmt: skip
        band = f"{GOALS['cover_lo']:.2f}-{GOALS['cover_hi']:.2f}"
        for name in ("log_pull_off_force", "asinh_dissipated_energy", "s"):
            a = row["plain"]["calibration"][name]
            b = row["prior"]["calibration"][name]
            lines.append(
                f"  {'cover95 ' + name[:14]:<22}{a['coverage95']:>10.3f}{b['coverage95']:>10.3f}"
                f"{band:>11}{_cover_ok(b['coverage95']):>4}   (max|z| {a['max_abs_z']:.2f} | "
                f"{b['max_abs_z']:.2f})"
            )
        for label in ("plain", "prior"):
            q = row[label].get("quality")
            if q:
                lines.append(f"  verdict ({label}): {q['verdict']}"
                             + (f": {q['problems'][0]}" if q["problems"] else ""))  # fmt: skip
        lines.append(
            f"  worst F_c scene (prior): {row['prior']['fc_worst_at']}; depth shift kappa "
            f"{row['prior'].get('depth_kappa', 0.0):g}"
        )
        if over := row["prior"].get("fc_over_at"):
            lines.append(f"  F_c over {GOALS['fc_worst']:.0%} (prior; contact fraction at delta_max, unit-cube distance): "
                         + "; ".join(f"({a:g}, {b:g}, {m:g}) {e:+.1%} cf {c} nearest run {r}"
                                     for a, b, m, e, c, r in over))  # fmt: skip
        if noise := row["prior"].get("wd_noise"):
            lines.append(f"  W_d noise (prior): {_noise_kind(noise)} (k-fold RMSE "
                         f"{noise['rmse_growing']:.4f} growing, {noise['rmse_single']:.4f} one "
                         "level)")  # fmt: skip
        for br, v in row["prior"].get("by_branch", {}).items():
            w = row["plain"]["by_branch"][br]
            lines.append(f"  F_c by branch, {br} contact at delta_max (cf_max "
                         f"{'>=' if br == 'full' else '<'} {FULL_CF}, {v['n']} scenes): median "
                         f"{w['fc_median']:.2%} | {v['fc_median']:.2%}, worst {w['fc_worst']:.2%}"
                         f" | {v['fc_worst']:.2%} (plain | prior)")  # fmt: skip
        te = row["prior"]["table_vs_direct"]
        lines.append(f"  prior table vs direct Guduru s at the scenes: max {te['max_abs']:.4f}, "
                     f"rms {te['rms']:.4f}")  # fmt: skip
        lines.append(f"  fit: plain {row['plain']['fit_s']:.1f} s, prior {row['prior']['fit_s']:.1f}"
                     f" s; 10^4 queries (predict, 3 GPs, mean + std): plain "
                     f"{row['queries_plain']['best_s'] * 1e3:.0f} ms, prior "
                     f"{row['queries_prior']['best_s'] * 1e3:.0f} ms (best of 5)")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-test", type=int, default=48)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/bench_prior.npz"))
    ap.add_argument("--folds", type=int, default=0, help="also k-fold CV each fit (0: skip)")
    ap.add_argument("--nodes", type=int, nargs=2, default=None, help="prior table nodes")
    ap.add_argument(
        "--refine",
        type=Path,
        default=None,
        help="also ripple refine's design at equal runs (its solver runs cached here)",
    )
    ap.add_argument(
        "--box",
        choices=sorted(BOXES),
        default="seed",
        help="seed: issue 17's corner; jkr: the jkr preset's box (issue 25); demo: the demo study's",
    )
    ap.add_argument("--workers", type=int, default=1, help="solver processes for new runs")
    ap.add_argument(
        "--n-runs", type=int, default=None,
        help="runs of the Sobol and refine designs (default: the box's, equal to its grid); "
             "a longer Sobol design than the cache's solves only its new points",
    )  # fmt: skip
    ap.add_argument(
        "--kappas", type=float, nargs="+", default=None,
        help="the depth shifts offered to the fit (study.surrogate.prior_fit.DEPTH_KAPPAS; "
             "0 alone turns the shift off)",
    )  # fmt: skip
    ap.add_argument("--data-only", action="store_true")
    ap.add_argument(
        "--depths", action="store_true",
        help="print the solver's s against Guduru's at the depth shifts (depth_errors), and stop",
    )  # fmt: skip
    ap.add_argument(
        "--edge", action="store_true",
        help="print where the troughs stop closing, by band of mu (edge_factors), and stop",
    )  # fmt: skip
    ap.add_argument("--json", action="store_true")
    ap.add_argument(
        "--compact", nargs="+", metavar="JSON:DESIGNS", default=None,
        help="print docs/benchmarks.md's side-by-side table from --json outputs (e.g. "
             "jkr100.json:grid,sobol,refine jkr150.json:sobol,refine), and stop",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.compact:
        columns = []
        for arg in args.compact:
            path, _, designs = arg.partition(":")
            res = json.loads(Path(path).read_text())
            names = designs.split(",") if designs else list(res["designs"])
            columns += [(n, res["designs"][n]) for n in names]
        print(format_compact(columns))
        return 0
    if args.refine is not None and args.box == "demo":
        ap.error("--refine: the demo box has no refine design (26 refits of 50-250 runs)")
    if args.n_runs is not None:
        BOXES[args.box]["n_runs"] = args.n_runs
    if args.kappas is not None:
        from study.surrogate import prior_fit

        prior_fit.DEPTH_KAPPAS = tuple(args.kappas)
    d = data(args.cache, args.n_test, args.box, args.workers)
    if args.refine is not None:
        d["refine"] = refine_data(d, args.refine, args.box, workers=args.workers)
    if args.depths:
        r = depth_errors(d)
        print(f"{r['n']} runs (mu >= 4, q > 0.6): s against Guduru's at delta_max + kappa / mu")
        for k, v in r["kappa"].items():
            print(f"  kappa {k:4.2f}: rms {v['rms']:.4f}, {v['n_big']} off by > 0.1")
        for c in r["changed"]:
            print(f"  branch changed at kappa 1: ({c['xi1']:.2f}, {c['xi2']:.3f}, mu {c['mu']:.2f}) "
                  f"s {c['s']:+.3f}, error {c['err0']:+.3f} -> {c['err1']:+.3f}")  # fmt: skip
        return 0
    if args.edge:
        r = edge_factors(d)
        print(
            f"{r['n']} runs (xi2 >= 0.1, mu <= 8); smooth trend from {r['n_far']} runs at q > 1.5"
        )
        for b in r["bands"]:
            fmt = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
            print(f"  mu [{b['mu'][0]:g}, {b['mu'][1]:g}): {b['n']:3d} runs; flattened (f < 0.5) up "
                  f"to q {fmt(b['q_flattened_max'])}, ripple held from q {fmt(b['q_held_min'])}; "
                  f"{b['n_transition']} in 0.1 < f < 0.9 over ln q {fmt(b['width_ln_q'])}")  # fmt: skip
        print(f"  one threshold on the {r['n_near']} runs at q < 1.5, right side of the edge: "
              + ", ".join(f"{k} {v:.3f}" for k, v in r["split"].items()))  # fmt: skip
        return 0
    if args.data_only:
        for k, v in d.items():
            print(k, len(v["X"]), int(v["ok"].sum()), "ok", file=sys.stderr)
        return 0
    res = {"designs": compare(d, args.folds, tuple(args.nodes) if args.nodes else None),
           "goals": GOALS, "machine": machine()}  # fmt: skip
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        print(format_tables(res))
        print(f"machine: {res['machine']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
