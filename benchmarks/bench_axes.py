"""Adaptive sampling against uniform designs at equal runs, over a box that includes the preload.

Issue 17: the comparison of ``ripple refine`` (straddle on the regime GP, a quarter of
max-variance picks) with a uniform grid and a Sobol design at the same number of solver runs,
redone with the surrogate that takes ``delta_max`` as its fourth input, on the real solver.

Units contract: xi1, xi2, mu dimensionless (Guduru units); delta_max in c_r^2 / R; F_c in
3 pi R w; W_d in 3 pi w c_r^2; s = ln(F_c / F_c,smooth(mu)) dimensionless; errors are fractions.

Box: xi1 in [2, 12] (log), xi2 in [-0.3, 0.3], mu in [0.8, 2], delta_max in [0.5, 2]; default
solver settings, displacement control.  Designs of ``N`` = 72 runs each (a study's store each,
run by ``study.sweep.run_sweep`` on one local Dask worker):

* ``grid``: 3 (xi1, log) x 4 (xi2: +-0.1, +-0.3, no smooth-sphere row: s = 0 there is built into
  the regime GP) x 2 (mu) x 3 (delta_max) = 72;
* ``grid_b``: 3 (xi1) x 4 (xi2) x 3 (mu: 0.8, 1.3, 2) x 2 (delta_max: 0.5, 2) = 72;
* ``sobol``: 72 scrambled Sobol points (seed 7, and 8, 9, .. with ``--seeds``) over the box;
* ``refine``: a 24-point Sobol start (seed 11, 12, ..) and 48 runs of
  ``study.surrogate.active.refine`` in 4 batches of 12 over the same box (``bounds`` = the box,
  candidates seeded alike).

Held out: ``--n-test`` scenes (default 48) drawn uniformly (seed 2026; xi1 log-uniform) over the
box, solved independently (``study.workers.solve_point``, one process), each with the smooth
sphere at its own mu for the regime.  Every surrogate is ``study.surrogate.fit_store`` on the
design's store (the plain GP: the physics prior is Guduru's cycle at one delta_max, refused for
a varying one), 5 restarts.  Scored as ``benchmarks/bench_prior.py`` scores (F_c median and
worst relative error, regime on rippled scenes, W_d error relative to max(W_d, 0.005), the worst
absolute W_d error, 95% coverage and worst |z| per GP in its transformed space).

Run (the stores and the held-out runs are kept in ``--work``; a re-run resumes and refits)::

    python benchmarks/bench_axes.py [--work /tmp/bench_axes] [--n-test 48] [--seeds 1] [--json]

Measured figures (with their commands and machines): docs/benchmarks.md,
"The preload as an axis of the study".
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from _common import machine  # sets OMP/OpenBLAS/MKL/numba threads to 1 unless set

#: The boxes compared.  ``tabor``: the issue's box with the preload added (the BEM's F_c does not
#: depend on delta_max there); ``jkr``: towards the JKR side at large xi1 and amplitude, where it
#: does (xi1 = 9.5, xi2 = 0.3, mu = 5: F_c 0.767 at delta_max = 0.5, 1.057 at 2; Guduru's cycle
#: 0.769 and 1.081; at mu = 1 and 2 the BEM's is the same at both).
BOXES = {
    "tabor": {"xi1": (2.0, 12.0), "xi2": (-0.3, 0.3), "mu": (0.8, 2.0), "delta_max": (0.5, 2.0)},
    "jkr": {"xi1": (4.0, 12.0), "xi2": (-0.3, 0.3), "mu": (4.0, 6.0), "delta_max": (0.3, 2.0)},
}
BOX = BOXES["tabor"]
N_RUNS = 72
N_START = 24
BATCH = 12


def _bounds(box: dict, name: str) -> dict:
    lo, hi = box[name]
    return {"min": lo, "max": hi, **({"scale": "log"} if name == "xi1" else {})}


def _grid(box: dict, n_mu: int, n_dm: int, name: str) -> dict:
    """3 (xi1, log) x 4 (xi2: the box's ends and thirds, no smooth-sphere row: s = 0 there is
    built into the regime GP) x n_mu x n_dm (ends, and the geometric middle to 0.1)."""
    (a1, b1), (a2, b2), (a3, b3), (a4, b4) = (box[k] for k in ("xi1", "xi2", "mu", "delta_max"))

    def ends(lo, hi, n):
        return [lo, hi] if n == 2 else [lo, round(float(np.sqrt(lo * hi)), 1), hi]

    return {
        "description": f"bench_axes {name}",
        "axes": {
            "xi1": {"min": a1, "max": b1, "num": 3, "scale": "log"},
            "xi2": [float(v) for v in np.round(np.linspace(a2, b2, 4), 10)],
            "mu": ends(a3, b3, n_mu),
            "delta_max": ends(a4, b4, n_dm),
        },
    }


def grid_spec(box: dict = BOX) -> dict:
    return _grid(box, 2, 3, "grid")


def grid_b_spec(box: dict = BOX) -> dict:
    """The other grid of 72: 3 mu values, delta_max only at its two ends."""
    return _grid(box, 3, 2, "grid_b")


def sobol_spec(n: int, seed: int, box: dict = BOX) -> dict:
    return {
        "description": f"bench_axes sobol {n}",
        "axes": {k: _bounds(box, k) for k in box},
        "sample": {"method": "sobol", "n": n, "seed": seed},
    }


def test_points(n: int, seed: int = 2026, box: dict = BOX) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = np.log(box["xi1"])
    return np.column_stack(
        [np.exp(rng.uniform(lo, hi, n))] + [rng.uniform(*box[k], n) for k in list(box)[1:]]
    )


def held_out(path: Path, n: int, box: dict = BOX) -> dict:
    """The held-out scenes' solver runs (cached in ``path``)."""
    if path.exists():
        z = dict(np.load(path))
        if len(z["X"]) == n:
            return z
    from solver.settings import Settings
    from study.workers import solve_point

    st = Settings().to_dict()
    X = test_points(n, box=box)
    fc, wd, fs = (np.full(n, np.nan) for _ in range(3))
    for i, (a, b, m, dm) in enumerate(X):
        r = solve_point(i, float(a), float(b), float(m), float(dm), st, "bench_axes")
        if r["status"] == "done":
            fc[i], wd[i] = r["pull_off_force"], r["dissipated_energy"]
        r = solve_point(i, 0.0, 0.0, float(m), float(dm), st, "bench_axes", kind="smooth")
        if r["status"] == "done":
            fs[i] = r["pull_off_force"]
    out = {"X": X, "fc": fc, "wd": wd, "fs": fs}
    np.savez(path, **out)
    return out


