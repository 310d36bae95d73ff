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
# # Strengthening or weakening: the phase diagram from a sweep and its surrogate
#
# 1. Open a sweep store with xarray: ``STORE`` in the parameters cell below (``RIPPLE_STORE``
#    if set), else the finished demo's ``ripple-demo/demo.zarr`` where ``ripple demo`` left one;
#    otherwise build one with ``ripple sweep`` in a temporary folder (an 80-point grid at
#    ``refine = 0.5`` under ``RIPPLE_SMALL=1``, the ``demo`` preset otherwise).
# 2. Fit the GP surrogate to it (``study.surrogate.fit_store``), or load ``RIPPLE_MODEL``.
# 3. Draw the strengthening/weakening maps (``study.plots.plot_phase_diagram``), the surrogate's
#    uncertainty, and where ``refine`` (``study.surrogate.active``) would sample next.
# 4. F_c against the preload Δ_max for the seed's A2 and A3 ripples (``solver.run.run_point`` at
#    each Δ_max, beside Guduru's cycle): what a study with a ``delta_max`` axis would sweep.
#
# Units: ``xi1``, ``xi2``, ``mu`` dimensionless; ``F_c`` in ``3 pi R w``; the regime variable
# ``s = ln(F_c / F_c,smooth(mu))`` (``s > 0``: the ripples strengthen the contact).

# %%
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
from IPython.display import display
from matplotlib.lines import Line2D

from solver.params import BETA_STAR, seed_case
from solver.reference import analytic_cycle
from solver.run import run_point
from solver.settings import Settings
from study.phase import jump_curve, monotonicity_curve
from study.plots import plot_phase_diagram
from study.plots._axes import figure_legend_entries, plain_log_ticks
from study.plots._style import BEM_BOUNDARY, COND12, COND13, LABEL_12_HIGH, LABEL_13
from study.show import in_kernel, show_image, show_table
from study.store import open_store
from study.surrogate import fit_store, format_report, load
from study.surrogate.active import select_batch

SMALL = os.environ.get("RIPPLE_SMALL", "") not in ("", "0")
OUT = Path(os.environ.get("RIPPLE_OUT", "out/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
WORKERS = min(2, len(os.sched_getaffinity(0)))
print(f"small: {SMALL}, workers: {WORKERS}, figures in {OUT}")

# %% [markdown]
# ## The store

# %% tags=["parameters"]
# An existing store to read (None: RIPPLE_STORE, else the finished demo's, else a new sweep).
STORE = os.environ.get("RIPPLE_STORE")
#: The store `ripple demo` leaves (from the repository root): read, not swept again.
DEMO_STORE = Path("ripple-demo") / "demo.zarr"

# %%
# A grid spanning both regimes (see study/presets/small.toml for why xi1 needs 8 values).
SMALL_SPEC = "small"

store_path = STORE
if not store_path and not SMALL and (DEMO_STORE / "zarr.json").exists():
    store_path = str(DEMO_STORE)  # (under RIPPLE_SMALL the test's own small sweep runs)
if store_path:
    print("using the store", store_path)
else:
    tmp = tempfile.mkdtemp(prefix="ripple-nb02-")
    store_path = str(Path(tmp) / "study.zarr")
    # The sweep runs in a process of its own, as from a shell.  Dask's local worker processes
    # start by re-running the main script (Python's "spawn" start method): run as
    # `python notebooks/02_phase_diagram.py`, that is this file, whose cells cannot sit under an
    # `if __name__ == "__main__":` guard, and a cluster started from here fails ("Nanny failed to
    # start").  The CLI has the guard, so this cell works the same in Jupyter and as a script.
    args = ["sweep", "--preset", SMALL_SPEC if SMALL else "demo", "--store", store_path]
    args += ["--workers", str(WORKERS), "--no-progress"]
    print("$ ripple", shlex.join(args))
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "study.cli", *args], capture_output=True, text=True
    )
    print(proc.stdout + proc.stderr, end="")
    if proc.returncode not in (0, 1):  # 1: some points failed, stored as failed
        raise RuntimeError(f"ripple sweep exited with status {proc.returncode}")
    print(f"swept {store_path} in {time.perf_counter() - t0:.1f} s")

# %%
ds = open_store(store_path)
if in_kernel():
    display(ds)  # (xarray's own HTML view; a script prints its summary)
else:
    print(ds)

