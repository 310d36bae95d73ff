"""Phase diagrams of the surrogate, drawn: strengthening vs weakening over (xi1, xi2) at fixed mu.

Units contract: ``xi1``, ``xi2`` and ``mu`` are dimensionless (Guduru units); the colour is the
strengthening ratio ``F_c / F_c,smooth(mu)`` (dimensionless, > 1: the ripple strengthens).

Each panel shows, at one ``mu`` (the numbers: :func:`study.phase.phase_panels`):

* the surrogate's ``F_c / F_c,smooth = exp(mean_s)`` on a diverging log colour scale centred at 1
  (geometrically symmetric limits, so halving and doubling get equal contrast);
* the boundary ``P(strengthening) = 0.5`` (solid) and its 95% band ``P = 0.025 / 0.975`` (shaded,
  dashed edges);
* the monotonicity limits (12) and Johnson's jump-to-contact limit (13)
  (:func:`study.phase.monotonicity_curve`, :func:`study.phase.jump_curve`);
* the training points whose ``mu`` lies near the panel's;
* optionally (``guduru=``) Guduru's zero-range boundary, his displacement-controlled ``F_c = 1/2``,
  with the region where his full-contact solution is invalid hatched
  (:func:`draw_guduru_boundary`; the field from :func:`study.phase.guduru_field_for`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib
import numpy as np
from matplotlib import colors, patheffects
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from solver.params import BETA_STAR
from study.phase import jump_curve, monotonicity_curve, phase_panels
from study.plots._axes import plain_log_ticks, plt
from study.surrogate.surface import figure_title

if TYPE_CHECKING:
    from study.surrogate import Surrogate

__all__ = [
    "GUDURU_COLOR",
    "GUDURU_INVALID_HATCH",
    "draw_guduru_boundary",
    "phase_figure",
    "plot_phase_diagram",
]

#: Guduru's boundary: a gold line with a black edge, visible on both ends of the diverging map.
GUDURU_COLOR = "gold"
#: Hatch of the region where Guduru's full-contact solution does not apply.
GUDURU_INVALID_HATCH = "////"


def draw_guduru_boundary(ax, regime) -> dict:
    """Draw Guduru's ``F_c = 1/2`` boundary on ``ax`` and hatch where his solution is invalid.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    regime : study.guduru_regime.GuduruRegime

    Returns
    -------
    dict
        ``"valid"``: the contour set of the boundary where Guduru's solution applies (solid);
        ``"invalid"``: the same level where it does not (dotted); ``"hatch"``: the filled contour
        set hatching the invalid region (None if the whole grid is valid).
    """
    G1, G2 = np.meshgrid(regime.xi1, regime.xi2)
    s = np.ma.masked_invalid(regime.s)
    edge = [patheffects.withStroke(linewidth=3.2, foreground="k")]
    # Solid where the theory holds, dotted where it is computed but does not describe the physics.
    valid = ax.contour(
        G1, G2, np.ma.masked_where(~regime.valid, s), levels=[0.0], colors=GUDURU_COLOR,
        linewidths=1.8, zorder=4,
    )  # fmt: skip
    invalid = ax.contour(
        G1, G2, np.ma.masked_where(regime.valid, s), levels=[0.0], colors=GUDURU_COLOR,
        linewidths=1.4, linestyles=":", zorder=4,
    )  # fmt: skip
    for cs in (valid, invalid):
        cs.set_path_effects(edge)
    hatch = None
    if not regime.valid.all():
        with matplotlib.rc_context({"hatch.linewidth": 0.6, "hatch.color": "0.25"}):
            hatch = ax.contourf(
                G1, G2, (~regime.valid).astype(float), levels=[0.5, 1.5], colors="none",
                hatches=[GUDURU_INVALID_HATCH], zorder=3,
            )  # fmt: skip
    return {"valid": valid, "invalid": invalid, "hatch": hatch}


def plot_phase_diagram(
    model: Surrogate,
    out: str | Path,
    mu_values: Sequence[float] | None = None,
    *,
    n_grid: int = 160,
    dpi: int = 120,
    near: float = 0.1,
    guduru=None,
    delta_max: float | None = None,
) -> Path:
    """Draw one panel per ``mu`` and save a PNG (see :func:`phase_figure` for the arguments).

    Returns
    -------
    Path
    """
    fig = phase_figure(
        model, mu_values, n_grid=n_grid, near=near, guduru=guduru, delta_max=delta_max
    )
    out = Path(out)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def phase_figure(
    model: Surrogate,
    mu_values: Sequence[float] | None = None,
    *,
    n_grid: int = 160,
    near: float = 0.1,
    guduru=None,
    delta_max: float | None = None,
):
    """The phase-diagram figure, one panel per ``mu``.

    Parameters
    ----------
    model : Surrogate
    mu_values : sequence of float, optional
        The panels' mu (default: three values inside the training range).
    n_grid : int
        Grid points per axis of the xi1-xi2 map.
    near : float
        Training points with ``|u_mu - u_mu(panel)| <= near`` (unit-cube mu) are drawn.
    guduru : study.guduru_regime.GuduruRegime, optional
        Guduru's regime field (e.g. from :func:`study.phase.guduru_field_for`): its
        ``F_c = 1/2`` boundary and invalid region are drawn over every panel (the field does not
        depend on mu).
    delta_max : float, optional
        For a model with a delta_max input: the panels' delta_max (default: the middle of its
        range; :func:`study.phase.panel_delta_max`).

    Returns
    -------
    matplotlib.figure.Figure
        The caller saves and closes it.
    """
    panels = phase_panels(model, mu_values, n_grid=n_grid, near=near, delta_max=delta_max)
    ratios = [p.ratio for p in panels]
    # One colour scale for all panels, geometrically symmetric about 1.
    r = max(float(np.max(np.abs(np.log(q)))) for q in ratios)
    r = max(r, 1e-3)
    norm = colors.LogNorm(vmin=math.exp(-r), vmax=math.exp(r))

    n = len(panels)
    # Layout in inches: panels 4.6 wide, a legend below whose rows depend on the figure width.
    width = max(4.6 * n + 1.2, 7.0)
    n_labels = 7 + (3 if guduru is not None else 0)
    # the Guduru entries are long: two columns keep a one-panel legend inside the figure
    ncol = 6 if n > 1 else (2 if guduru is not None else 3)
    bottom_in = 0.8 + 0.22 * math.ceil(n_labels / ncol)
    poor = (model.quality or {}).get("verdict") == "poor"
    # a second title line for Guduru's overlay, another for a poor fit's warning
    top_in = 0.7 + (0.25 if guduru is not None else 0.0) + (0.25 if poor else 0.0)
    height = 3.4 + bottom_in + top_in
    fig, axes = plt.subplots(1, n, figsize=(width, height), squeeze=False, sharey=True)
    axes = axes[0]
    mesh = None
    for ax, p in zip(axes, panels, strict=True):
        G1, G2 = np.meshgrid(p.xi1, p.xi2)
        x1, x2 = p.xi1, p.xi2
        mesh = ax.pcolormesh(G1, G2, p.ratio, cmap="RdBu_r", norm=norm, shading="auto")
        P = p.p_strengthening
        with matplotlib.rc_context({"hatch.linewidth": 0.5, "hatch.color": "0.35"}):
            ax.contourf(G1, G2, P, levels=[0.025, 0.975], colors="none", hatches=["...."])
        ax.contour(G1, G2, P, levels=[0.025, 0.975], colors="k", linewidths=0.7, linestyles="--")
        ax.contour(G1, G2, P, levels=[0.5], colors="k", linewidths=1.6)
        if guduru is not None:
            draw_guduru_boundary(ax, guduru)
        xs = np.geomspace(x1[0], x1[-1], 400) if p.log_xi1 else x1
        xs = xs[xs > 0]
        ylo, yhi = x2[0], x2[-1]
        for beta, lab, ls in ((-1.0, "β = −1", "-"), (BETA_STAR, "β = β* = 4.603", "--")):
            c = monotonicity_curve(xs, beta)
            vis = "" if np.any((c >= ylo) & (c <= yhi)) else " (outside view)"
            ax.plot(xs, c, color="tab:green", lw=1.3, ls=ls, label=f"(12) {lab}{vis}")
        j = jump_curve(xs)
        vis = "" if np.any(j <= max(abs(ylo), abs(yhi))) else " (outside view)"
        ax.plot(xs, j, color="tab:purple", lw=1.3, ls="-.", label=f"(13) ξ1 ξ2² = 16/3^1.5{vis}")
        ax.plot(xs, -j, color="tab:purple", lw=1.3, ls="-.")
        if p.train_xi1.size:
            ax.scatter(
                p.train_xi1,
                p.train_xi2,
                s=12,
                c="k",
                marker="o",
                edgecolors="w",
                linewidths=0.5,
                label="training (μ nearby)",
                zorder=5,
            )
        ax.set_xlim(x1[0], x1[-1])
        ax.set_ylim(x2[0], x2[-1])
        if p.log_xi1:
            ax.set_xscale("log")
            # plain numbers at 1-2-5 steps: the default minor labels of a short decade overlap
            plain_log_ticks(ax, "x")
        dm_text = "" if p.delta_max is None else f", Δ_max = {p.delta_max:.3g}"
        ax.set_title(f"μ = {p.mu:.3g}{dm_text}" + ("  (extrapolated μ)" if p.extrapolated else ""))
        ax.set_xlabel("ξ1 (ripple wavenumber k c_r)")
    axes[0].set_ylabel("ξ2 (ripple amplitude 3πAR / 4c_r²)")
    # Legend entries for the contours, which have no artist labels of their own.
    handles, labels = axes[0].get_legend_handles_labels()
    handles += [
        Line2D([], [], color="k", lw=1.6),
        Patch(facecolor="none", edgecolor="k", hatch="....", ls="--"),
    ]
    labels += ["BEM (GP): P(strengthening) = 0.5", "0.025 < P < 0.975"]
    if guduru is not None:
        edge = [patheffects.withStroke(linewidth=3.2, foreground="k")]
        handles += [
            Line2D([], [], color=GUDURU_COLOR, lw=1.8, path_effects=edge),
            Line2D([], [], color=GUDURU_COLOR, lw=1.4, ls=":", path_effects=edge),
            Patch(facecolor="none", edgecolor="0.25", hatch=GUDURU_INVALID_HATCH),
        ]
        labels += [
            "Guduru (JKR limit): F_c = 1/2",
            "Guduru's F_c = 1/2 where his solution is invalid",
            "Guduru invalid: neither (12) nor (13)",
        ]
    fig.legend(
        handles,
        labels,
        loc="lower center",
        ncol=ncol,
        fontsize=8,
        frameon=False,
    )
    head = figure_title(getattr(model, "surface", None))  # (the model's surface, format 5)
    title = f"{head}: strengthening (red) vs weakening (blue), GP surrogate"
    if guduru is not None:
        title += f"\nover Guduru's zero-range boundary (Δ_max = {guduru.delta_max:g})"
    poor = (model.quality or {}).get("verdict") == "poor"
    if poor:  # a poor fit says so on the figure too, not only on the command line
        title += "\nWARNING: a poor fit (ripple fit's verdict): do not trust this map"
    fig.suptitle(title, color="firebrick" if poor else "black")
    right = 1.0 - 1.1 / width
    bottom, top = bottom_in / height, 1.0 - top_in / height
    fig.subplots_adjust(bottom=bottom, top=top, left=0.9 / width, right=right, wspace=0.08)
    # Own axes for the colour bar, so that it never overlaps the last panel.
    cax = fig.add_axes((right + 0.15 / width, bottom, 0.18 / width, top - bottom))
    cb = fig.colorbar(mesh, cax=cax)
    # Past a factor ~2 either way (the JKR side reaches 3.6) the fine ticks near 1 would overlap.
    fine = (0.5, 0.67, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0)
    coarse = (0.25, 0.33, 0.5, 0.67, 1.0, 1.5, 2.0, 3.0, 4.0)
    ticks = [t for t in (fine if r <= math.log(2.2) else coarse) if norm.vmin <= t <= norm.vmax]
    cb.set_ticks(ticks)
    cb.set_ticklabels([f"{t:g}" for t in ticks])
    cb.minorticks_off()
    cb.set_label("F_c / F_c,smooth(μ)  (BEM, GP)")
    return fig
