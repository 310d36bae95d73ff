"""Figures of one run: the seed's Fig. A2-A4 (b) and (c), drawn with matplotlib's Agg backend.

Units contract: F in 3 pi R w (compressive positive), Delta in c_r^2 / R (Guduru units); pressures
P = p / (8w / 3 eps) on rho = r / sqrt(R eps) (gap-equation units), as in :mod:`solver.result`,
drawn as -P (compressive positive, like the force).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib import colors as mcolors

from solver.reference import (
    analytic_cycle,
    guduru_delta,
    guduru_force,
    guduru_validity,
    kesari_envelope,
)
from solver.result import Result
from study.plots._axes import plt
from study.plots._style import (
    APPROACH,
    EQUILIBRIUM,
    GUDURU,
    KESARI,
    RETRACTION,
    SNAPSHOT,
)

__all__ = ["plot_force_curve", "plot_pressures", "run_figure", "save_run_figure"]


def _snapshots(result: Result) -> list[tuple[str, dict, str]]:
    """The recorded pressure snapshots, approach first then by D: (label, snapshot, colour).

    A snapshot takes its branch's colour, lighter to darker with D, on both panels: the marker on
    the F-Delta curve and the pressure profile of one D read as one thing.
    """
    snaps = sorted(result.pressures.values(), key=lambda v: (v["direction"] != "approach", v["d"]))
    out = []
    for direction, base in (("approach", APPROACH), ("retraction", RETRACTION)):
        mine = [v for v in snaps if v["direction"] == direction]
        for k, v in enumerate(mine):
            # shades of the branch's colour: 0.55 (light) to 1 (full) along the branch's D
            f = 1.0 if len(mine) == 1 else 0.55 + 0.45 * k / (len(mine) - 1)
            rgb = np.asarray(mcolors.to_rgb(base))
            out.append((f"{direction} at D = {v['d']:g}", v, tuple(1.0 - f * (1.0 - rgb))))
    return out


def plot_force_curve(ax, result: Result, analytic: bool = True) -> None:
    """F-Delta of the BEM run, with Guduru's curve and Kesari's envelope (JKR limit) over it.

    Where Guduru's full-contact solution does not hold (neither condition (12) nor (13)), his
    curve is drawn faint and dotted, and its legend entry and the title say it is invalid.

    Examples
    --------
    A coarse run (~0.1 s once the kernels are compiled):

    >>> from solver.params import Scene
    >>> from solver.run import run_point
    >>> from solver.settings import Settings
    >>> r = run_point(Scene(4.0, 0.05, 1.0, 1.0), Settings(refine=0.5, pressure_at=(0.5,)))
    >>> from study.plots.run import plot_force_curve, plt
    >>> fig, ax = plt.subplots()
    >>> plot_force_curve(ax, r)
    >>> [line.get_label() for line in ax.lines][3:5], ax.get_title().startswith("ξ1 = 4, ξ2 = 0.05")
    (['BEM approach', 'BEM retraction'], True)
    >>> plt.close(fig)
    """
    xi1, xi2 = result.xi1, result.xi2
    valid = guduru_validity(xi1, xi2).valid
    if analytic:
        c = np.linspace(
            1e-3, max(1.6, float(np.nanmax(result.approach.contact_radius)) + 0.3), 4000
        )
        style = dict(lw=0.9) if valid else dict(lw=0.6, ls=":", alpha=0.6)
        ax.plot(guduru_delta(c, xi1, xi2), guduru_force(c, xi1, xi2), color=GUDURU,
                label="Guduru (A1, A2)" + ("" if valid else ": INVALID here, neither (12) nor (13)"),
                **style)  # fmt: skip
        if xi2 != 0.0:
            env = kesari_envelope(c, xi1, xi2, datum="centre")
            lab = "Kesari envelope (A5, A6)"
            for d, f in ((env.delta_lower, env.force_lower), (env.delta_upper, env.force_upper)):
                ax.plot(d, f, color=KESARI, lw=0.8, ls="--", label=lab)
                lab = "_" + lab  # one legend entry for both sides
    curve = result.equilibrium
    if curve is not None and len(curve):
        # the whole equilibrium curve: stable stretches solid, unstable ones dashed
        stable = curve.stable
        for flag, style, lab in ((True, "-", "equilibrium, stable"),
                                 (False, "--", "equilibrium, unstable")):  # fmt: skip
            # (a stretch's ends are the folds: draw each stretch up to its neighbours)
            keep = (stable == flag) | np.roll(stable == flag, 1) | np.roll(stable == flag, -1)
            y = np.where(keep, curve.force, np.nan)
            ax.plot(curve.delta, y, color=EQUILIBRIUM, lw=0.9, ls=style, label=lab, zorder=1)
    spring = math.isfinite(result.stiffness)
    tag = ""
    if spring:
        tag = " (load control)" if result.stiffness == 0.0 else f" (K = {result.stiffness:g})"
    ax.plot(result.approach.delta, result.approach.force, color=APPROACH, lw=1.2,
            label="BEM approach" + tag)  # fmt: skip
    ax.plot(result.retraction.delta, result.retraction.force, color=RETRACTION, lw=1.2,
            label="BEM retraction" + tag)  # fmt: skip
    named = set()
    for _lab, snap, color in _snapshots(result):
        br = result.approach if snap["direction"] == "approach" else result.retraction
        i = int(np.argmin(np.abs(br.d - snap["d"])))
        # one legend entry a branch; each dot's colour is its profile's on the pressure panel
        lab = f"pressure recorded on {snap['direction']} (its colour: right panel)"
        ax.plot(br.delta[i], br.force[i], "o", color=color, mec=SNAPSHOT, mew=0.6, ms=5,
                label=lab if lab not in named else "_" + lab, zorder=5)  # fmt: skip
        named.add(lab)
    ax.set_xlabel(r"$\Delta = \alpha R / c_r^2$")
    ax.set_ylabel(r"$F = f / (3\pi R w)$ (compressive > 0)")
    lo = (
        min(-1.0, float(np.nanmin(result.retraction.force)) * 1.3) if len(result.retraction) else -1
    )
    hi = float(np.nanmax(result.approach.force)) * 1.15 if len(result.approach) else 1
    cyc = analytic_cycle(xi1, xi2, delta_max=result.delta_max) if analytic and valid else None
    if cyc is not None:  # (where his solution is invalid, so is his pull-off: not drawn)
        lo = min(lo, -1.1 * cyc.pull_off_force)
    ax.set_ylim(lo, max(hi, 0.5))
    ax.set_xlim(min(-1.0, float(np.nanmin(result.retraction.delta)) if len(result.retraction) else -1),
                result.delta_max * 1.05)  # fmt: skip
    if cyc is not None:
        ax.plot(ax.get_xlim(), [-cyc.pull_off_force] * 2, color=GUDURU, lw=0.7, ls=":",
                label=f"Guduru's pull-off, displacement control (−{cyc.pull_off_force:.3g})")  # fmt: skip
    ax.axhline(0.0, color="k", lw=0.4)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(
        f"ξ1 = {xi1:.3g}, ξ2 = {xi2:.3g}, μ = {result.mu:.3g}: "
        f"F_c = {result.pull_off_force:.3f}, W_d = {result.dissipated_energy:.3f}"
        + (f", K = {result.stiffness:g}" if math.isfinite(result.stiffness) else "")
        + ("" if valid else "\nGuduru's solution is invalid here: neither (12) nor (13) holds"),
        fontsize=10,
    )


def plot_pressures(ax, result: Result) -> None:
    """Pressure distributions at the recorded D (seed Fig. A2(c), A3(c)), compression positive.

    The record's ``P`` is attraction positive (:mod:`solver.result`); it is drawn as ``-P`` so
    that it reads with the force beside it (compressive positive).

    Examples
    --------
    >>> from solver import params, run, settings
    >>> scene, at = params.Scene(4.0, 0.05, 1.0, 1.0), settings.Settings(refine=0.5, pressure_at=(0.5,))
    >>> r = run.run_point(scene, at)
    >>> from study.plots.run import plot_pressures, plt
    >>> fig, ax = plt.subplots()
    >>> plot_pressures(ax, r)  # one profile per recorded D and branch
    >>> [line.get_label() for line in ax.lines][:2]
    ['approach at D = 0.5', 'retraction at D = 0.5']
    >>> plt.close(fig)
    """
    styles = {"approach": "-", "retraction": "--"}
    for lab, snap, color in _snapshots(result):
        ax.plot(snap["rho"], -np.asarray(snap["pressure"]), ls=styles[snap["direction"]], lw=1.1,
                color=color, label=lab)  # fmt: skip
    rmax = max((float(np.max(np.where(np.abs(s["pressure"]) > 1e-3, s["rho"], 0.0))) for s in
                result.pressures.values()), default=5.0)  # fmt: skip
    ax.set_xlim(0, rmax * 1.1 if math.isfinite(rmax) and rmax > 0 else 5)
    ax.set_xlabel(r"$\rho = r / \sqrt{R\epsilon}$")
    ax.set_ylabel(r"$-P = -p / (8w / 3\epsilon)$ (compressive > 0)")
    ax.axhline(0.0, color="k", lw=0.4)
    ax.set_title("pressure at the recorded D (the dots on the F-Δ curve)", fontsize=10)
    ax.legend(fontsize=7)


def run_figure(result: Result):
    """The F-Delta panel of a run, and the pressure panel beside it when pressures were recorded.

    Returns
    -------
    matplotlib.figure.Figure
        6 x 4.5 inches per panel; the caller saves and closes it.  A 2D run's figure is
        :func:`study.plots.field2d.field_run_figure` (its pressure fields and contact).

    Examples
    --------
    >>> from solver import params, run, settings
    >>> from study.plots.run import plt, run_figure
    >>> scene, at = params.Scene(4.0, 0.05, 1.0, 1.0), settings.Settings(refine=0.5, pressure_at=(0.5,))
    >>> fig = run_figure(run.run_point(scene, at))  # pressures recorded: two panels, 6 inches each
    >>> len(fig.axes), fig.get_size_inches().tolist()
    (2, [12.0, 4.5])
    >>> plt.close(fig)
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
    """Write :func:`run_figure` to ``path`` (PNG at ``dpi``) and return ``path``.

    Examples
    --------
    >>> import tempfile
    >>> from solver.params import Scene
    >>> from solver.run import run_point
    >>> from solver.settings import Settings
    >>> r = run_point(Scene(4.0, 0.05, 1.0, 1.0), Settings(refine=0.5, pressure_at=(0.5,)))
    >>> from study.plots.run import save_run_figure
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = save_run_figure(r, Path(tmp) / "run.png", dpi=30)
    ...     path.read_bytes()[:4]
    b'\x89PNG'
    """
    fig = run_figure(result)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