# %%
# Strengthening ratio F_c / F_c,smooth per point (the sweep's derived column).
flat = open_store(store_path, grid=False)
order = np.lexsort((flat["xi2"].values, flat["xi1"].values, flat["mu"].values))
rows = [
    (f"{float(flat['mu'][i]):.2g}", f"{float(flat['xi1'][i]):.3g}", f"{float(flat['xi2'][i]):.3g}",
     f"{float(flat['pull_off_force'][i]):.4f}", f"{float(flat['strengthening_ratio'][i]):.3f}",
     str(flat["status"].values[i]))
    for i in order
]  # fmt: skip
# the first rows; the whole table is `flat` (an xarray Dataset)
show_table(["mu", "xi1", "xi2", "F_c", "F_c / F_c,smooth", "status"], rows, head=8)
st = flat["status"].values
print(
    f"{(st == 'done').sum()} done, {(st == 'failed').sum()} failed, {(st == 'pending').sum()} pending"
)

# %% [markdown]
# ## The surrogate

# %%
model_path = os.environ.get("RIPPLE_MODEL")
t0 = time.perf_counter()
if model_path:
    model = load(model_path)
else:
    model = fit_store(store_path, n_restarts=3 if SMALL else 5, cv_folds=0 if SMALL else 5)
    model.save(OUT / "surrogate.json")
print(f"surrogate ready in {time.perf_counter() - t0:.1f} s")
print(format_report(model))

# %% [markdown]
# ## Strengthening / weakening maps
# Colour: ``F_c / F_c,smooth``; solid line: ``P(strengthening) = 0.5``, hatched: its 95% band;
# green: the monotonicity limits (12); purple: the jump-to-contact limit (13).

# %%
lo, hi = model.bounds["mu"]
mus = [lo, hi] if hi > lo else [lo]
path = plot_phase_diagram(model, OUT / "phase.png", mu_values=mus, n_grid=60 if SMALL else 160)
show_image(path)

# %% [markdown]
# ## Uncertainty, and where ``refine`` would sample next
# Left: the regime GP's standard deviation ``sigma_s`` (lowest along the grid's ξ1 columns, where
# the runs are: the vertical stripes are the design's, not the drawing's); right: ``P(strengthening)``.  Crosses: the
# next batch ``study.surrogate.active.select_batch`` picks (straddle ``1.96 sigma - |mean|`` with a quarter
# of max-variance picks), i.e. what ``ripple refine`` would run next, at any mu.

# %%
batch = select_batch(model, q=6, n_candidates=512 if SMALL else 4096, seed=0)
print("next batch (xi1, xi2, mu):")
print(np.array2string(batch, precision=3))

mu_mid = float(np.sqrt(lo * hi))
BOUNDARY = "P(strengthening) = 0.5"
b1, b2 = model.bounds["xi1"], model.bounds["xi2"]
x1 = np.geomspace(*b1, 80) if model.log_inputs["xi1"] else np.linspace(*b1, 80)
x2 = np.linspace(*b2, 80)
G1, G2 = np.meshgrid(x1, x2)
pred = model.predict(G1, G2, mu_mid)
fig, axes = plt.subplots(1, 2, figsize=(12, 5.6), sharey=True, layout="constrained")
for ax, field, title, cmap in (
    (axes[0], pred.s_std, "std of s = ln(F_c / F_c,smooth)", "viridis"),
    (axes[1], pred.p_strengthening, "P(strengthening)", "RdBu_r"),
):
    m = ax.pcolormesh(G1, G2, field, cmap=cmap, shading="auto")
    # under each panel, so that its label is not read as the next panel's y label
    fig.colorbar(m, ax=ax, location="bottom", shrink=0.8, label=title)
    cs = ax.contour(G1, G2, pred.p_strengthening, levels=[0.5], colors=BEM_BOUNDARY, linewidths=1.2)
    cs.set_label(BOUNDARY)
    X = model.X_raw
    ax.scatter(
        X[:, 0], X[:, 1], s=10, c="w", edgecolors="k", lw=0.5, label="BEM runs fitted (all μ)"
    )
    ax.scatter(
        batch[:, 0],
        batch[:, 1],
        marker="X",
        s=90,
        c="tab:orange",
        edgecolors="k",
        label="next batch of ripple refine (label: its μ)",
    )
    for x, y, mu_b in batch:
        # below the cross, on the side that keeps the label inside the panel
        right = x > np.sqrt(x1[0] * x1[-1]) if model.log_inputs["xi1"] else x > x1.mean()
        ax.annotate(
            f"μ={mu_b:.2f}",
            (x, y),
            textcoords="offset points",
            xytext=(-7, -11) if right else (7, -11),
            ha="right" if right else "left",
            fontsize=7,
            color="w" if ax is axes[0] else "k",
        )
    xs = x1[x1 > 0]
    ax.plot(xs, monotonicity_curve(xs, BETA_STAR), color=COND12, ls="--", lw=1, label=LABEL_12_HIGH)
    ax.plot(xs, jump_curve(xs), color=COND13, ls="-.", lw=1, label=LABEL_13)
    if model.log_inputs["xi1"]:
        ax.set_xscale("log")
    ax.set_xlim(x1[0], x1[-1])
    ax.set_ylim(x2[0], x2[-1])
    if model.log_inputs["xi1"]:
        plain_log_ticks(ax, "x")
    ax.set_xlabel("ξ1 (ripple wavenumber k c_r)")
    ax.set_title(f"{title} at μ = {mu_mid:.3g}", fontsize=10)
