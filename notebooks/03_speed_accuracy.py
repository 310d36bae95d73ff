# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Speed against accuracy, and where each method fails
#
# *Both speed and accuracy count: chart one against the other, test stability where methods fail,
# and model no more than a scene needs.*
#
# 1. The work-precision chart (``study.accuracy``, also ``ripple bench accuracy``): the error in
#    ``F_c`` and ``W_d`` against the axisymmetric BEM at ``refine = 2``, against wall time, for
#    Guduru's analytic model, the axisymmetric BEM on a ladder of resolutions and D steps, the 2D
#    FFT BEM on small grids, and the GP surrogate at scenes it was not trained on.
# 2. Where methods fail (``study.failure_maps``): (a) Guduru's error over ``(xi1, xi2)`` with the
#    validity conditions (12), (13); (b) where the BEM needs refinement over ``(mu, xi1)`` and what
#    it costs; (c) the surrogate's held-out error against its own uncertainty.
#
# Units: ``F_c`` in ``3 pi R w``, ``W_d`` in ``3 pi w c_r^2``, errors relative, times in seconds on
# one thread.  ``RIPPLE_SMALL=1`` picks the cheap subset (CI); ``RIPPLE_MODEL`` / ``RIPPLE_STORE``
# give a surrogate file / a sweep store to fit one to.

# %%
# ruff: noqa: E402 (the thread pins must precede the numpy import)
from solver.threads import pin_environment

# Benchmark: one thread per math library, before numpy is imported.
pin_environment()

import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np
from scipy.stats import qmc

from solver.params import Scene, seed_case
from solver.settings import Settings
from study import accuracy as acc
from study import failure_maps as fm
from study import plots
from study.show import show_image
from study.store import open_store
from study.surrogate import fit_store, load

