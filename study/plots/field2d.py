"""Figures of one 2D run: F-Delta, the contact along the cycle, and the pressure field at chosen
states (the seed's Fig. A3(c) for scenes on the 2D grid), drawn with matplotlib's Agg backend.

Units contract: F in 3 pi R w, Delta in c_r^2 / R, contact area in c_r^2 (:mod:`solver.result`);
the fields' P = p / (8w / 3 eps) (tension positive) on X, Y in sqrt(R eps), the contact outline
the gap's level H = 1 (:data:`solver.contact2d.CONTACT_GAP`).
"""

from __future__ import annotations

import numpy as np

from solver.contact2d import CONTACT_GAP
from solver.result import Result
from study.plots._axes import plt
from study.plots.run import plot_force_curve

__all__ = ["field_run_figure", "plot_contact_along", "plot_field"]

#: At most this many field panels (the pressure_at states first, then deepest and pull-off).
MAX_FIELDS = 4
#: The field panel shows the square where |P| exceeds this share of its largest tension (the
#: contact and its cohesive zone), plus a margin of a tenth of that square.
VIEW_SHARE = 1e-2


def _ordered_fields(result: Result) -> list[tuple[str, dict]]:
    asked = sorted(
        ((k, v) for k, v in result.fields.items() if "@" in k),
        key=lambda kv: (kv[1]["direction"] != "approach", kv[1]["d"]),
    )
    auto = [(k, result.fields[k]) for k in ("deepest", "pull-off") if k in result.fields]
    return (asked + auto)[:MAX_FIELDS]


def plot_field(ax, label: str, snap: dict, waviness: bool = True):
    """The pressure field of one state, its contact outline (H = 1) over it; returns the image.

    Examples
    --------
    A made-up 3 x 3 state (a 2D run's ``Result.fields`` hold real ones), in contact at the centre:

    >>> from study.plots._axes import plt
    >>> from study.plots.field2d import plot_field
    >>> snap = {"x": np.array([-1.0, 0.0, 1.0]), "pressure": np.array([[0.0, -0.1, 0.0], [-0.1, 0.5, -0.1], [0.0, -0.1, 0.0]]), "gap": np.array([[2.0, 1.5, 2.0], [1.5, 0.5, 1.5], [2.0, 1.5, 2.0]]), "direction": "approach", "d": 0.5, "delta": 0.4, "force": 0.2}
    >>> fig, ax = plt.subplots()
    >>> im = plot_field(ax, "deepest", snap)
    >>> im.get_array().shape, ax.get_title(), len(ax.collections)  # the image, one outline
    ((3, 3), 'deepest: approach D = 0.5 (Delta = 0.4), F = 0.200', 1)
    >>> plt.close(fig)
    """
    from matplotlib.colors import TwoSlopeNorm

    x, p, g = snap["x"], snap["pressure"], snap["gap"]
    y = snap.get("y", x)  # (square grids' fields may hold x alone)
    hx, hy = float(x[1] - x[0]), float(y[1] - y[0])
    lo, hi = float(x[0] - 0.5 * hx), float(x[-1] + 0.5 * hx)
    lo_y, hi_y = float(y[0] - 0.5 * hy), float(y[-1] + 0.5 * hy)
    pmax = float(np.max(p))
    vmin = min(float(np.min(p)), -1e-9)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=vmin, vmax=max(pmax, 1e-9))
    # P[i, j] is at X = x[i], Y = y[j]: transposed, X runs along the image's width
    im = ax.imshow(p.T, origin="lower", extent=(lo, hi, lo_y, hi_y), cmap="RdBu_r", norm=norm)
    if np.any(g <= CONTACT_GAP) and np.any(g > CONTACT_GAP):
        ax.contour(x, y, g.T, levels=[CONTACT_GAP], colors="k", linewidths=0.7)
    act = np.abs(p) > VIEW_SHARE * max(pmax, 1e-12)
    if act.any():
        ix, iy = np.flatnonzero(act.any(axis=1)), np.flatnonzero(act.any(axis=0))
        r = max(abs(x[ix[0]]) + hx, abs(x[ix[-1]]) + hx, abs(y[iy[0]]) + hy, abs(y[iy[-1]]) + hy)
        r = min(1.1 * r, hi, hi_y)
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$X / \sqrt{R\epsilon}$" + (" (across waviness)" if waviness else ""))
    ax.set_ylabel(r"$Y / \sqrt{R\epsilon}$")
    ax.set_title(
        f"{label}: {snap['direction']} D = {snap['d']:.3g} (Delta = {snap['delta']:.3g}), "
        f"F = {snap['force']:.3f}",
        fontsize=8,
    )
    return im


