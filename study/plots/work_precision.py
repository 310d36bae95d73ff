"""The speed-accuracy (work-precision) chart of :mod:`study.accuracy`, drawn.

Units contract: as in :mod:`study.accuracy`: errors relative to the axisymmetric BEM at
``refine = REFERENCE_REFINE`` (dimensionless), wall times in seconds per scene on one thread.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.ticker as mticker
import numpy as np

from study.accuracy import (
    ERROR_FLOOR,
    MODEL_LABELS,
    REFERENCE_REFINE,
    BenchResult,
    aggregate,
    resolution_order,
)
from study.plots._axes import plt
from study.plots._style import AXISYM, FFT2D, GUDURU, SURROGATE

__all__ = ["plot_work_precision", "work_precision_figure"]

#: Colour, marker and size of each model.
_STYLE = {
    "guduru": dict(color=GUDURU, marker="*", ms=11),
    "axisym": dict(color=AXISYM, marker="o", ms=6),
    "axisym-dD": dict(color="tab:cyan", marker="s", ms=5),
    "fft2d": dict(color=FFT2D, marker="^", ms=6),
    "surrogate": dict(color=SURROGATE, marker="D", ms=6),
}
#: What the numbers beside a ladder's points are.
_RUNG_NUMBERS = {"axisym": "numbers: refine", "fft2d": "numbers: cells per side"}
#: Errors above this are drawn at it: a relative error of 10 is already "wrong", and a W_d near
#: zero (A4's 0.001) makes Guduru's relative W_d error 1e3, which would squash the rest.
ERROR_CEIL = 10.0
#: The guide line of 1% error.
GOAL = 0.01


def work_precision_figure(bench: BenchResult):
    """Work-precision chart: relative error against seconds per scene, log-log, three panels.

    Left and middle: worst case over the scenes (solid) and median (faint, dashed), one line per
    model, one marker per rung, for ``F_c`` (left) and ``W_d`` (middle).  Right: the ``F_c`` error
    of every scene separately, per model, so that a model that fails on one regime shows where.

    Parameters
    ----------
    bench : study.accuracy.BenchResult

    Returns
    -------
    matplotlib.figure.Figure
        15 x 4.6 inches; the caller saves and closes it.

    Examples
    --------
    A made-up bench of one scene: two rungs of the axisymmetric ladder and Guduru's formula:

    >>> from study.accuracy_table import BenchResult, Row
    >>> rows = [Row("axisym", f"refine {v:g}", v, "A2", 4.0, 0.2, 1.0, 0.6, 0.1, 0.6, 0.1, e, e, s) for v, e, s in ((0.5, 0.03, 0.1), (1.0, 0.01, 0.3))]
    >>> bench = BenchResult(rows + [Row("guduru", "analytic", 0.0, "A2", 4.0, 0.2, 1.0, 0.62, 0.1, 0.6, 0.1, 0.04, 0.2, 1e-4)], {})
    >>> from study.plots.work_precision import plt, work_precision_figure
    >>> fig = work_precision_figure(bench)
    >>> len(fig.axes), {ax.get_xscale() for ax in fig.axes}, fig.get_size_inches().tolist()
    (3, {'log'}, [15.0, 4.6])
    >>> plt.close(fig)
    """
    agg = aggregate(bench.rows)
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.6))
    for ax, q, title in (
        (axes[0], "err_pull_off_force", "pull-off force F_c"),
        (axes[1], "err_dissipated_energy", "dissipated energy W_d"),
    ):
        for m in bench.models():
            sel = sorted(
                (d for d in agg if d["model"] == m),
                key=lambda d: resolution_order(d["model"], d["rung_value"]),
            )
            t = [d["wall_time_s"] for d in sel]
            st = _STYLE[m]
            n_sc = len({r.scene for r in bench.rows if r.model == m})
            ax.plot(
                t,
                np.clip([d[q + "_max"] for d in sel], ERROR_FLOOR, ERROR_CEIL),
                ls="-",
                lw=1.4,
                label=f"{MODEL_LABELS[m]} ({n_sc} scenes"
                + (f"; {_RUNG_NUMBERS[m]})" if m in _RUNG_NUMBERS else ")"),
                **st,
            )
            ax.plot(
                t,
                np.clip([d[q + "_median"] for d in sel], ERROR_FLOOR, ERROR_CEIL),
                ls="--",
                lw=0.8,
                alpha=0.45,
                color=st["color"],
                marker=st["marker"],
                ms=st["ms"] * 0.6,
            )
            if m in _RUNG_NUMBERS:
                for d, tt in zip(sel, t, strict=True):
                    ax.annotate(
                        f"{d['rung_value']:g}",
                        (tt, min(max(d[q + "_max"], ERROR_FLOOR), ERROR_CEIL)),
                        textcoords="offset points",
                        xytext=(4, 4),
                        fontsize=7,
                        color=st["color"],
                    )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time per scene [s] (one thread)")
        ax.set_ylabel(f"relative error of {title.split()[-1]}")
        ax.set_title(f"{title}: worst scene (solid), median (dashed)", fontsize=10)
        ax.grid(True, which="major", alpha=0.3)
        # (one legend, the left panel's, explains the lines of both)
        ax.axhline(
            GOAL, color="k", lw=0.5, ls=":", label=f"{GOAL:.0%} error" if ax is axes[0] else None
        )
    axes[0].legend(fontsize=7.5, loc="best")
    # Per-scene F_c errors of each model against the scene's cost at each rung.
    ax = axes[2]
    scene_names = list(dict.fromkeys(r.scene for r in bench.rows))
    cmap = plt.get_cmap("tab10")
    for i, sname in enumerate(scene_names):
        for m in ("axisym", "fft2d"):
            sel = sorted(
                (r for r in bench.rows if r.model == m and r.scene == sname),
                key=lambda r: resolution_order(r.model, r.rung_value),
            )
            if sel:
                ax.plot(
                    [r.wall_time_s for r in sel],
                    np.clip([r.err_pull_off_force for r in sel], ERROR_FLOOR, ERROR_CEIL),
                    color=cmap(i),
                    marker=_STYLE[m]["marker"],
                    ms=4,
                    lw=1,
                    ls="-" if m == "axisym" else ":",
                    label=_scene_label(sel[0]) if m == "axisym" else None,
                )
        for m in ("guduru", "surrogate"):
            for r in (r for r in bench.rows if r.model == m and r.scene == sname):
                ax.plot(
                    r.wall_time_s,
                    min(max(r.err_pull_off_force, ERROR_FLOOR), ERROR_CEIL),
                    marker=_STYLE[m]["marker"],
                    color=cmap(i),
                    ms=9 if m == "guduru" else 6,
                    ls="none",
                    mec="k",
                    mew=0.5,
                )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time [s] (one thread)")
    ax.set_ylabel("relative error of F_c")
    ax.set_title(
        "F_c per scene: axisym BEM (solid), 2D BEM (dotted),\nGuduru (★), surrogate (◆)",
        fontsize=10,
    )
    ax.grid(True, which="major", alpha=0.3)
    ax.axhline(GOAL, color="k", lw=0.5, ls=":")
    ax.legend(fontsize=7.5, loc="best", title="scene", title_fontsize=7.5)
    for ax in axes:
        # Minor-tick labels of a short log axis overlap; decades are enough.
        ax.xaxis.set_minor_formatter(mticker.NullFormatter())
        lo, hi = ax.get_xlim()
        if hi / lo < 100.0:
            mid = math.sqrt(lo * hi)
            ax.set_xlim(mid / 10.0, mid * 10.0)
    skipped = "; ".join(f"{m} skipped: {why}" for m, why in bench.skipped.items())
    fig.suptitle(
        f"Speed against accuracy (reference: axisym BEM at refine {REFERENCE_REFINE:g}; "
        f"errors below {ERROR_FLOOR:g} drawn at {ERROR_FLOOR:g}, above {ERROR_CEIL:g} at "
        f"{ERROR_CEIL:g})",
        fontsize=11,
    )
    if skipped:
        fig.text(0.5, 0.005, skipped, ha="center", va="bottom", fontsize=7, color="0.3", wrap=True)
    fig.tight_layout(rect=(0, 0.05 if skipped else 0, 1, 0.95))
    return fig


def _scene_label(row) -> str:
    """A bench scene's legend entry: its name and where it is (A2-A4 are the seed's cases)."""
    if row.xi2 == 0.0:
        return f"{row.scene}: smooth sphere, μ = {row.mu:g}"
    return f"{row.scene}: ξ1 = {row.xi1:.3g}, ξ2 = {row.xi2:.3g}, μ = {row.mu:.3g}"


def plot_work_precision(bench: BenchResult, path: str | Path, *, dpi: int = 100) -> Path:
    """Write :func:`work_precision_figure` to ``path`` (PNG at ``dpi``) and return the path.

    Examples
    --------
    >>> import tempfile
    >>> from study.accuracy_table import BenchResult, Row
    >>> rows = [Row("axisym", f"refine {v:g}", v, "A2", 4.0, 0.2, 1.0, 0.6, 0.1, 0.6, 0.1, e, e, s) for v, e, s in ((0.5, 0.03, 0.1), (1.0, 0.01, 0.3))]
    >>> bench = BenchResult(rows + [Row("guduru", "analytic", 0.0, "A2", 4.0, 0.2, 1.0, 0.62, 0.1, 0.6, 0.1, 0.04, 0.2, 1e-4)], {})
    >>> from study.plots.work_precision import plot_work_precision
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = plot_work_precision(bench, Path(tmp) / "wp.png", dpi=30)
    ...     path.name, path.read_bytes()[:4]
    ('wp.png', b'\x89PNG')
    """
    fig = work_precision_figure(bench)
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
