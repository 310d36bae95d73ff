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
from matplotlib import colors
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from solver.params import BETA_STAR
from study.phase import jump_curve, monotonicity_curve, phase_panels
from study.plots._axes import figure_legend_entries, plain_log_ticks, plt
from study.plots._style import (
    BEM_BOUNDARY,
    COND12,
    COND13,
    GUDURU,
    GUDURU_HALO,
    GUDURU_HOLDS,
    GUDURU_LW,
    LABEL_12_HIGH,
    LABEL_12_LOW,
    LABEL_13,
    TRAINING,
)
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

#: Guduru's boundary: the palette's Guduru colour with a white halo, visible on both ends of the
#: diverging map and not to be taken for the BEM's black line.
GUDURU_COLOR = GUDURU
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

    Examples
    --------
    On a 3 x 3 grid whose corner (xi1 = 40, xi2 = 0.3) is outside both (12) and (13):

    >>> from study.guduru_regime import guduru_regime
    >>> from study.plots.phase import draw_guduru_boundary, plt
    >>> regime = guduru_regime([2.0, 10.0, 40.0], [0.0, 0.1, 0.3])
    >>> bool(regime.valid.all())
    False
    >>> fig, ax = plt.subplots()
    >>> drawn = draw_guduru_boundary(ax, regime)
    >>> sorted(drawn), drawn["hatch"] is not None
    (['hatch', 'invalid', 'valid'], True)
    >>> plt.close(fig)
    """
    # xi2 = 0 is the smooth sphere, where s = 0 by definition: a contour of s = 0 would run along
    # the axis there and read as a boundary; the map's boundary starts at the first ripple
    rows = np.asarray(regime.xi2) != 0.0
    G1, G2 = np.meshgrid(regime.xi1, np.asarray(regime.xi2)[rows])
    s = np.ma.masked_invalid(np.asarray(regime.s)[rows])
    ok = np.asarray(regime.valid)[rows]
    # Solid where the theory holds, dotted where it is computed but does not describe the physics.
    # (under the BEM's line, zorder 2: see the palette's GUDURU_HALO)
    valid = ax.contour(
        G1, G2, np.ma.masked_where(~ok, s), levels=[0.0], colors=GUDURU_COLOR,
        linewidths=GUDURU_LW, zorder=1.8,
    )  # fmt: skip
    invalid = ax.contour(
        G1, G2, np.ma.masked_where(ok, s), levels=[0.0], colors=GUDURU_COLOR,
        linewidths=0.7 * GUDURU_LW, linestyles=":", zorder=1.8,
    )  # fmt: skip
    for cs in (valid, invalid):
        cs.set_path_effects(GUDURU_HALO)
    G1, G2 = np.meshgrid(regime.xi1, regime.xi2)
    hatch = None
    if not regime.valid.all():
        with matplotlib.rc_context({"hatch.linewidth": 0.6, "hatch.color": "0.25"}):
            hatch = ax.contourf(
                G1, G2, (~regime.valid).astype(float), levels=[0.5, 1.5], colors="none",
                hatches=[GUDURU_INVALID_HATCH], zorder=3,
            )  # fmt: skip
    return {"valid": valid, "invalid": invalid, "hatch": hatch}


#: Legend proxies of the contour sets, which have no legend handle of their own.
_PROXIES = {
    "95% band: 0.025 < P(strengthening) < 0.975": Patch(
        facecolor="none", edgecolor=BEM_BOUNDARY, hatch="....", ls="--"
    ),
    "BEM (its GP): P(strengthening) = 0.5": Line2D([], [], color=BEM_BOUNDARY, lw=1.6),
    "Guduru (zero range): F_c = 1/2, valid": Line2D(
        [], [], color=GUDURU, lw=GUDURU_LW, path_effects=GUDURU_HALO
    ),
    "Guduru's F_c = 1/2 where invalid": Line2D(
        [], [], color=GUDURU, lw=0.7 * GUDURU_LW, ls=":", path_effects=GUDURU_HALO
    ),
    "Guduru invalid: neither (12) nor (13)": Patch(
        facecolor="none", edgecolor="0.25", hatch=GUDURU_INVALID_HATCH
    ),
}


def _label_guduru(drawn: dict) -> None:
    """Label the artists of :func:`draw_guduru_boundary` with their legend entries."""
    names = list(_PROXIES)[2:]
    for key, name in zip(("valid", "invalid", "hatch"), names, strict=True):
        if drawn[key] is not None:
            drawn[key].set_label(name)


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
    metadata: dict[str, str] | None = None,
) -> Path:
    """Draw one panel per ``mu`` and save a PNG (see :func:`phase_figure` for the arguments;
    ``metadata``: text chunks written into the PNG, e.g. what it was drawn from).

    Returns
    -------
    Path

    Examples
    --------
    A surrogate fitted to 8 made-up points (as in :func:`study.phase.phase_panels`), one panel:

    >>> import tempfile
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, mu] for x1 in (2.0, 8.0) for x2 in (-0.2, 0.2) for mu in (1.0, 2.0)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> from study.plots.phase import plot_phase_diagram
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = plot_phase_diagram(model, Path(tmp) / "phase.png", [1.0], n_grid=6, dpi=30)
    ...     out.name, out.read_bytes()[:4]
    ('phase.png', b'\x89PNG')
    """
    fig = phase_figure(
        model, mu_values, n_grid=n_grid, near=near, guduru=guduru, delta_max=delta_max
    )
    out = Path(out)
    fig.savefig(out, dpi=dpi, metadata=metadata)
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

    Examples
    --------
    A surrogate fitted to 8 made-up points (as in :func:`study.phase.phase_panels`):

    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, mu] for x1 in (2.0, 8.0) for x2 in (-0.2, 0.2) for mu in (1.0, 2.0)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> from study.plots.phase import phase_figure, plt
    >>> fig = phase_figure(model, [1.0, 2.0], n_grid=6)
    >>> [ax.get_title() for ax in fig.axes]  # one panel per mu, then the colour bar
    ['μ = 1', 'μ = 2', '']
    >>> plt.close(fig)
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
    # the entries are up to ~3.1 inches long at 8 points: as many columns as the width holds, so
    # that the legend stays inside the figure (tests/test_figures.py checks it)
    ncol = max(1, int(width // 3.3))
    n_labels = 7 + (3 if guduru is not None else 0) + ncol  # + a row for the legend's title
    bottom_in = 0.8 + 0.2 * math.ceil(n_labels / ncol)
    poor = (model.quality or {}).get("verdict") == "poor"
    # a second title line for Guduru's overlay, another for a poor fit's warning
    top_in = 0.7 + (0.25 if guduru is not None else 0.0) + (0.25 if poor else 0.0)
    height = 3.4 + bottom_in + top_in
    fig, axes = plt.subplots(1, n, figsize=(width, height), squeeze=False, sharey=True)
    axes = axes[0]
    mesh = None
    band = "95% band: 0.025 < P(strengthening) < 0.975"
    boundary = "BEM (its GP): P(strengthening) = 0.5"
    # Conditions (12) and (13) are the concentric ripple's (Guduru's solution): not drawn over a
    # model of another surface (straight ripples have no such closed form).
    surface = getattr(model, "surface", None)
    concentric = surface is None or surface.get("kind", "concentric") == "concentric"
    for ax, p in zip(axes, panels, strict=True):
        G1, G2 = np.meshgrid(p.xi1, p.xi2)
        x1, x2 = p.xi1, p.xi2
        mesh = ax.pcolormesh(G1, G2, p.ratio, cmap="RdBu_r", norm=norm, shading="auto")
        P = p.p_strengthening
        with matplotlib.rc_context({"hatch.linewidth": 0.5, "hatch.color": "0.35"}):
            cs = ax.contourf(G1, G2, P, levels=[0.025, 0.975], colors="none", hatches=["...."])
        cs.set_label(band)
        ax.contour(
            G1, G2, P, levels=[0.025, 0.975], colors=BEM_BOUNDARY, linewidths=0.7, linestyles="--"
        )
        # xi2 = 0 is the smooth sphere itself (P = 0.5 there by definition): the boundary starts at
        # the first ripple, not along the axis
        rip = p.xi2 != 0.0
        cs = ax.contour(G1[rip], G2[rip], P[rip], levels=[0.5], colors=BEM_BOUNDARY, linewidths=1.6)
        cs.set_label(boundary)
        if guduru is not None:
            _label_guduru(draw_guduru_boundary(ax, guduru))
        xs = np.geomspace(x1[0], x1[-1], 400) if p.log_xi1 else x1
        xs = xs[xs > 0]
        ylo, yhi = x2[0], x2[-1]
        # a limit outside the view is neither drawn nor listed (its side is named in the others)
        for beta, lab, ls in (
            (-1.0, LABEL_12_LOW, "-"),
            (BETA_STAR, LABEL_12_HIGH, "--"),
        ):
            c = monotonicity_curve(xs, beta)
            if concentric and np.any((c >= ylo) & (c <= yhi)):
                ax.plot(xs, c, color=COND12, lw=1.3, ls=ls, label=lab)
        j = jump_curve(xs)
        lab = LABEL_13
        for sign in (1.0, -1.0):
            if concentric and np.any((sign * j >= ylo) & (sign * j <= yhi)):
                ax.plot(xs, sign * j, color=COND13, lw=1.3, ls="-.", label=lab)
        if p.train_xi1.size:
            ax.scatter(
                p.train_xi1,
                p.train_xi2,
                s=12,
                c=TRAINING,
                marker="o",
                edgecolors="w",
                linewidths=0.5,
                label=f"BEM runs fitted (μ within {near:.0%} of its range)",
                zorder=5,
            )
        ax.set_xlim(x1[0], x1[-1])
        ax.set_ylim(x2[0], x2[-1])
        if p.log_xi1:
            ax.set_xscale("log")
            # plain numbers at 1-2-5 steps: the default minor labels of a short decade overlap
            plain_log_ticks(ax, "x")
        dm_text = "" if p.delta_max is None else f", Δ_max = {p.delta_max:.3g}"
        # a panel at a mu no run had is the GP's interpolation, and says so
        ran = bool(np.any(np.isclose(model.X_raw[:, 2], p.mu, rtol=1e-6)))
        where = "  (extrapolated μ)" if p.extrapolated else ("" if ran else "  (interpolated μ)")
        ax.set_title(f"μ = {p.mu:.3g}{dm_text}{where}")
        ax.set_xlabel("ξ1 (ripple wavenumber k c_r)")
    axes[0].set_ylabel("ξ2 (ripple amplitude 3πAR / 4c_r²)")
    handles, labels = figure_legend_entries(fig, _PROXIES)
    fig.legend(
        handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False,
        title=GUDURU_HOLDS if concentric else None,
        title_fontsize=8,
    )  # fmt: skip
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
