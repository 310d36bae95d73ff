"""The figure of a curve fit (``ripple fit-curve --plot``): the record against the fitted cycle,
approach and retraction, the fitted jumps, and the residuals below.

Units contract: SI in (:class:`study.fit_curve.fit.CurveFit`); drawn in the SI prefix that suits
each axis's range (nm or um, nN, uN or mN).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from study.plots._axes import plt
from study.plots._style import APPROACH, RETRACTION

__all__ = ["fit_curve_figure", "save_fit_curve_figure"]

#: (prefix, factor) of the lengths and loads drawn, smallest first.
_LENGTH = (("nm", 1e-9), ("µm", 1e-6), ("mm", 1e-3))
_LOAD = (("nN", 1e-9), ("µN", 1e-6), ("mN", 1e-3), ("N", 1.0))
#: The fitted jumps' marker (a thin vertical dotted line at the stage position).
JUMP = "0.35"


def _prefix(values: np.ndarray, table) -> tuple[str, float]:
    top = float(np.max(np.abs(values))) if values.size else 1.0
    for name, f in reversed(table):
        if top >= f:
            return name, f
    return table[0]


def fit_curve_figure(fit):
    """The figure (matplotlib) of ``fit``: two panels sharing the stage-position axis.

    Examples
    --------
    >>> from study.fit_curve.fit import fit_curve
    >>> from study.fit_curve.model import Geometry
    >>> from study.fit_curve.synthetic import closed_form_record
    >>> fit = fit_curve(closed_form_record(Geometry(1e-3), w=0.05, e=1e6, noise=0.01), radius_m=1e-3)
    >>> fig = fit_curve_figure(fit)
    >>> [ax.get_ylabel() for ax in fig.axes]  # loads below 3 pi R w = 471 uN: in uN
    ['load (µN)', 'residual (µN)']
    >>> plt.close(fig)
    """
    m, s = fit.data, fit.fit
    zn, zf = _prefix(m.z, _LENGTH)
    fn, ff = _prefix(m.f, _LOAD)
    fig, (top, bot) = plt.subplots(
        2, 1, figsize=(7.0, 6.2), sharex=True, gridspec_kw={"height_ratios": (3, 1.3)}
    )
    a, r = m.approach_slice, m.retraction_slice
    for sl, color, lab in ((a, APPROACH, "approach"), (r, RETRACTION, "retraction")):
        top.plot(m.z[sl] / zf, m.f[sl] / ff, ".", color=color, ms=3.5, alpha=0.55,
                 label=f"measured, {lab}")  # fmt: skip
    name = {"jkr": "JKR", "guduru": "Guduru", "bem": "BEM"}[fit.model]
    if fit.converged:
        for key, color in (("approach", APPROACH), ("retraction", RETRACTION)):
            z, f = s.extra["curve"][key]
            top.plot(np.asarray(z) / zf, np.asarray(f) / ff, "-", color=color, lw=1.3,
                     label=f"fitted {name}, {key}")  # fmt: skip
        for k, j in enumerate(fit.jumps):
            lab = "fitted jumps" if k == 0 else None
            top.axvline(j["z_m"] / zf, color=JUMP, ls=":", lw=0.9, label=lab)
        res = m.f - s.extra["f_model"]
    else:
        res = np.full(m.f.size, np.nan)
    rn, rf = _prefix(res[np.isfinite(res)], _LOAD)
    for sl, color in ((a, APPROACH), (r, RETRACTION)):
        bot.plot(m.z[sl] / zf, res[sl] / rf, ".", color=color, ms=3.0, alpha=0.7)
    bot.axhline(0.0, color="k", lw=0.7)
    noise = fit.misfit["noise_n"] / rf
    bot.axhspan(-noise, noise, color="0.85", zorder=0, label="± the record's noise")
    p = fit.parameters
    title = (
        f"{name} fit: w = {p['w']['value']:.4g} J/m², E* = {p['E']['value']:.4g} Pa, "
        f"rms misfit {fit.misfit['misfit_over_noise']:.2f} × noise"
    )
    top.set_title(title, fontsize=9.5)
    top.set_ylabel(f"load ({fn})")
    top.legend(fontsize=7.5, loc="best")
    bot.set_ylabel(f"residual ({rn})")
    bot.set_xlabel(f"stage position ({zn}), towards the sample")
    bot.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    return fig


def save_fit_curve_figure(fit, path: str | Path, dpi: int = 130) -> Path:
    """Write :func:`fit_curve_figure` to ``path`` (PNG); the path."""
    fig = fit_curve_figure(fit)
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
