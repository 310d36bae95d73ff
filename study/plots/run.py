"""Figures of one run: the seed's Fig. A2-A4 (b) and (c), drawn with matplotlib's Agg backend.

Units contract: F in 3 pi R w, Delta in c_r^2 / R (Guduru units); pressures P = p / (8w / 3 eps)
on rho = r / sqrt(R eps) (gap-equation units), as in :mod:`solver.result`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from solver.reference import analytic_cycle, guduru_delta, guduru_force, kesari_envelope
from solver.result import Result
from study.plots._axes import plt

__all__ = ["plot_force_curve", "plot_pressures", "run_figure", "save_run_figure"]


def plot_force_curve(ax, result: Result, analytic: bool = True) -> None:
    """F-Delta of the BEM run, with Guduru's curve and Kesari's envelope (JKR limit) over it."""
    xi1, xi2 = result.xi1, result.xi2
    if analytic:
        c = np.linspace(
            1e-3, max(1.6, float(np.nanmax(result.approach.contact_radius)) + 0.3), 4000
        )
        ax.plot(guduru_delta(c, xi1, xi2), guduru_force(c, xi1, xi2), color="0.55", lw=0.7,
                label="Guduru (A1, A2)")  # fmt: skip
        if xi2 != 0.0:
            env = kesari_envelope(c, xi1, xi2, datum="centre")
            for d, f in ((env.delta_lower, env.force_lower), (env.delta_upper, env.force_upper)):
                ax.plot(d, f, color="tab:green", lw=0.8, ls="--")
            ax.plot([], [], color="tab:green", lw=0.8, ls="--", label="Kesari envelope (A5, A6)")
        cyc = analytic_cycle(xi1, xi2, delta_max=result.delta_max)
        ax.axhline(-cyc.pull_off_force, color="0.55", lw=0.5, ls=":")
    curve = result.equilibrium
    if curve is not None and len(curve):
        # the whole equilibrium curve: stable stretches solid, unstable ones dashed
        stable = curve.stable
        for flag, style, lab in ((True, "-", "equilibrium, stable"),
                                 (False, "--", "equilibrium, unstable")):  # fmt: skip
            # (a stretch's ends are the folds: draw each stretch up to its neighbours)
            keep = (stable == flag) | np.roll(stable == flag, 1) | np.roll(stable == flag, -1)
            y = np.where(keep, curve.force, np.nan)
            ax.plot(curve.delta, y, color="tab:purple", lw=0.9, ls=style, label=lab, zorder=1)
    spring = math.isfinite(result.stiffness)
    tag = ""
    if spring:
        tag = " (load control)" if result.stiffness == 0.0 else f" (K = {result.stiffness:g})"
    ax.plot(result.approach.delta, result.approach.force, color="tab:blue", lw=1.2,
            label="BEM approach" + tag)  # fmt: skip
    ax.plot(result.retraction.delta, result.retraction.force, color="tab:red", lw=1.2,
            label="BEM retraction" + tag)  # fmt: skip
    for _key, snap in result.pressures.items():
        d = snap["d"]
        br = result.approach if snap["direction"] == "approach" else result.retraction
        i = int(np.argmin(np.abs(br.d - d)))
        ax.plot(br.delta[i], br.force[i], "o", color="red", ms=4)
    ax.set_xlabel(r"$\Delta = \alpha R / c_r^2$")
    ax.set_ylabel(r"$F = f / (3\pi R w)$")
    lo = (
        min(-1.0, float(np.nanmin(result.retraction.force)) * 1.3) if len(result.retraction) else -1
    )
    hi = float(np.nanmax(result.approach.force)) * 1.15 if len(result.approach) else 1
    ax.set_ylim(lo, max(hi, 0.5))
    ax.set_xlim(min(-1.0, float(np.nanmin(result.retraction.delta)) if len(result.retraction) else -1),
                result.delta_max * 1.05)  # fmt: skip
    ax.axhline(0.0, color="k", lw=0.4)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(
        f"xi1={xi1:.3g}, xi2={xi2:.3g}, mu={result.mu:.3g}: "
        f"F_c = {result.pull_off_force:.3f}, W_d = {result.dissipated_energy:.3f}"
        + (f", K = {result.stiffness:g}" if math.isfinite(result.stiffness) else ""),
        fontsize=9,
    )


def plot_pressures(ax, result: Result) -> None:
    """Pressure distributions P(rho) at the requested D (seed Fig. A2(c), A3(c))."""
    styles = {"approach": "-", "retraction": "--"}
    for _key, snap in sorted(
        result.pressures.items(), key=lambda kv: (kv[1]["direction"], kv[1]["d"])
    ):
        ax.plot(snap["rho"], snap["pressure"], ls=styles[snap["direction"]], lw=1,
                label=f"{snap['direction']} D = {snap['d']:g}")  # fmt: skip
    rmax = max((float(np.max(np.where(np.abs(s["pressure"]) > 1e-3, s["rho"], 0.0))) for s in
                result.pressures.values()), default=5.0)  # fmt: skip
    ax.set_xlim(0, rmax * 1.1 if math.isfinite(rmax) and rmax > 0 else 5)
    ax.set_xlabel(r"$\rho = r / \sqrt{R\epsilon}$")
    ax.set_ylabel(r"$P = p / (8w / 3\epsilon)$ (tension > 0)")
    ax.axhline(0.0, color="k", lw=0.4)
    ax.legend(fontsize=7)


def run_figure(result: Result):
    """The F-Delta panel of a run, and the pressure panel beside it when pressures were recorded.

    Returns
    -------
    matplotlib.figure.Figure
        6 x 4.5 inches per panel; the caller saves and closes it.  A 2D run's figure is
        :func:`study.plots.field2d.field_run_figure` (its pressure fields and contact).
    """
    if result.fields:
        from study.plots.field2d import field_run_figure

        return field_run_figure(result)
    n = 2 if result.pressures else 1
    fig, axes = plt.subplots(1, n, figsize=(6.0 * n, 4.5), squeeze=False)
    plot_force_curve(axes[0, 0], result)
    if result.pressures:
        plot_pressures(axes[0, 1], result)
    fig.tight_layout()
    return fig


def save_run_figure(result: Result, path: str | Path, *, dpi: int = 110) -> str | Path:
    """Write :func:`run_figure` to ``path`` (PNG at ``dpi``) and return ``path``."""
    fig = run_figure(result)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