def score(model, test: dict) -> dict:
    """``benchmarks/bench_prior.py``'s scores on the held-out scenes that ran."""
    from bench_prior import score as prior_score

    ok = np.isfinite(test["fc"]) & np.isfinite(test["wd"]) & np.isfinite(test["fs"])
    rows = {"X": test["X"][ok], "fc": test["fc"][ok], "wd": test["wd"][ok],
            "smooth_fc": test["fs"][ok]}  # fmt: skip
    return prior_score(model, rows)


def _design(path: Path, spec: dict, client, fit_kw: dict, test: dict) -> dict:
    from study.spec import SweepSpec
    from study.surrogate import fit_store
    from study.sweep import run_sweep

    t0 = time.perf_counter()
    sp = SweepSpec.from_dict(spec)
    assert sp.n_points == N_RUNS, sp.n_points
    run_sweep(sp, path, client=client, progress=False)
    t1 = time.perf_counter()
    model = fit_store(path, **fit_kw)
    return {**score(model, test), "sweep_s": t1 - t0, "fit_s": time.perf_counter() - t1,
            "n_train": len(model.X_train)}  # fmt: skip


def _refined(path: Path, seed: int, client, fit_kw: dict, test: dict, box: dict) -> dict:
    from study.spec import SweepSpec
    from study.store import open_store
    from study.surrogate import fit_store
    from study.surrogate.active import refine
    from study.sweep import run_sweep

    t0 = time.perf_counter()
    start = SweepSpec.from_dict(sobol_spec(N_START, seed, box))
    run_sweep(start, path, client=client, progress=False)
    n_have = len(open_store(path, grid=False)["xi1"])
    if n_have < N_RUNS:  # a re-run finds the refinement done and only refits
        model = fit_store(path, **fit_kw)
        refine(path, model, N_RUNS - n_have, batch=BATCH, bounds=box, cv_folds=0, seed=seed,
               sweep_kwargs={"client": client})  # fmt: skip
    t1 = time.perf_counter()
    model = fit_store(path, **fit_kw)
    return {**score(model, test), "sweep_s": t1 - t0, "fit_s": time.perf_counter() - t1,
            "n_train": len(model.X_train)}  # fmt: skip