SMALL = os.environ.get("RIPPLE_SMALL", "") not in ("", "0")
OUT = Path(os.environ.get("RIPPLE_OUT", "out/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
WORKERS = min(2, len(os.sched_getaffinity(0)))
print(f"small: {SMALL}, figures in {OUT}")

# %% [markdown]
# ## The surrogate to benchmark
# From ``RIPPLE_MODEL``, or fitted to ``RIPPLE_STORE``, or to a fresh 80-point sweep at
# ``refine = 0.5`` (the design of notebook 02; ~20 s on 2 cores).

# %%
SPEC = "small"  # the built-in preset (study/presets/small.toml)
t0 = time.perf_counter()
model_path, store_path = os.environ.get("RIPPLE_MODEL"), os.environ.get("RIPPLE_STORE")
if model_path:
    model = load(model_path)
    store_path = model.provenance.get("store")
else:
    if not store_path:
        store_path = str(Path(tempfile.mkdtemp(prefix="ripple-nb03-")) / "train.zarr")
        # In a process of its own, as from a shell: Dask's local worker processes re-run the main
        # script when they start, and this file as a script has no main guard (notebook 02).
        args = ["sweep", "--preset", SPEC, "--store", store_path, "--workers", str(WORKERS)]
        print("$ ripple", shlex.join(args))
        proc = subprocess.run(
            [sys.executable, "-m", "study.cli", *args, "--no-progress"],
            capture_output=True,
            text=True,
        )
        print(proc.stdout + proc.stderr, end="")
        if proc.returncode not in (0, 1):  # 1: some points failed, stored as failed
            raise RuntimeError(f"ripple sweep exited with status {proc.returncode}")
    model = fit_store(store_path, n_restarts=3, cv_folds=0)
# The surrogate learns the BEM at its store's settings: held-out runs use the same ones.
if store_path and Path(store_path).exists():
    train_settings = Settings.from_dict(open_store(store_path, grid=False).attrs["settings"])
else:
    train_settings = Settings()
print(
    model, f"({time.perf_counter() - t0:.1f} s); training settings refine {train_settings.refine:g}"
)

# %% [markdown]
# ## 1. The work-precision chart

# %%
bench = acc.run_bench(small=SMALL, surrogate=model, log=print)
acc.write_csv(bench.rows, OUT / "work_precision.csv")
plots.plot_work_precision(bench, OUT / "work_precision.png")
print(acc.format_table(bench))
print(f"bench: {bench.wall_time_s:.1f} s")
show_image(OUT / "work_precision.png")

# %%
# Per scene: the cheapest rung of each model within 1% of the reference F_c ("model no more
# than a scene needs"); '-' where no rung gets there.
print(f"{'scene':<11}" + "".join(f"{m:>22}" for m in bench.models()))
for sc in dict.fromkeys(r.scene for r in bench.rows):
    cells = []
    for m in bench.models():
        ok = [
            r for r in bench.rows if r.scene == sc and r.model == m and r.err_pull_off_force < 0.01
        ]
        best = min(ok, key=lambda r: r.wall_time_s) if ok else None
        cells.append(f"{best.rung} {best.wall_time_s:.2g}s" if best else "-")
    print(f"{sc:<11}" + "".join(f"{c:>22}" for c in cells))

# %% [markdown]
# ## 2(a). Where the analytic model fails
# ``|F_c,Guduru - F_c,BEM| / F_c,BEM`` at ``mu = 1.6`` on a 5 x 4 grid (BEM at ``refine = 0.5``,
# whose own error, ~1%, is the floor of the colour scale).  Green: the monotonicity limits (12)
# ``xi2 = 3 pi beta / (4 xi1^2)`` for ``beta = -1`` and ``4.60334``; purple: the jump-to-contact
# limit (13) ``|xi2| = sqrt(3.0792 / xi1)``.  Crosses: the BEM's contact is partial.

# %%
t0 = time.perf_counter()
amap = fm.analytic_error_map(mu=1.6, settings=Settings(refine=0.5))
plots.plot_analytic_map(amap, path=OUT / "failure_analytic.png")
print(amap.table())
print(f"map (a): {time.perf_counter() - t0:.1f} s")
show_image(OUT / "failure_analytic.png")

# %%
for c in ("A2", "A3", "A4"):
    v = fm.analytic_verdict(seed_case(c), Settings(refine=0.5))
    print(f"{c}: {v.message}; flag {'consistent' if v.consistent else 'INCONSISTENT'} with the BEM")
valid_partial = amap.valid & amap.partial
print(
    f"{int(valid_partial.sum())} of {amap.valid.size} map points are flagged valid by (12)/(13) "
    f"but the BEM's contact is partial; their Guduru error: "
    f"{np.array2string(amap.rel_error[valid_partial], precision=2)}"
)

# %% [markdown]
# ## 2(b). Where the BEM needs refinement
# Relative change of ``F_c`` from ``refine = 0.5`` (the sweep presets' setting) and ``1`` (the
# automatic settings) to ``refine = 2``, over ``(mu, xi1)`` at ``xi2 = 0.1``; "UR": the run warned
# "under-resolved".  Right: the predicted cost of the automatic settings (a power law in mesh
# size, steps and mu fitted to these runs, extrapolated beyond them).

# %%
t0 = time.perf_counter()
if SMALL:
    rmap = fm.refinement_map(mu=(1.0, 2.0), xi1=(5.0, 20.0), xi2=0.1)
else:
    rmap = fm.refinement_map(mu=(1.0, 2.0, 3.0), xi1=(5.0, 20.0, 40.0), xi2=0.1)
fig = plots.plot_refinement_map(rmap, OUT / "failure_refinement.png")
plt.close(fig)
print(rmap.table())
print(
    f"needs refinement (refine 1 vs 2 > {fm.REFINE_TOL:g}):",
    rmap.needs_refinement(1.0).any(),
    f"; refine 0.5: {int(rmap.needs_refinement(0.5).sum())} of {rmap.fc[0.5].size} points",
)
print(f"map (b): {time.perf_counter() - t0:.1f} s")
show_image(OUT / "failure_refinement.png")

# %% [markdown]
# ## 2(c). The surrogate's held-out error against its uncertainty
# Scenes off the training grid (a scrambled Sobol set inside the training box, and two outside
# it), run with the BEM at the training settings.  ``z = ln(F_BEM / median) / sd_ln``: for a
# calibrated GP, |z| <= 1.96 for ~95% of the points inside the box.

# %%
(l1, h1), (l2, h2), (l3, h3) = (model.bounds[k] for k in ("xi1", "xi2", "mu"))
u = qmc.Sobol(3, scramble=True, seed=7).random_base2(3)
held = [
    Scene(float(l1 * (h1 / l1) ** a), float(l2 + b * (h2 - l2)), float(l3 + c * (h3 - l3)))
    for a, b, c in u
]
held += [Scene(2.0 * h1, 0.5 * (l2 + h2), 0.5 * (l3 + h3)), Scene(0.5 * (l1 + h1), -0.1, l3)]
hold = fm.surrogate_holdout(model, held, train_settings, log=print)
inside = ~hold.extrapolated
print(
    f"inside the box: |z| <= 1.96 for {100 * np.mean(np.abs(hold.z[inside]) <= 1.96):.0f}%, "
    f"median |error| {np.median(hold.rel_error[inside]):.3f}; extrapolated flagged: "
    f"{int(hold.extrapolated.sum())} of 2 outside"
)
fig, ax = plt.subplots(figsize=(5.5, 4.4))
plots.plot_surrogate_holdout(hold, ax)
fig.tight_layout()
fig.savefig(OUT / "failure_surrogate.png", dpi=90)
plt.close(fig)
show_image(OUT / "failure_surrogate.png")

# %%
# What the issue asks to hold, checked on this run.
rows = {(r.model, r.scene): r for r in bench.rows if r.model == "guduru"}
assert rows[("guduru", "A2")].err_pull_off_force < 0.05
assert rows[("guduru", "A4")].err_pull_off_force > 1.0
assert bool(hold.extrapolated[-2:].all()), "points outside the training box must be flagged"