def plot_contact_along(ax, result: Result) -> None:
    """Contact area and the number of separate patches over the cycle's Delta.

    Examples
    --------
    Three made-up states per branch (a 2D run's :class:`solver.result.Branch` holds real ones;
    :func:`field_run_figure`'s example runs one):

    >>> from types import SimpleNamespace
    >>> from solver.result import Branch
    >>> from study.plots._axes import plt
    >>> from study.plots.field2d import plot_contact_along
    >>> v = np.array([0.0, 0.5, 1.0])
    >>> br = Branch(v, v, v, v, v, contact_area=np.array([0.0, 0.4, 1.2]), n_patches=np.array([0, 1, 2]))
    >>> fig, ax = plt.subplots()
    >>> plot_contact_along(ax, SimpleNamespace(approach=br, retraction=br))
    >>> [line.get_label() for line in ax.lines], fig.axes[1].get_ylabel()  # patches: a twin axis
    (['area, approach', 'area, retraction'], 'separate patches (dotted)')
    >>> plt.close(fig)
    """
    for name, color in (("approach", "tab:blue"), ("retraction", "tab:red")):
        br = getattr(result, name)
        if br.contact_area is None or not len(br):
            continue
        ax.plot(br.delta, br.contact_area, color=color, lw=1.1, label=f"area, {name}")
    ax.set_xlabel(r"$\Delta = \alpha R / c_r^2$")
    ax.set_ylabel(r"contact area / $c_r^2$ (H $\leq$ 1)")
    tw = ax.twinx()
    for name, color in (("approach", "tab:blue"), ("retraction", "tab:red")):
        br = getattr(result, name)
        if br.n_patches is None or not len(br):
            continue
        tw.step(br.delta, br.n_patches, where="mid", color=color, lw=0.7, ls=":")
    tw.set_ylabel("separate patches (dotted)")
    tw.yaxis.get_major_locator().set_params(integer=True)
    ax.legend(fontsize=7, loc="upper left")


def field_run_figure(result: Result):
    """F-Delta, the contact along the cycle, and the pressure fields of a 2D run.

    Returns
    -------
    matplotlib.figure.Figure
        F-Delta and the contact along the cycle above, up to :data:`MAX_FIELDS` field panels
        below (4.5 inches each); the caller saves and closes it.

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.run import run_point
    >>> from solver.settings import Settings
    >>> from solver.surface import Scene2D
    >>> r = run_point(Scene2D.waviness(Scene(3.27, 0.1, 1.0, delta_max=0.1)), Settings(grid_n=11, grid_h=0.5, d_d=0.5))
    >>> fig = field_run_figure(r); len(fig.axes) >= 5
    True
    """
    fields = _ordered_fields(result)
    ncol = max(2, len(fields))
    nrow = 2 if fields else 1
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.5 * ncol, 4.2 * nrow), squeeze=False)
    for ax in axes[0, 2:]:
        ax.set_axis_off()
    concentric = result.resolution.get("surface", "concentric") == "concentric"
    # Guduru's and Kesari's curves are the concentric, centred scene's
    offset = result.resolution.get("offset", [0.0, 0.0])
    plot_force_curve(axes[0, 0], result, analytic=concentric and not any(offset))
    for _label, snap in fields:
        axes[0, 0].plot(snap["delta"], snap["force"], "s", color="k", ms=4, mfc="none")
    plot_contact_along(axes[0, 1], result)
    for k, (label, snap) in enumerate(fields):
        im = plot_field(axes[1, k], label, snap, result.resolution.get("surface") == "waviness")
        fig.colorbar(im, ax=axes[1, k], shrink=0.8, label="P (tension > 0)")
    for ax in axes[1, len(fields) :] if fields else ():
        ax.set_axis_off()
    fig.tight_layout()
    return fig
