"""Benchmarks of the GP surrogate: query throughput and adaptive vs uniform designs.

Units contract: inputs xi1, xi2, mu dimensionless; F_c in 3 pi R w; s = ln(F_c / F_c,smooth).

1. ``queries``: 10^4 vectorised ``Surrogate.predict`` calls' worth of points (mean, std,
   probabilities, flags for all three GPs) and the pure-numpy mean evaluator, best of 5.
2. ``design`` (cheap analytic oracle with a wavy regime boundary): for the same number of
   evaluations, a uniform grid vs a coarse grid + straddle refinement (study.active), scored by the
   fraction of a held-out Sobol set whose regime (sign of s) the surrogate gets right.
3. ``real`` (optional, ``--real``): the same comparison with the real solver on a tiny domain
   (mu = 1 fixed, ~300 solver runs on a local Dask cluster, about a minute).

Run::

    python benchmarks/bench_surrogate.py            # 1 and 2
    python benchmarks/bench_surrogate.py --real     # 1, 2 and 3
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from study import surrogate_eval
from study.active import refine, select_batch
from study.surrogate import fit_arrays, load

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
    return fit_arrays(
        X, fc, wd, (smu, oracle_smooth(smu)), cv_folds=0, n_restarts=kw.pop("n_restarts", 3), **kw
    )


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


def bench_design_real(workers: int = 2) -> dict:
    from study.store import open_store
    from study.surrogate import fit_store
    from study.sweep import close_client, run_sweep, start_client

    dom = {"xi1": (2.0, 10.0), "xi2": (-0.25, 0.25)}
    base = {"run": {"delta_max": 1.0}, "solver": {"refine": 0.5}}
    client, cluster = start_client(workers=workers)
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)

            def spec(axes, sample=None):
                sp = {**base, "axes": {**axes, "mu": [1.0]}}
                if sample:
                    sp["sample"] = sample
                return sp

            bounds = {k: {"min": lo, "max": hi} for k, (lo, hi) in dom.items()}
            run_sweep(spec(bounds, {"method": "sobol", "n": 256, "seed": 99}), d / "t.zarr",
                      client=client, progress=False)  # fmt: skip
            test = open_store(d / "t.zarr", grid=False)
            ok = test["status"].values == "done"
            X_test = np.column_stack([test[k].values for k in ("xi1", "xi2", "mu")])[ok]
            s_test = np.log(test["strengthening_ratio"].values[ok])

            def lin(k, n):
                return np.linspace(*dom[k], n).tolist()

            n_eval = 25
            run_sweep(spec({"xi1": lin("xi1", 5), "xi2": lin("xi2", 5)}), d / "g.zarr",
                      client=client, progress=False)  # fmt: skip
            acc_grid = regime_accuracy(fit_store(d / "g.zarr", cv_folds=0), X_test, s_test)
            run_sweep(spec({"xi1": lin("xi1", 3), "xi2": lin("xi2", 3)}), d / "r.zarr",
                      client=client, progress=False)  # fmt: skip
            model = fit_store(d / "r.zarr", cv_folds=0)
            model, _ = refine(
                d / "r.zarr", model, n_eval - 9, batch=4, cv_folds=0,
                sweep_kwargs={"client": client},
            )  # fmt: skip
            acc_ref = regime_accuracy(model, X_test, s_test)
    finally:
        close_client(client, cluster)
    return {
        "n_evaluations": n_eval,
        "n_test": len(X_test),
        "fraction_strengthening_test": float(np.mean(s_test > 0)),
        "uniform_grid_5x5": acc_grid,
        "refined_9_plus_16": acc_ref,
        "wall_s": time.perf_counter() - t0,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real", action="store_true", help="also run the real-solver comparison")
    ap.add_argument("--model", default=None, help="time queries on this model file instead")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res = {"queries": bench_queries(model_path=args.model), "design_toy": bench_design_toy()}
    if args.real:
        res["design_real"] = bench_design_real()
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
            f"design (real solver, mu = 1, {r['n_evaluations']} evaluations, {r['n_test']} "
            f"held-out): uniform grid {r['uniform_grid_5x5']:.3f}, refined "
            f"{r['refined_9_plus_16']:.3f} ({r['wall_s']:.0f} s)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
