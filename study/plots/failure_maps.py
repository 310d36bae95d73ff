"""Where methods fail, drawn: the three maps of :mod:`study.failure_maps`.

Units contract: as in :mod:`study.failure_maps`: pull-off forces ``F_c`` in ``3 pi R w``, scenes
``(xi1, xi2, mu)`` dimensionless, errors and changes relative, predicted costs in seconds on one
thread.

(a) :func:`plot_analytic_map`: Guduru's relative F_c error over ``(xi1, xi2)`` with conditions
    (12) and (13) and the BEM's contact (partial or full) in every cell.
(b) :func:`plot_refinement_map`: the F_c change of each coarser ``refine`` against the finest over
    ``(mu, xi1)``, and the predicted cost of the automatic settings (:func:`study.failure_maps.cost_map`).
(c) :func:`plot_surrogate_holdout`: the surrogate's held-out error against its predicted std.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colors
from matplotlib.lines import Line2D

from solver.params import BETA_STAR
from study.failure_maps import (
    FULL_CONTACT,
    REFINE_TOL,
    AnalyticMap,
    Holdout,
    RefinementMap,
    cost_map,
)
from study.phase import jump_curve, monotonicity_curve
from study.plots._axes import cell_edges, figure_legend_entries, plain_log_ticks, plt
from study.plots._style import (
    COND12,
    COND13,
    GUDURU_HOLDS,
    HALO,
    LABEL_12_HIGH,
    LABEL_12_LOW,
    LABEL_13,
)

__all__ = ["plot_analytic_map", "plot_refinement_map", "plot_surrogate_holdout"]

#: Below ~1% the coarse BEM's own error (refine 0.5: 1-3%) dominates: the colour is floored there.
ANALYTIC_ERROR_FLOOR = 1e-2
#: The refinement map's colour range of relative F_c changes.
CHANGE_RANGE = (1e-5, 1e-1)


def plot_analytic_map(
    m: AnalyticMap,
    ax=None,
    path: str | Path | None = None,
    *,
    dpi: int = 100,
    tag: str = "",
):
    """Draw map (a): Guduru's relative F_c error against the BEM, with conditions (12), (13).

    Cells are coloured by the error (log scale, floored at 1%) and labelled with it; ``x`` marks a
    cell where the BEM's contact is partial, ``o`` one where it is full; the lines are the
    monotonicity limits ``beta = -1``, ``beta*`` (12) and Johnson's jump-to-contact limit (13).

    Parameters
    ----------
    m : study.failure_maps.AnalyticMap
    ax : matplotlib.axes.Axes, optional
        Where to draw (default: a new 6.4 x 5.6 inch figure).
    path : str or Path, optional
        Also write the figure there (a figure made here is then closed).
    dpi : int
    tag : str
        A panel tag for the title (``"(a)"`` beside maps (b) and (c)); none alone.

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    A made-up 2 x 2 map (:func:`study.failure_maps.analytic_error_map` computes real ones): Guduru
    10% high everywhere, the BEM's contact full at xi1 = 4 and partial at xi1 = 8:

    >>> import tempfile
    >>> from study.failure_maps import AnalyticMap
    >>> from study.plots.failure_maps import plot_analytic_map
    >>> one = np.ones((2, 2))
    >>> m = AnalyticMap(1.0, np.array([4.0, 8.0]), np.array([0.05, 0.1]), 0.6 * one, 0.66 * one, 0.1 * one, 0.1 * one, np.array([[1.0, 0.5], [1.0, 0.5]]), one > 0, one > 0, one > 0, 0.1 * one)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     ax = plot_analytic_map(m, path=Path(tmp) / "a.png", dpi=30)
    ...     (Path(tmp) / "a.png").exists()
    True
    >>> [c.get_label() for c in ax.collections[1:3]]  # after the colour mesh: partial, full cells
    ['BEM contact fraction < 0.9 (partial)', 'BEM full contact']
    """
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6.4, 5.6))
    else:
        fig = ax.figure
    err = np.maximum(m.rel_error, ANALYTIC_ERROR_FLOOR)
    e1, e2 = cell_edges(m.xi1, True), cell_edges(m.xi2, False)
    norm = colors.LogNorm(ANALYTIC_ERROR_FLOOR, max(10.0, err.max()))
    cmap = plt.get_cmap("magma_r")
    mesh = ax.pcolormesh(e1, e2, err, cmap=cmap, norm=norm)
    fig.colorbar(mesh, ax=ax, label="|F_c,Guduru − F_c,BEM| / F_c,BEM")
    G1, G2 = np.meshgrid(m.xi1, m.xi2)
    part = m.partial
    ax.scatter(
        G1[part],
        G2[part],
        marker="x",
        c="tab:cyan",
        s=40,
        lw=1.6,
        label=f"BEM contact fraction < {FULL_CONTACT:g} (partial)",
    )
    ax.scatter(
        G1[~part],
        G2[~part],
        marker="o",
        facecolors="none",
        edgecolors="tab:cyan",
        s=40,
        lw=1.4,
        label="BEM full contact",
    )
    for i in range(m.xi2.size):
        for j in range(m.xi1.size):
            # white on the dark cells, black on the light ones (the colour's luminance)
            r, g, b, _ = cmap(norm(err[i, j]))
            dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
            ax.annotate(
                f"{m.rel_error[i, j]:.2g}",
                (m.xi1[j], m.xi2[i]),
                textcoords="offset points",
                xytext=(0, 9),
                ha="center",
                fontsize=7,
                color="w" if dark else "k",
            )
    xs = np.geomspace(e1[0], e1[-1], 300)
    for beta, ls, lab in ((-1.0, "-", LABEL_12_LOW), (BETA_STAR, "--", LABEL_12_HIGH)):
        ax.plot(xs, monotonicity_curve(xs, beta), color=COND12, lw=1.6, ls=ls, label=lab,
                path_effects=HALO)  # fmt: skip
    j = jump_curve(xs)
    ax.plot(xs, j, color=COND13, lw=1.6, ls="-.", label=LABEL_13, path_effects=HALO)
    ax.plot(xs, -j, color=COND13, lw=1.6, ls="-.", path_effects=HALO)
    ax.set_xscale("log")
    ax.set_xlim(e1[0], e1[-1])
    ax.set_ylim(e2[0], e2[-1])
    ax.set_xlabel("ξ1 = k c_r")
    ax.set_ylabel("ξ2 = 3πAR / (4 c_r²)")
    ax.set_title(
        (f"{tag} " if tag else "") + f"Guduru's F_c error against the BEM (μ = {m.mu:g}, refine "
        f"{m.settings.get('refine', 1):g})\n{GUDURU_HOLDS}",
        fontsize=10,
    )
    plain_log_ticks(ax, "x")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    if own:  # (the legend below the axes needs the room)
        fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=dpi)
        if own:
            plt.close(fig)
    return ax


def plot_refinement_map(
    m: RefinementMap,
    path: str | Path | None = None,
    *,
    cost_mu: Sequence[float] | None = None,
    cost_xi1: Sequence[float] | None = None,
    dpi: int = 100,
):
    """Draw map (b): the F_c change of each coarser level against the finest, and the predicted
    cost of the automatic settings over a wider ``(mu, xi1)`` range (dashed red: where refine 2
    would be refused by ``max_nodes``).

    Parameters
    ----------
    m : study.failure_maps.RefinementMap
    path : str or Path, optional
        Also write the figure there.
    cost_mu, cost_xi1 : sequence of float, optional
        The cost panel's grid (:func:`study.failure_maps.cost_map`'s defaults otherwise).
    dpi : int

    Returns
    -------
    matplotlib.figure.Figure
        One panel per coarser level, then the cost panel; the caller closes it.

    Examples
    --------
    A made-up 2 x 2 map at refine 0.5 and 1 (:func:`study.failure_maps.refinement_map` runs real
    ones) with a stated cost model, its cost panel on a 2 x 2 grid:

    >>> from study.failure_maps import RefinementMap
    >>> from study.failure_maps.resolution import CostModel
    >>> from study.plots.failure_maps import plot_refinement_map, plt
    >>> fc = {0.5: np.full((2, 2), 0.61), 1.0: np.full((2, 2), 0.6)}
    >>> zero = {r: np.zeros((2, 2)) for r in fc}
    >>> cost = CostModel(a=1e-6, p=2.0, q=1.0, n_fit=3, rms_log_error=0.0)
    >>> m = RefinementMap(np.array([1.0, 2.0]), np.array([4.0, 8.0]), 0.05, (0.5, 1.0), fc, fc, zero, zero, zero, {r: z > 0 for r, z in zero.items()}, cost)
    >>> fig = plot_refinement_map(m, cost_mu=[1.0, 2.0], cost_xi1=[4.0, 8.0])
    >>> fig.axes[0].get_title()  # then the cost panel and the two colour bars
    '|ΔF_c| / F_c, refine 0.5 against 1 (ξ2 = 0.05)'
    >>> plt.close(fig)
    """
    levels = m.refines[:-1]
    fig, axes = plt.subplots(1, len(levels) + 1, figsize=(4.8 * (len(levels) + 1), 4.6))
    norm = colors.LogNorm(*CHANGE_RANGE)
    e1, em = cell_edges(m.xi1, True), cell_edges(m.mu, True)
    for ax, r in zip(axes, levels, strict=False):
        change = m.change(r)
        ch = np.maximum(change, CHANGE_RANGE[0])
        mesh = ax.pcolormesh(e1, em, ch, cmap="viridis", norm=norm)
        for i in range(m.mu.size):
            for j in range(m.xi1.size):
                ax.annotate(
                    f"{change[i, j]:.1e}\n{m.wall_time_s[r][i, j]:.2g} s"
                    + ("\nUR" if m.under_resolved[r][i, j] else ""),
                    (m.xi1[j], m.mu[i]),
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="w" if ch[i, j] < 3e-3 else "k",
                    fontweight="bold" if change[i, j] > REFINE_TOL else None,
                )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ξ1")
        ax.set_ylabel("μ")
        plain_log_ticks(ax)
        ax.set_title(
            f"|ΔF_c| / F_c, refine {r:g} against {m.reference:g} (ξ2 = {m.xi2:g})", fontsize=10
        )
        fig.colorbar(mesh, ax=ax, label="relative change of F_c")
    ax = axes[-1]
    if m.cost is not None:
        c = cost_map(m, cost_mu, cost_xi1)
        cm = ax.pcolormesh(
            c.xi1, c.mu, c.seconds, cmap="cividis", norm=colors.LogNorm(), shading="auto"
        )
        cs = ax.contour(
            c.xi1, c.mu, c.seconds, levels=[0.3, 1, 3, 10, 30, 100], colors="w", linewidths=0.7
        )
        ax.clabel(cs, fmt="%g s", fontsize=7)
        if c.refine2_refused.any():
            cs = ax.contour(
                c.xi1,
                c.mu,
                c.refine2_refused.astype(float),
                levels=[0.5],
                colors="r",
                linestyles="--",
            )
            cs.set_label("refine 2 > max_nodes")
        fig.colorbar(cm, ax=ax, label="predicted s (refine 1)")
        G1, G2 = np.meshgrid(m.xi1, m.mu)
        ax.scatter(G1, G2, c="r", s=12, label="measured runs (the model's fit)")
        handles, labels = figure_legend_entries(
            fig, {"refine 2 > max_nodes": Line2D([], [], color="r", ls="--")}
        )
        ax.legend(handles, labels, fontsize=7, loc="lower left")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ξ1")
        ax.set_ylabel("μ")
        plain_log_ticks(ax)
        ax.set_title(f"predicted cost of refine 1 (extrapolated)\n{m.cost}", fontsize=8, wrap=True)
    # what the cells' text means, once for the figure
    fig.text(
        0.01, 0.01,
        "In each cell: the relative change of F_c, the run's wall time; UR: the run warned that it "
        f"is under-resolved; bold: a change above {REFINE_TOL:g}.",
        fontsize=8, ha="left", va="bottom",
    )  # fmt: skip
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def plot_surrogate_holdout(h: Holdout, ax=None):
    """Map (c): held-out |error| against predicted std (log-log); z = ±1, ±2 as guides.

    Parameters
    ----------
    h : study.failure_maps.Holdout
    ax : matplotlib.axes.Axes, optional
        Where to draw (default: a new 5 x 4.2 inch figure).

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    Two held-out scenes (the second extrapolated, so left out of the coverage in the title):

    >>> from study.failure_maps import Holdout
    >>> from study.plots.failure_maps import plot_surrogate_holdout, plt
    >>> h = Holdout(*(np.array([1.0, 1.0]),) * 3, np.array([0.5, 0.5]), np.array([0.55, 0.5]), np.array([0.1, 0.1]), np.array([0.5, 3.0]), np.array([False, True]))
    >>> ax = plot_surrogate_holdout(h)
    >>> ax.get_title(), [c.get_label() for c in ax.collections]
    ('(c) surrogate held-out: 100% within |z| ≤ 1.96', ['inside training box', 'extrapolated'])
    >>> plt.close(ax.figure)
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 4.2))
    err = np.abs(h.fc_mean - h.fc_bem)
    inside = ~h.extrapolated
    ax.scatter(h.fc_std[inside], err[inside], c="tab:purple", label="inside training box")
    if h.extrapolated.any():
        ax.scatter(h.fc_std[~inside], err[~inside], c="tab:red", marker="^", label="extrapolated")
    lo = min(float(np.min(h.fc_std)), float(np.min(err[err > 0], initial=1.0))) * 0.5
    hi = max(float(np.max(h.fc_std)), float(np.max(err))) * 2
    s = np.geomspace(lo, hi, 10)
    for k, ls in ((1, "-"), (2, "--")):
        ax.plot(s, k * s, color="0.4", ls=ls, lw=0.8, label=f"|error| = {k} std")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("predicted std of F_c [3πRw]")
    ax.set_ylabel("|F_c,GP − F_c,BEM| [3πRw]")
    ax.set_title(
        f"(c) surrogate held-out: {100 * h.coverage():.0f}% within |z| ≤ 1.96", fontsize=10
    )
    ax.legend(fontsize=7)
    return ax
