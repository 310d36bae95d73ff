"""Benchmarks of the GP surrogate: query throughput and adaptive vs uniform designs.

Units contract: inputs xi1, xi2, mu dimensionless; F_c in 3 pi R w; s = ln(F_c / F_c,smooth).

1. ``queries``: 10^4 vectorised ``Surrogate.predict`` calls' worth of points (mean, std,
   probabilities, flags for all three GPs) and the pure-numpy mean evaluator, best of 5.
2. ``design`` (cheap analytic oracle with a wavy regime boundary): for the same number of
   evaluations, a uniform grid vs a coarse grid + straddle refinement (study.surrogate.active),
   scored by the fraction of a held-out Sobol set whose regime (sign of s) the surrogate gets
   right.
3. ``real`` (optional, ``--real``): the same comparison with the real solver on a small domain
   (xi1 in [2, 10], xi2 in [-0.25, 0.25], mu = 1): 16, 25 and 36 runs, five refinement seeds,
   2048 held-out solver runs (~2600 runs and ~200 refits in all: about 10 minutes on one worker
   of a 2-core VM).

The physics-informed surrogate (``prior="guduru"``) against this plain one, on the real solver
(issue 17's grid, Sobol and refine designs at 75 runs, 64 held-out scenes, its 10^4 queries
too): ``benchmarks/bench_prior.py``.

Run::

    python benchmarks/bench_surrogate.py                                  # 1 and 2
    python benchmarks/bench_surrogate.py --real --workers 1 [--ablation]  # 1, 2 and 3
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import machine  # sets OMP/OpenBLAS/MKL/numba threads to 1 unless set
from scipy.stats import qmc

from study.surrogate import eval as surrogate_eval
from study.surrogate import fit_arrays, load
from study.surrogate.active import refine, select_batch

DOMAIN = {"xi1": (2.0, 20.0), "xi2": (-0.3, 0.3), "mu": (1.0, 3.0)}


# --- the toy oracle -------------------------------------------------------------------------------


def oracle_smooth(mu):
    return 0.5 + np.exp(-np.asarray(mu, dtype=float)) / 6.0


def oracle_boundary(xi1, mu):
    """xi2 on the regime boundary: wavy in ln xi1, drifting with mu (like the real map's lobes)."""
    return 0.15 * np.sin(4.0 * np.log(xi1)) + 0.04 * (np.asarray(mu) - 2.0)


def oracle(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    xi1, xi2, mu = X.T
    s = 0.5 * np.tanh(4.0 * (xi2 - oracle_boundary(xi1, mu)))
    fc = oracle_smooth(mu) * np.exp(s)
    wd = 0.05 * (1.0 + np.abs(xi2) * xi1)
    return fc, wd


def to_domain(U: np.ndarray, domain=DOMAIN) -> np.ndarray:
    (a1, b1), (a2, b2), (a3, b3) = domain.values()
    return np.column_stack(
        [
            a1 * (b1 / a1) ** U[:, 0],  # log-uniform in xi1
            a2 + (b2 - a2) * U[:, 1],
            a3 + (b3 - a3) * U[:, 2],
        ]
    )


def grid(n: tuple[int, int, int], domain=DOMAIN) -> np.ndarray:
    axes = [np.linspace(0, 1, k) for k in n]
    U = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return to_domain(U, domain)


def fit_toy(X, **kw):
    fc, wd = oracle(X)
    smu = np.linspace(*DOMAIN["mu"], 9)
    # The toy's s is not 0 at xi2 = 0 (its boundary is one wavy sheet, not the solver's smooth-
    # sphere plane plus branches), so the regime GP is fitted without that limit here.
    return fit_arrays(
        X, fc, wd, (smu, oracle_smooth(smu)), cv_folds=0, n_restarts=kw.pop("n_restarts", 3),
        smooth_limit=False, **kw,
    )  # fmt: skip


def regime_accuracy(model, X_test, s_true) -> float:
    p = model.predict(*X_test.T)
    return float(np.mean((p.p_strengthening > 0.5) == (s_true > 0)))


# --- 1. queries ------------------------------------------------------------------------------------


def bench_queries(n: int = 10_000, model_path: str | None = None) -> dict:
    if model_path:
        model = load(model_path)
    else:
        model = fit_toy(grid((6, 6, 5)))  # 180 training points
    rng = np.random.default_rng(0)
    lo = model.X_raw.min(0)
    hi = model.X_raw.max(0)
    Q = lo + (hi - lo) * rng.random((n, 3))
    times = []
    for _ in range(5):
        t = time.perf_counter()
        model.predict(*Q.T)
        times.append(time.perf_counter() - t)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.json"
        model.save(path)
        mdl = surrogate_eval.load_json(path)
    times_np = []
    for _ in range(5):
        t = time.perf_counter()
        surrogate_eval.mean(mdl, *Q.T)
        times_np.append(time.perf_counter() - t)
    return {
        "n_queries": n,
        "n_train": len(model.X_train),
        "predict_all_best_s": min(times),
        "predict_all_median_s": float(np.median(times)),
        "numpy_mean_best_s": min(times_np),
    }


# --- 2. design comparison, toy oracle ---------------------------------------------------------------


def bench_design_toy(seeds=(0, 1, 2), batch: int = 6) -> dict:
    X_test = to_domain(qmc.Sobol(3, seed=123).random_base2(12))  # 4096 held-out points
    s_test = np.log(oracle(X_test)[0] / oracle_smooth(X_test[:, 2]))
    uniform = grid((4, 4, 4))  # 64 evaluations
    n_total = len(uniform)
    acc_grid = regime_accuracy(fit_toy(uniform), X_test, s_test)
    sob = to_domain(qmc.Sobol(3, seed=7).random_base2(7)[:n_total])
    acc_sobol = regime_accuracy(fit_toy(sob), X_test, s_test)
    acc_refined = []
    for seed in seeds:
        X = grid((3, 3, 2))  # 18 to start, 46 chosen
        model = fit_toy(X)
        while len(X) < n_total:
            q = min(batch, n_total - len(X))
            new = select_batch(model, q, seed=seed * 1000 + len(X), start_index=len(X) - 18)
            X = np.vstack([X, new])
            model = fit_toy(X)  # hyperparameters refit once per batch
        acc_refined.append(regime_accuracy(model, X_test, s_test))
    return {
        "n_evaluations": n_total,
        "n_test": len(X_test),
        "uniform_grid_4x4x4": acc_grid,
        "uniform_sobol": acc_sobol,
        "refined_18_plus_46": acc_refined,
        "refined_mean": float(np.mean(acc_refined)),
    }


# --- 3. design comparison, real solver ------------------------------------------------------------

REAL_DOMAIN = {"xi1": (2.0, 10.0), "xi2": (-0.25, 0.25)}
REAL_BASE = {"run": {"delta_max": 1.0}, "solver": {"refine": 0.5}}


def _real_spec(axes, sample=None):
    sp = {**REAL_BASE, "axes": {**axes, "mu": [1.0]}}
    if sample:
        sp["sample"] = sample
    return sp


def _lin(k, n):
    return np.linspace(*REAL_DOMAIN[k], n).tolist()


def bench_design_real(
    workers: int | None = None,
    budgets=(16, 25, 36),
    seeds=(0, 100, 200, 300, 400),
    n_test: int = 2048,
    ablation: bool = False,
) -> dict:
    """Refined against uniform designs on the real solver at mu = 1, same runs, same held-out set.

    * held out: ``n_test`` scrambled Sobol points (seed 99; its first 256 are the set used before
      the smooth-sphere limit), from the same solver settings, scored by the sign of s (none lies
      on xi2 = 0, so every point has a regime);
    * uniform: the ``n x n`` linspace grid a user would write (for odd n it spends n runs on the
      xi2 = 0 row, where s = 0 is already known), and an ``N``-point Sobol sample (seed 7);
    * refined: an 8-point Sobol start (seed ``k`` for the ``k``-th run) plus ``N - 8`` points
      picked by ``study.surrogate.active.refine`` in batches of 4 (candidate seed ``seeds[k]``);
    * every design is fitted by the same ``fit_store`` defaults (smooth-sphere limit included).

    ``ablation`` adds, at the middle budget, the refinement from a 3 x 3 grid with and without the
    smooth-sphere limit (the start that lost to the 5 x 5 grid before the limit).
    """
    import shutil

    from study.store import open_store
    from study.surrogate import fit_store
    from study.sweep import close_client, run_sweep, start_client

    client, cluster = start_client(workers=workers)
    t0 = time.perf_counter()
    kw = {"client": client, "progress": False}
    res: dict = {"budgets": {}}
    try:
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)
            bounds = {k: {"min": lo, "max": hi} for k, (lo, hi) in REAL_DOMAIN.items()}
            sample = {"method": "sobol", "n": n_test, "seed": 99}
            run_sweep(_real_spec(bounds, sample), d / "t.zarr", **kw)
            test = open_store(d / "t.zarr", grid=False)
            ok = test["status"].values == "done"
            X_test = np.column_stack([test[k].values for k in ("xi1", "xi2", "mu")])[ok]
            s_test = np.log(test["strengthening_ratio"].values[ok])
            res["n_test"] = int(ok.sum())
            res["fraction_strengthening_test"] = float(np.mean(s_test > 0))
            # |s| below the solver's discretisation error (~1e-3) is a coin flip; counted, not
            # excluded (the comparison keeps them for both designs)
            res["n_test_within_1e-3_of_boundary"] = int(np.sum(np.abs(s_test) < 1e-3))

            def score(model):
                return regime_accuracy(model, X_test, s_test)

            starts = []
            for k in range(len(seeds)):
                starts.append(d / f"init{k}.zarr")
                run_sweep(
                    _real_spec(bounds, {"method": "sobol", "n": 8, "seed": k}), starts[-1], **kw
                )

            def refined(start, n_total, seed, **fit_kw):
                tag = "".join(f"-{k}{v}" for k, v in sorted(fit_kw.items()))
                path = d / f"r-{start.stem}-{n_total}-{seed}{tag}.zarr"
                shutil.copytree(start, path)
                model = fit_store(path, cv_folds=0, **fit_kw)
                n_start = len(model.X_train)
                model, _ = refine(
                    path, model, n_total - n_start, batch=4, seed=seed, cv_folds=0,
                    sweep_kwargs={"client": client},
                )  # fmt: skip
                return score(model)

            for n_total in budgets:
                n = round(n_total**0.5)
                assert n * n == n_total, "budgets must be squares (the uniform grid is n x n)"
                g = d / f"g{n}.zarr"
                run_sweep(_real_spec({"xi1": _lin("xi1", n), "xi2": _lin("xi2", n)}), g, **kw)
                sob = d / f"s{n}.zarr"
                run_sweep(
                    _real_spec(bounds, {"method": "sobol", "n": n_total, "seed": 7}), sob, **kw
                )
                acc_ref = [refined(st, n_total, sd) for st, sd in zip(starts, seeds, strict=True)]
                res["budgets"][n_total] = {
                    "uniform_grid": score(fit_store(g, cv_folds=0)),
                    "grid": f"{n}x{n}",
                    "uniform_sobol": score(fit_store(sob, cv_folds=0)),
                    "refined": acc_ref,
                    "refined_mean": float(np.mean(acc_ref)),
                    "refined_min": float(np.min(acc_ref)),
                }
                print(f"real, {n_total} runs: {res['budgets'][n_total]}", file=sys.stderr)
            if ablation:
                n_total = budgets[len(budgets) // 2]
                run_sweep(_real_spec({"xi1": _lin("xi1", 3), "xi2": _lin("xi2", 3)}),
                          d / "g3.zarr", **kw)  # fmt: skip
                res["ablation"] = {
                    "n_evaluations": n_total,
                    "refined_from_3x3": [refined(d / "g3.zarr", n_total, sd) for sd in seeds],
                    "refined_from_3x3_no_smooth_limit": [
                        refined(d / "g3.zarr", n_total, sd, smooth_limit=False) for sd in seeds
                    ],
                }
    finally:
        close_client(client, cluster)
    res["seeds"] = list(seeds)
    res["wall_s"] = time.perf_counter() - t0
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real", action="store_true", help="also run the real-solver comparison")
    ap.add_argument("--workers", type=int, default=None, help="local Dask workers (--real)")
    ap.add_argument(
        "--ablation", action="store_true", help="--real: also refine from a 3x3 grid, +- the limit"
    )
    ap.add_argument("--model", default=None, help="time queries on this model file instead")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res = {"queries": bench_queries(model_path=args.model), "design_toy": bench_design_toy()}
    if args.real:
        res["design_real"] = bench_design_real(workers=args.workers, ablation=args.ablation)
    res["machine"] = machine()
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    q = res["queries"]
    print(
        f"queries: {q['n_queries']} points, {q['n_train']} training points: predict (3 GPs, mean+std) "
        f"{q['predict_all_best_s'] * 1e3:.1f} ms best / {q['predict_all_median_s'] * 1e3:.1f} ms "
        f"median; numpy mean evaluator {q['numpy_mean_best_s'] * 1e3:.1f} ms"
    )
    t = res["design_toy"]
    print(
        f"design (toy oracle, {t['n_evaluations']} evaluations, {t['n_test']} held-out): regime "
        f"accuracy uniform grid {t['uniform_grid_4x4x4']:.3f}, Sobol {t['uniform_sobol']:.3f}, "
        f"refined {t['refined_mean']:.3f} ({', '.join(f'{a:.3f}' for a in t['refined_18_plus_46'])})"
    )
    if "design_real" in res:
        r = res["design_real"]
        print(
            f"design (real solver, mu = 1, {r['n_test']} held-out, "
            f"{r['fraction_strengthening_test']:.2f} strengthening; refined = 8 + picks, "
            f"seeds {r['seeds']}):"
        )
        for n_total, b in r["budgets"].items():
            print(
                f"  {n_total} runs: uniform grid {b['grid']} {b['uniform_grid']:.3f}, Sobol "
                f"{b['uniform_sobol']:.3f}, refined {b['refined_mean']:.3f} (min "
                f"{b['refined_min']:.3f}; {', '.join(f'{a:.3f}' for a in b['refined'])})"
            )
        if "ablation" in r:
            a = r["ablation"]
            print(
                f"  ablation, {a['n_evaluations']} runs from a 3x3 grid: with the limit "
                f"{', '.join(f'{x:.3f}' for x in a['refined_from_3x3'])}; without "
                f"{', '.join(f'{x:.3f}' for x in a['refined_from_3x3_no_smooth_limit'])}"
            )
        print(f"  ({r['wall_s']:.0f} s)")
    print(f"machine: {res['machine']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