axes[0].set_ylabel("ξ2 (ripple amplitude 3πAR / 4c_r²)")
# one legend for both panels, above them: none of it over the data
handles, labels = figure_legend_entries(fig, {BOUNDARY: Line2D([], [], color=BEM_BOUNDARY, lw=1.2)})
fig.legend(handles, labels, loc="outside upper center", ncol=2, fontsize=8, frameon=False)
fig.savefig(OUT / "uncertainty.png", dpi=90)
plt.close(fig)
show_image(OUT / "uncertainty.png")

# %%
# The map must show both regimes on this design (xi2 up to 0.4 at xi1 up to 40).
ratio = flat["strengthening_ratio"].values
ratio = ratio[np.isfinite(ratio)]
print(f"measured ratio range: {ratio.min():.3f} .. {ratio.max():.3f}")
assert ratio.min() < 1.0 < ratio.max(), "both strengthening and weakening points expected"
assert batch.shape == (6, 3)

# %% [markdown]
# ## F_c against the preload Δ_max, for A2's and A3's ripples
# A study can take ``delta_max`` as an axis (``[axes] delta_max = ...``; the surrogate then has it
# as a fourth input, ``ripple query --delta-max``).  Here the seed's A2 and A3 scenes are run by
# ``solver.run.run_point`` at preloads from 0.003 to 3 (c_r²/R), beside Guduru's zero-range cycle
# (``solver.reference.analytic_cycle``) at the same Δ_max.

# %%
dms = np.geomspace(0.003, 3.0, 5 if SMALL else 9)
settings = Settings.from_dict({"refine": 0.5} if SMALL else {})
fc_dm = {}
fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
for name, color in (("A2", "tab:red"), ("A3", "tab:blue")):
    sc = seed_case(name)
    bem = [run_point(seed_case(name, delta_max=d), settings).pull_off_force for d in dms]
    gud = [analytic_cycle(sc.xi1, sc.xi2, d).pull_off_force for d in dms]
    fc_dm[name] = np.array(bem)
    ax.plot(dms, bem, "o-", color=color, label=f"{name} BEM (μ = {sc.mu:g})")
    ax.plot(dms, gud, "--", color=color, label=f"{name} Guduru (zero range)")
    print(f"{name}: F_c over Δ_max = {dms[0]:g}..{dms[-1]:g}: BEM {min(bem):.4f}..{max(bem):.4f}, "
          f"Guduru {min(gud):.4f}..{max(gud):.4f}")  # fmt: skip
ax.set_xscale("log")
ax.set_xlabel("Δ_max (deepest approach, c_r²/R)")
ax.set_ylabel("F_c (3πRw)")
ax.set_title("Pull-off against the preload, the seed's A2 and A3 ripples", fontsize=10)
ax.legend(fontsize=8)
fig.savefig(OUT / "pull_off_vs_delta_max.png", dpi=90)
plt.close(fig)
show_image(OUT / "pull_off_vs_delta_max.png")

# %%
# Measured: neither ripple's pull-off depends on the preload over this range (relative spread
# ~1e-4, the mesh's; Guduru's cycle: none): the contact that jumps in on approach already covers
# the lobe that sets F_c.  2e-3 leaves room for the coarse mesh of RIPPLE_SMALL.
for name, v in fc_dm.items():
    assert np.ptp(v) / v.mean() < 2e-3, (name, v)
