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
# # The seed's three cases: A2, A3 and A4
#
# The appendix of the seed paper simulates a rigid sphere on a concentrically rippled elastic
# half-space for three sets of material groups ``(a1, a2, a3, mu)``:
#
# * **A2** satisfies the monotonicity condition (12): one contact disc, the BEM follows Guduru's
#   folded curve, and the pull-off force exceeds the smooth sphere's 0.5 (Guduru: 0.66).
# * **A3** fails (12) but satisfies the jump-to-contact condition (13): the troughs jump into
#   contact, pull-off slightly increased to 0.55.
# * **A4** fails both: partial (ring) contact, Guduru's solution is not valid, and the pull-off
#   force *drops* to 0.31.
#
# For each: (a) the ripple ``U_w`` and the initial gap ``U_0``, (b) ``F``–``Delta`` with Guduru's
# curve and Kesari's envelope, (c) pressure distributions at the seed's ``D`` values, and a table of
# ``F_c`` against the seed's numbers.
#
# Units: ``F = f / (3 pi R w)`` (compressive positive), ``Delta = alpha R / c_r^2``, ``W_d`` in
# ``3 pi w c_r^2``; gap and ripple in ``eps`` on ``rho = r / sqrt(R eps)``; pressure
# ``P = p / (8 w / 3 eps)``.  ``RIPPLE_SMALL=1`` runs the BEM at ``refine = 0.7`` (CI); the
# default is the automatic resolution.

# %%
import os
import time
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt
import numpy as np

from solver.params import SEED_CASES, seed_case
from solver.reference import analytic_cycle, guduru_validity
from solver.run import run_point
from solver.settings import Settings
from solver.surface import initial_gap, ripple_surface
from study.plots import plot_force_curve, plot_pressures
from study.show import show_image

SMALL = os.environ.get("RIPPLE_SMALL", "") not in ("", "0")
REFINE = 0.7 if SMALL else 1.0
OUT = Path(os.environ.get("RIPPLE_OUT", "out/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
CASES = ("A2", "A3", "A4")
print(f"small: {SMALL}, refine {REFINE}, figures in {OUT}")

# %% [markdown]
# ## The scenes
# The seed gives ``(a1, a2, a3, mu)``; the package converts them to ``(xi1, xi2, mu)`` and checks
# conditions (12) and (13).

# %%
scenes = {c: seed_case(c) for c in CASES}
for c, sc in scenes.items():
    v = guduru_validity(sc.xi1, sc.xi2)
    print(f"{c}: a = {SEED_CASES[c]['a']}, xi1 = {sc.xi1:.4g}, xi2 = {sc.xi2:.4g}, mu = {sc.mu:g}")
    print(
        f"    beta = {v.monotonicity.value:.3g} ((12) {'holds' if v.monotonicity.holds else 'fails'}), "
        f"alpha_J = {v.jump_to_contact.value:.3g} ((13) {'holds' if v.jump_to_contact.holds else 'fails'})"
        f" -> Guduru {'valid' if v.valid else 'NOT valid'}"
    )

# %% [markdown]
# ## Fig. (a): the rippled surface ``U_w`` and the initial gap ``U_0``

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
for ax, (c, sc) in zip(axes, scenes.items(), strict=True):
    rho = np.linspace(0.0, 2.0 * sc.c_r, 1500)
    ax.plot(rho, ripple_surface(sc, rho), label="ripple $U_w$ (A7)")
    ax.plot(rho, initial_gap(sc, rho), label="initial gap $U_0$ at D = 0")
    ax.set_xlabel(r"$\rho = r/\sqrt{R\epsilon}$")
    ax.set_ylabel(r"[$\epsilon$]")
    ax.set_title(
        f"{c}: $A/\\epsilon$ = {sc.a_hat:.3g}, wavelength {sc.wavelength:.3g}", fontsize=10
    )
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "seed_a.png", dpi=90)
plt.close(fig)
show_image(OUT / "seed_a.png")

# %% [markdown]
# ## The BEM runs
# Each run records the pressure distribution at the seed's ``D`` values (A2(c), A3(c)).

# %%
results = {}
for c, sc in scenes.items():
    t0 = time.perf_counter()
    results[c] = run_point(sc, Settings(refine=REFINE, pressure_at=SEED_CASES[c]["pressure_d"]))
    r = results[c]
    print(
        f"{c}: {r.status}, F_c = {r.pull_off_force:.4f}, W_d = {r.dissipated_energy:.4f}, "
        f"{r.n_jumps} jumps, {r.resolution['n_nodes']} annuli, {time.perf_counter() - t0:.1f} s"
    )
    for w in r.warnings:
        print("    warning:", w)

# %% [markdown]
# ## Fig. (b): ``F``–``Delta`` with Guduru's curve and Kesari's envelope
# Red dots: the states whose pressures are drawn in (c).

# %%
fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
for ax, (c, r) in zip(axes, results.items(), strict=True):
    plot_force_curve(ax, r)
    ax.set_title(f"{c}: " + ax.get_title(), fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "seed_b.png", dpi=90)
plt.close(fig)
show_image(OUT / "seed_b.png")

# %% [markdown]
# ## Fig. (c): pressure distributions at the seed's ``D``
# A2 at ``D = -2, -1, 1, 2`` (``Delta = -0.54 ... 0.54``): at ``D = -2`` approach and retraction
# differ (two coexisting equilibria).  A3 at ``D = -4.46, -3.24, -2.03``: the troughs jump in.
# The seed shows no pressure figure for A4.

# %%
with_p = [c for c in CASES if results[c].pressures]
fig, axes = plt.subplots(1, len(with_p), figsize=(6.5 * len(with_p), 4.2), squeeze=False)
for ax, c in zip(axes[0], with_p, strict=True):
    plot_pressures(ax, results[c])
    ax.set_title(f"{c} (mu = {results[c].mu:g})", fontsize=10)
fig.tight_layout()
fig.savefig(OUT / "seed_c.png", dpi=90)
plt.close(fig)
show_image(OUT / "seed_c.png")

# %% [markdown]
# ## Pull-off forces against the seed
# Guduru's value is the displacement-controlled cycle on his folded curve (zero-range adhesion).

# %%
seed_text = {"A2": "> 0.5 (Guduru ~0.66)", "A3": "0.55", "A4": "0.31"}
print(f"{'case':<5} {'F_c BEM':>8} {'seed':>22} {'Guduru':>8} {'Guduru valid':>13} {'W_d BEM':>8}")
table = []
for c in CASES:
    r, sc = results[c], scenes[c]
    cyc = analytic_cycle(sc.xi1, sc.xi2, sc.delta_max)
    table.append((c, r.pull_off_force, cyc.pull_off_force, cyc.validity.valid))
    print(
        f"{c:<5} {r.pull_off_force:8.3f} {seed_text[c]:>22} {cyc.pull_off_force:8.3f} "
        f"{cyc.validity.valid!s:>13} {r.dissipated_energy:8.4f}"
    )

# %%
# The seed's statements, checked (tolerance: the seed quotes two digits).
fc = {c: results[c].pull_off_force for c in CASES}
assert fc["A2"] > 0.5, "A2 strengthens"
assert abs(fc["A3"] - 0.55) < 0.015, fc["A3"]
assert abs(fc["A4"] - 0.31) < 0.015, fc["A4"]
print("seed values reproduced:", {c: round(v, 3) for c, v in fc.items()})