def run(work: Path, n_test: int, restarts: int, seeds: int = 1, box_name: str = "tabor") -> dict:
    """Every design's scores; ``sobol`` and ``refine`` once per seed (Sobol seeds 7, 8, ..;
    refine's start and candidates 11, 12, ..), the grids once (they have no seed)."""
    from study.sweep import close_client, start_client

    work.mkdir(parents=True, exist_ok=True)
    box = BOXES[box_name]
    out: dict = {"machine": machine(), "box": box, "n_runs": N_RUNS, "designs": {}}
    fit_kw = {"n_restarts": restarts, "cv_folds": 0}
    client, cluster = start_client(1)
    try:
        t0 = time.perf_counter()
        test = held_out(work / "test.npz", n_test, box)
        out["test_s"] = time.perf_counter() - t0
        d = out["designs"]
        d["grid"] = _design(work / "grid.zarr", grid_spec(box), client, fit_kw, test)
        d["grid_b"] = _design(work / "grid_b.zarr", grid_b_spec(box), client, fit_kw, test)
        for k in range(seeds):
            sob = "sobol.zarr" if k == 0 else f"sobol{k}.zarr"
            d[f"sobol/{7 + k}"] = _design(work / sob, sobol_spec(N_RUNS, 7 + k, box), client,
                                          fit_kw, test)  # fmt: skip
            ref = "refine.zarr" if k == 0 else f"refine{k}.zarr"
            d[f"refine/{11 + k}"] = _refined(work / ref, 11 + k, client, fit_kw, test, box)
            print(f"seed {k}: {d[f'sobol/{7 + k}']['fc_median']:.4f} "
                  f"{d[f'refine/{11 + k}']['fc_median']:.4f}", file=sys.stderr)  # fmt: skip
    finally:
        close_client(client, cluster)
    return out


def _rows() -> tuple[tuple[str, str, str], ...]:
    """(label, key, format) of each score: bench_prior's, the regime scored on rippled scenes."""
    from bench_prior import SCORE_ROWS

    return tuple(
        (label + (" (rippled)" if key == "regime" else ""), key, fmt)
        for key, (label, fmt) in SCORE_ROWS.items()
    )


def format_table(res: dict) -> str:
    """One column per design; a seeded design's column is the median over its seeds, with the
    range below it."""
    d = res["designs"]
    groups: dict[str, list[dict]] = {}
    for name, v in d.items():
        groups.setdefault(name.split("/")[0], []).append(v)
    names = list(groups)
    n_test = next(iter(d.values()))["n_test"]
    lines = [f"{res['n_runs']} runs each, {n_test} held-out scenes; {res['machine']}"]
    lines.append(
        f"{'':24}" + "".join(f"{n + (f' (x{len(groups[n])})' if len(groups[n]) > 1 else ''):>24}"
                             for n in names)
    )  # fmt: skip
    for label, key, fmt in _rows():
        cells = []
        for n in names:
            v = [g[key] for g in groups[n]]
            c = fmt.format(float(np.median(v)))
            if len(v) > 1:
                c += f" [{fmt.format(min(v))}, {fmt.format(max(v))}]"
            cells.append(f"{c:>24}")
        lines.append(f"{label:24}" + "".join(cells))
    for name, v in d.items():
        cal = v["calibration"]
        cov = " ".join(f"{cal[k]['coverage95']:.3f}" for k in cal)
        lines.append(f"  {name}: cover95 ln F_c / asinh W_d / s {cov}; worst F_c at "
                     f"{v['fc_worst_at']} (xi1, xi2, mu, delta_max)")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/bench_axes"))
    ap.add_argument("--n-test", type=int, default=48)
    ap.add_argument("--restarts", type=int, default=5)
    ap.add_argument("--seeds", type=int, default=1, help="Sobol and refine designs per seed")
    ap.add_argument("--box", choices=sorted(BOXES), default="tabor", help="the box compared")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res = run(args.work, args.n_test, args.restarts, args.seeds, args.box)
    print(json.dumps(res, indent=1) if args.json else format_table(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
